// frontel-deputy and frontel-sheriff as separate processes on the UDP bus,
// inside `frontel isolated`: a lone sheriff runs scripts to an exit status
// (also the shipped bus_check process set), two deputy processes run their
// own commands, a duplicate deputy id exits (also two started at once), a
// key file others can read is refused, SIGTERM stops a deputy's
// children, and a keyed, allow-listed deputy refuses what it must and counts
// it in its heartbeat.

#include <gtest/gtest.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/procman/deputy.h"
#include "frontel/procman/sheriff.h"
#include "support/test_support.h"

namespace frontel::procman {
namespace {

constexpr double kTimeoutS = 15.0;  // process start-up on a loaded machine

std::string Bin(const std::string& program) { return test::BinaryDir() + "/bin/" + program; }

class ProcmanBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("procman_bus_test_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string Write(const std::string& name, const std::string& text) {
    const std::string path = dir_ + "/" + name;
    std::ofstream(path) << text;
    return path;
  }

  std::string dir_;
};

SystemConfig System() { return SystemConfig::LoadFile(test::SourceDir() + "/config/system.yaml"); }

TEST_F(ProcmanBusTest, LoneSheriffRunsScriptsToAnExitStatus) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string set = Write("lone.cfg", R"(
    cmd "server" { exec = "sleep 60"; deputy = "somewhere"; }
    cmd "job" { exec = "sh -c 'echo working; exit 0'"; deputy = "somewhere"; }
    cmd "bad_job" { exec = "sh -c 'exit 5'"; deputy = "somewhere"; }
    script "good" { start cmd "server" wait "running"; start cmd "job"; wait cmd "job" status "stopped";
                    stop cmd "server" wait "stopped"; }
    script "bad" { start cmd "bad_job"; wait cmd "bad_job" status "stopped"; })");
  {
    test::ChildProcess sheriff({Bin("frontel-sheriff"), set, "--lone", "--deputy-id", "lone-a", "--script",
                                "good", "--exit-when-done", "--no-table", "--output", "job"});
    EXPECT_EQ(sheriff.Wait(kTimeoutS * 2), 0);
  }
  {
    test::ChildProcess sheriff({Bin("frontel-sheriff"), set, "--lone", "--deputy-id", "lone-b", "--script",
                                "bad", "--exit-when-done", "--no-table"});
    EXPECT_EQ(sheriff.Wait(kTimeoutS * 2), 1) << "a command of the script failed";
  }
  {
    test::ChildProcess sheriff({Bin("frontel-sheriff"), set, "--lone", "--script", "nope"});
    EXPECT_EQ(sheriff.Wait(kTimeoutS), 2) << "an unknown script is a usage error";
  }
  // The shipped process set: frontel-bustool echo and monitor, then 20 pings answered.
  test::ChildProcess check({Bin("frontel-sheriff"), test::SourceDir() + "/config/procman/bus_check.cfg",
                            "--lone", "--deputy-id", "lone-c", "--script", "check", "--exit-when-done",
                            "--no-table"});
  EXPECT_EQ(check.Wait(kTimeoutS * 3), 0);
}

TEST_F(ProcmanBusTest, TwoDeputyProcessesRunTheirOwnCommandsAndADuplicateIdExits) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const SystemConfig system = System();
  Bus bus(system.EffectiveLcmUrl());
  test::ChildProcess d1({Bin("frontel-deputy"), "--id", "d1"});
  test::ChildProcess d2({Bin("frontel-deputy"), "--id", "d2"});
  const SheriffConfig config = SheriffConfig::Parse(R"(
    cmd "one" { exec = "sleep 60"; deputy = "d1"; }
    cmd "two" { exec = "sh -c 'trap \"\" INT; echo ready; sleep 60'"; deputy = "d2"; stop_time_allowed = 1; })",
                                                    "two.cfg");
  SheriffParams params;
  params.sheriff_id = "procman_bus_test";
  Sheriff sheriff(bus, config, params, ProcmanChannels::From(system.channels));
  ASSERT_TRUE(
      bus.SpinUntil([&] { return sheriff.HeardDeputy("d1") && sheriff.HeardDeputy("d2"); }, kTimeoutS));
  sheriff.StartGroup("");
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return sheriff.Command("one").state == CommandState::kRunning &&
               sheriff.Command("two").state == CommandState::kRunning;
      },
      kTimeoutS));
  const pid_t one = sheriff.Command("one").pid, two = sheriff.Command("two").pid;
  EXPECT_NE(one, two);

  test::ChildProcess duplicate({Bin("frontel-deputy"), "--id", "d1"});
  EXPECT_EQ(duplicate.Wait(kTimeoutS), 3) << "a second deputy 'd1' must refuse to run";
  bus.SpinFor(0.5);
  EXPECT_EQ(sheriff.Command("one").pid, one) << "and leave the first one's command alone";

  // SIGTERM: each deputy stops its commands (two ignores SIGINT: killed after 1 s), then exits 0.
  d1.Signal(SIGTERM);
  d2.Signal(SIGTERM);
  EXPECT_EQ(d1.Wait(kTimeoutS), 0);
  EXPECT_EQ(d2.Wait(kTimeoutS), 0);
  EXPECT_NE(kill(one, 0), 0);
  EXPECT_NE(kill(two, 0), 0);
}

TEST_F(ProcmanBusTest, TwoDeputiesStartingAtOnceWithOneIdBothGiveUp) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  // As procman's deputies do: each sees the other's PM_DISCOVER (same id,
  // another nonce) during its discovery window, and neither runs. One of the
  // two is in this process, with a window long enough for the other to start.
  const SystemConfig system = System();
  Bus bus(system.EffectiveLcmUrl());
  test::ChildProcess process({Bin("frontel-deputy"), "--id", "twin"});
  DeputyParams params;
  params.deputy_id = "twin";
  params.discovery_s = kTimeoutS;
  Deputy here(bus, params, ProcmanChannels::From(system.channels));
  EXPECT_FALSE(here.Discover()) << "the process announced itself with our id";
  EXPECT_EQ(process.Wait(kTimeoutS), 3) << "and it heard of us in its own window";
}

TEST_F(ProcmanBusTest, AKeyFileOthersCanReadIsAUsageError) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();  // were the key taken, the deputy would go on the bus
  const std::string key_file = Write("open_key", "a shared secret of 32 bytes....\n");
  std::filesystem::permissions(key_file, std::filesystem::perms::owner_read |
                                             std::filesystem::perms::owner_write |
                                             std::filesystem::perms::others_read);
  test::ChildProcess deputy({Bin("frontel-deputy"), "--id", "k", "--key", key_file});
  EXPECT_EQ(deputy.Wait(kTimeoutS), 2);
}

TEST_F(ProcmanBusTest, KeyedAllowListedDeputyRefusesAndCountsInItsHeartbeat) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const SystemConfig system = System();
  Bus bus(system.EffectiveLcmUrl());
  const std::string key_file = Write("key", "a shared secret of 32 bytes....\n");
  std::filesystem::permissions(key_file,
                               std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
  const std::string allowed = Write("allowed.cfg", R"(cmd "ok" { exec = "sleep 60"; deputy = "guarded"; })");
  test::ChildProcess deputy(
      {Bin("frontel-deputy"), "--id", "guarded", "--key", key_file, "--allow", allowed});

  std::map<std::string, int64_t> counters;
  bus.Subscribe<heartbeat_t>(system.channels.heartbeat, [&](const heartbeat_t& m, const MessageInfo&) {
    if (m.process != "frontel-deputy" || m.pid != deputy.pid()) return;
    for (size_t i = 0; i < m.counter_names.size() && i < m.counter_values.size(); ++i) {
      counters[m.counter_names[i]] = m.counter_values[i];
    }
  });
  const SheriffConfig config = SheriffConfig::Parse(R"(
    cmd "ok" { exec = "sleep 60"; deputy = "guarded"; }
    cmd "not_listed" { exec = "sleep 61"; deputy = "guarded"; })",
                                                    "guarded.cfg");
  const auto channels = ProcmanChannels::From(system.channels);
  {
    SheriffParams plain;
    plain.sheriff_id = "unsigned";
    Sheriff sheriff(bus, config, plain, channels);
    ASSERT_TRUE(bus.SpinUntil([&] { return sheriff.HeardDeputy("guarded"); }, kTimeoutS));
    sheriff.StartGroup("");
    ASSERT_TRUE(bus.SpinUntil([&] { return counters["orders_refused"] >= 1; }, kTimeoutS))
        << "unsigned orders";
    EXPECT_EQ(counters["orders_accepted"], 0);
    EXPECT_EQ(sheriff.Command("ok").state, CommandState::kUnknown);
  }
  SheriffParams signed_params;
  signed_params.sheriff_id = "signed";
  signed_params.hmac_key = LoadKeyFile(key_file);
  Sheriff sheriff(bus, config, signed_params, channels);
  ASSERT_TRUE(bus.SpinUntil([&] { return sheriff.HeardDeputy("guarded"); }, kTimeoutS));
  sheriff.StartGroup("");
  ASSERT_TRUE(
      bus.SpinUntil([&] { return sheriff.Command("ok").state == CommandState::kRunning; }, kTimeoutS));
  ASSERT_TRUE(bus.SpinUntil(
      [&] { return counters["commands_refused"] >= 1 && counters["orders_accepted"] >= 1; }, kTimeoutS));
  EXPECT_EQ(sheriff.Command("not_listed").state, CommandState::kUnknown) << "not in the allow-list";
  deputy.Signal(SIGTERM);
  EXPECT_EQ(deputy.Wait(kTimeoutS), 0);
}

}  // namespace
}  // namespace frontel::procman
