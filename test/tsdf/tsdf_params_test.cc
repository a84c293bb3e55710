// services.frontel-tsdf in config/system.yaml loads into TsdfParams, and a
// bad value is an error naming its key.

#include <gtest/gtest.h>

#include "frontel/common/system_config.h"
#include "frontel/tsdf/tsdf_params.h"
#include "support/test_support.h"

namespace frontel::tsdf {
namespace {

TEST(TsdfParams, SystemYamlSectionLoads) {
  const SystemConfig system = SystemConfig::LoadFile(frontel::test::SourceDir() + "/config/system.yaml");
  const TsdfParams params = system.ServiceParams<TsdfParams>("frontel-tsdf");
  EXPECT_EQ(params.volume.resolution, 512);
  EXPECT_DOUBLE_EQ(params.volume.voxel_m, 0.0029);
  EXPECT_NO_THROW(params.volume.Validate());
}

TEST(TsdfParams, BadValuesNameTheirKey) {
  const YAML::Node bad = YAML::Load("volume: {resolution: 100}");
  try {
    config::Load<TsdfParams>(bad, "services.frontel-tsdf");
    FAIL() << "resolution 100 accepted";
  } catch (const config::ConfigError& error) {
    EXPECT_EQ(error.key_path(), "services.frontel-tsdf.volume.resolution");
  }
  EXPECT_THROW(config::Load<TsdfParams>(YAML::Load("volume: {voxel_m: -1}"), "s"), config::ConfigError);
  EXPECT_THROW(config::Load<TsdfParams>(YAML::Load("volum: {}"), "s"), config::ConfigError);
}

}  // namespace
}  // namespace frontel::tsdf
