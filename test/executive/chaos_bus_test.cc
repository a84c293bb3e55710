// The chaos run in small (issue 15 item 4; the full one is `./frontel bench
// chaos`): scripts/bench_chaos.sh on the CI-sized task of nbv_bus_test (the
// small scene, a 128^3 volume, 3 views), inside the private namespace, with
// 10 % of the UDP datagrams on loopback dropped and frontel-tsdf, frontel-map
// and frontel-executive each killed with SIGKILL once. The task must
// complete with no contact, no delta lost and the replicas at the map
// server's digest; each killed command must come back under a new pid.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "e2e/small_task_system.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

constexpr int kLossPercent = 10;
const char* const kKilled[] = {"tsdf", "map", "executive"};

TEST(ChaosBus, TheSmallTaskCompletesUnderLossAndKillsWithNothingLost) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string dir = testing::TempDir() + "/chaos_bus_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string src = test::SourceDir();
  test::WriteSmallTaskSystem(dir + "/system.yaml");  // nbv_bus_test's system

  const std::string out = dir + "/chaos.json";
  // Kills spread over [5 %, 85 %] of 45 s: the task takes about 60 s on an
  // idle 2-core machine (105-130 s at load 14-20), and with a 90 s window
  // the last kill came after the task had finished.
  const std::string command = "FRONTEL_BUILD_DIR=" + test::BinaryDir() + " bash " + src +
                              "/scripts/bench_chaos.sh --task " + src + "/test/executive/e2e/task_small.yaml" +
                              " --config " + dir + "/system.yaml --loss " + std::to_string(kLossPercent) +
                              " --seed 3 --kill tsdf,map,executive --no-clean --kill-window 45 --timeout 240" +
                              " --run-dir " + dir + "/runs --out " + out;
  const int status = std::system(command.c_str());
  std::ifstream in(out);
  ASSERT_TRUE(in) << "no " << out << " (exit status " << status << "): " << command;
  const nlohmann::json r = nlohmann::json::parse(in);
  SCOPED_TRACE(r.dump(2));

  EXPECT_TRUE(r.at("completed").get<bool>()) << r.at("chaos").at("stop_reason");
  EXPECT_GE(r.at("views").get<int>(), 2);
  EXPECT_EQ(r.at("contacts"), 0) << "the arm touched the true scene";
  ASSERT_FALSE(r.at("deltas_lost").is_null()) << "no heartbeat of frontel-tsdf at the end";
  EXPECT_EQ(r.at("deltas_lost"), 0) << "a MAP_DELTA never reached the map server";
  EXPECT_TRUE(r.at("replicas_equal").get<bool>()) << "a replica is not at the map server's digest";
  EXPECT_GT(r.at("completeness").get<double>(), 0.3);
  // The loss was there: the rule dropped about kLossPercent of the datagrams.
  ASSERT_FALSE(r.at("loss_measured_percent").is_null());
  EXPECT_NEAR(r.at("loss_measured_percent").get<double>(), kLossPercent, 3.0);
  // Each kill happened and the deputy brought the command back.
  ASSERT_EQ(r.at("chaos").at("kills").size(), std::size(kKilled));
  for (const auto& kill : r.at("chaos").at("kills")) {
    const std::string name = kill.at("command");
    EXPECT_FALSE(kill.at("pid").is_null()) << name << " was never killed";
    EXPECT_FALSE(kill.at("respawned_after_s").is_null()) << name << " did not come back";
    EXPECT_GE(r.at("restarts").value(name, 0), 1) << name << ": no new pid in PM_INFO";
  }
  EXPECT_EQ(status, 0) << command;
}

}  // namespace
}  // namespace frontel::executive
