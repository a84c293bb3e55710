// Config loading: values read, defaults kept, and every kind of error names
// the key path.

#include <gtest/gtest.h>

#include <fstream>

#include "frontel/bus/request.h"
#include "frontel/common/config.h"
#include "frontel/common/system_config.h"
#include "frontel/common/view_sampling.h"
#include "support/test_support.h"

namespace frontel {
namespace {

struct InnerParams {
  int count = 3;
  Eigen::Vector3d offset = Eigen::Vector3d(0, 0, 1);
  template <class V>
  void Visit(V& v) {
    v("count", count, "how many", config::InRange<int>(1, 10));
    v("offset", offset, "an offset, m");
  }
};

struct OuterParams {
  double period_s = 1.0;
  std::string mode = "fast";
  bool verbose = false;
  std::vector<double> weights = {1.0};
  InnerParams inner;
  template <class V>
  void Visit(V& v) {
    v("period_s", period_s, "a period, s", config::Positive<double>());
    v("mode", mode, "fast or exact", config::OneOf({"fast", "exact"}));
    v("verbose", verbose, "print more");
    v("weights", weights, "weights");
    v("inner", inner, "nested");
  }
};

OuterParams LoadText(const std::string& yaml) { return config::Load<OuterParams>(YAML::Load(yaml), "svc"); }

std::string ErrorKey(const std::string& yaml) {
  try {
    LoadText(yaml);
  } catch (const config::ConfigError& e) {
    return e.key_path();
  }
  return "<no error>";
}

std::string ErrorText(const std::string& yaml) {
  try {
    LoadText(yaml);
  } catch (const config::ConfigError& e) {
    return e.what();
  }
  return "<no error>";
}

TEST(Config, ReadsValuesAndKeepsDefaults) {
  const auto p = LoadText("period_s: 0.5\nweights: [1, 2.5]\ninner: {offset: [1, 2, 3]}\n");
  EXPECT_EQ(p.period_s, 0.5);
  EXPECT_EQ(p.mode, "fast");
  EXPECT_EQ(p.weights, (std::vector<double>{1, 2.5}));
  EXPECT_EQ(p.inner.count, 3);
  EXPECT_EQ(p.inner.offset, Eigen::Vector3d(1, 2, 3));
}

TEST(Config, EmptyNodeGivesDefaults) {
  const auto p = config::Load<OuterParams>(YAML::Node(), "svc");
  EXPECT_EQ(p.period_s, 1.0);
}

TEST(Config, UnknownKeyNamesThePath) {
  EXPECT_EQ(ErrorKey("periods: 1"), "svc.periods");
  EXPECT_EQ(ErrorKey("inner: {cuont: 2}"), "svc.inner.cuont");
  EXPECT_NE(ErrorText("inner: {cuont: 2}").find("known here: count, offset"), std::string::npos);
}

// Found by fuzz_config_loaders: a list as a key escaped as yaml-cpp's
// "bad conversion" with no path (it ended the fuzz run).
TEST(Config, AKeyThatIsNotANameNamesThePath) {
  EXPECT_EQ(ErrorKey("inner: {count, [3.4, 3.4]}"), "svc.inner");
  EXPECT_NE(ErrorText("inner: {count, [3.4, 3.4]}").find("a key that is not a name: a list"), std::string::npos);
  EXPECT_EQ(ErrorKey("{a: 1}: 2"), "svc");
}

TEST(Config, WrongTypeNamesThePath) {
  EXPECT_EQ(ErrorKey("period_s: fast"), "svc.period_s");
  EXPECT_NE(ErrorText("period_s: fast").find("expected a number"), std::string::npos);
  EXPECT_EQ(ErrorKey("inner: {count: 2.5}"), "svc.inner.count");
  EXPECT_EQ(ErrorKey("verbose: maybe"), "svc.verbose");
  EXPECT_EQ(ErrorKey("inner: 3"), "svc.inner");
  EXPECT_EQ(ErrorKey("weights: 3"), "svc.weights");
  EXPECT_EQ(ErrorKey("weights: [1, x]"), "svc.weights[1]");
  EXPECT_EQ(ErrorKey("inner: {offset: [1, 2]}"), "svc.inner.offset");
}

TEST(Config, BadValuesNameThePath) {
  EXPECT_EQ(ErrorKey("period_s: -1"), "svc.period_s");
  EXPECT_NE(ErrorText("period_s: -1").find("must be > 0 (got -1)"), std::string::npos);
  EXPECT_EQ(ErrorKey("period_s: .nan"), "svc.period_s");
  EXPECT_EQ(ErrorKey("period_s: .inf"), "svc.period_s");
  EXPECT_EQ(ErrorKey("mode: slow"), "svc.mode");
  EXPECT_EQ(ErrorKey("inner: {count: 11}"), "svc.inner.count");
}

TEST(Config, PrintsEveryValueWithItsDoc) {
  const std::string text = config::ToString(LoadText("mode: exact"), "svc");
  EXPECT_NE(text.find("svc.mode = \"exact\"  # fast or exact"), std::string::npos) << text;
  EXPECT_NE(text.find("svc.inner.offset = [0, 0, 1]"), std::string::npos) << text;
}

TEST(SystemConfig, RepositoryFileLoads) {
  const auto system = SystemConfig::LoadFile(test::SourceDir() + "/config/system.yaml");
  EXPECT_EQ(system.channels.heartbeat, "HEARTBEAT");
  EXPECT_NE(system.bus.lcm_url.find("recv_buf_size="), std::string::npos);
  EXPECT_NE(system.bus.lcm_url.find("ttl=0"), std::string::npos);
}

// The key path SystemConfig::FromYaml names for `yaml` ("t.yaml"), or
// "<no error>".
std::string SystemErrorKey(const std::string& yaml) {
  try {
    SystemConfig::FromYaml(YAML::Load(yaml), "t.yaml");
  } catch (const config::ConfigError& e) {
    return e.key_path();
  }
  return "<no error>";
}

TEST(SystemConfig, RejectsUnknownSectionsAndServices) {
  EXPECT_EQ(SystemErrorKey("buss: {}"), "buss");
  EXPECT_EQ(SystemErrorKey("services: {frontel-tsfd: {}}"), "services.frontel-tsfd");
  EXPECT_EQ(SystemErrorKey("services: {[frontel-tsdf]: {}}"), "services");
  EXPECT_EQ(SystemErrorKey("{bus: 1}: {}"), "t.yaml");
  EXPECT_EQ(SystemErrorKey("channels: {heartbeat: ''}"), "channels.heartbeat");
}

TEST(SystemConfig, ServiceSectionsLoadIntoParams) {
  const auto system = SystemConfig::FromYaml(
      YAML::Load("services: {frontel-executive: {timeout_s: 2.5, max_attempts: 4}}"), "t.yaml");
  const auto retry = system.ServiceParams<RetryPolicy>("frontel-executive");
  EXPECT_EQ(retry.timeout_s, 2.5);
  EXPECT_EQ(retry.max_attempts, 4);
  EXPECT_EQ(system.ServiceParams<RetryPolicy>("frontel-map").max_attempts, 3);
  const auto bad = SystemConfig::FromYaml(YAML::Load("services: {frontel-map: {max_attempts: 0}}"), "t.yaml");
  try {
    bad.ServiceParams<RetryPolicy>("frontel-map");
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key_path(), "services.frontel-map.max_attempts");
  }
}

TEST(SystemConfig, EnvironmentOverridesTheUrl) {
  SystemConfig system;
  setenv("LCM_DEFAULT_URL", "memq://", 1);
  EXPECT_EQ(system.EffectiveLcmUrl(), "memq://");
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(system.EffectiveLcmUrl(), system.bus.lcm_url);
}

TEST(SystemConfig, YamlSyntaxErrorNamesFileAndLine) {
  const std::string path = testing::TempDir() + "/broken.yaml";
  std::ofstream(path) << "bus:\n  lcm_url: [unclosed\n";
  try {
    SystemConfig::LoadFile(path);
    FAIL();
  } catch (const config::ConfigError& e) {
    EXPECT_EQ(e.key_path(), path);
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
  EXPECT_THROW(SystemConfig::LoadFile(path + ".missing"), config::ConfigError);
}

TEST(SystemConfig, FindsTheFile) {
  EXPECT_EQ(FindSystemConfig(test::SourceDir() + "/config/system.yaml"),
            test::SourceDir() + "/config/system.yaml");
  EXPECT_THROW(FindSystemConfig("/nonexistent/system.yaml"), config::ConfigError);
}

TEST(ViewSphereParams, ChecksLatitudeBand) {
  EXPECT_THROW(config::Load<ViewSphereParams>(YAML::Load("min_latitude_rad: -2"), "views"),
               config::ConfigError);
  EXPECT_EQ(config::Load<ViewSphereParams>(YAML::Load("num_rolls: 4"), "views").views_per_poi(), 480);
}

}  // namespace
}  // namespace frontel
