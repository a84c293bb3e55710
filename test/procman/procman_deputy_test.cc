// The deputy and the sheriff in one process on memq://, with real child
// processes: start, report, stop (and kill), respawn with backoff, scripts,
// restarts, output, orders that must be refused, allow-list and signatures.

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>

#include "frontel/bus/bus.h"
#include "frontel/common/time.h"
#include "frontel/procman/deputy.h"
#include "frontel/procman/sheriff.h"
#include "procman_lcm/discovery_t.hpp"
#include "procman_lcm/orders_sig_t.hpp"
#include "procman_lcm/output_t.hpp"

namespace frontel::procman {
namespace {

constexpr double kTimeoutS = 10.0;  // generous: a loaded 2-core machine
// /proc ticks are 10 ms; a 1 s sample of one busy thread is 1/cores within a few ticks.
constexpr double kCpuShareTolerance = 0.05;

SheriffConfig Config(const std::string& text) { return SheriffConfig::Parse(text, "test.cfg"); }

DeputyParams FastDeputy(const std::string& id) {
  DeputyParams params;
  params.deputy_id = id;
  params.discovery_s = 0.05;
  return params;
}

SheriffParams Named(const std::string& id) {
  SheriffParams params;
  params.sheriff_id = id;
  return params;
}

class ProcmanTest : public ::testing::Test {
 protected:
  bool Until(const std::function<bool()>& done, double timeout_s = kTimeoutS) {
    return bus.SpinUntil(done, timeout_s);
  }
  bool StateIs(const Sheriff& sheriff, const std::string& id, CommandState state) {
    return sheriff.Command(id).state == state;
  }
  std::unique_ptr<Deputy> StartDeputy(DeputyParams params) {
    auto deputy = std::make_unique<Deputy>(bus, std::move(params));
    EXPECT_TRUE(deputy->Discover());
    deputy->Start();
    return deputy;
  }
  // Collects PM_OUTPUT text per command id ("" for the deputy's own messages).
  std::map<std::string, std::string> output;
  void CollectOutput() {
    bus.Subscribe<procman_lcm::output_t>(
        "PM_OUTPUT", [this](const procman_lcm::output_t& m, const MessageInfo&) {
          for (size_t i = 0; i < m.command_ids.size() && i < m.text.size(); ++i)
            output[m.command_ids[i]] += m.text[i];
        });
  }
  bool OutputHas(const std::string& id, const std::string& text) {
    return output[id].find(text) != std::string::npos;
  }

  Bus bus{"memq://"};
};

TEST_F(ProcmanTest, StartsReportsAndStopsCommands) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const SheriffConfig config = Config(R"(
    cmd "busy" { exec = "sh -c 'while :; do :; done'"; deputy = "alpha"; stop_time_allowed = 5; }
    cmd "sleeper" { exec = "sleep 60"; deputy = "alpha"; stop_signal = 15; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  // Known to the deputy once it has the first orders, not running.
  ASSERT_TRUE(Until([&] { return StateIs(sheriff, "busy", CommandState::kStopped); }));

  sheriff.StartCommand("busy");
  sheriff.StartCommand("sleeper");
  ASSERT_TRUE(Until([&] {
    return StateIs(sheriff, "busy", CommandState::kRunning) &&
           StateIs(sheriff, "sleeper", CommandState::kRunning);
  }));
  const CommandView busy = sheriff.Command("busy");
  EXPECT_GT(busy.pid, 0);
  EXPECT_EQ(kill(busy.pid, 0), 0) << "the reported pid is a live process";
  EXPECT_EQ(busy.actual_runid, busy.desired_runid);
  // /proc usage comes with the 1 Hz reports, cpu_usage as procman reports it:
  // a share of the whole machine, so one busy thread is at most 1/cores.
  const double cores = static_cast<double>(sysconf(_SC_NPROCESSORS_ONLN));
  ASSERT_TRUE(Until([&] {
    const auto v = sheriff.Command("busy");
    return v.cpu_usage > 0.2 / cores && v.mem_rss_bytes > 0 && v.mem_vsize_bytes >= v.mem_rss_bytes;
  })) << "cpu "
      << sheriff.Command("busy").cpu_usage << " rss " << sheriff.Command("busy").mem_rss_bytes;
  EXPECT_LE(sheriff.Command("busy").cpu_usage, 1.0 / cores + kCpuShareTolerance)
      << "one thread of " << cores << " cores";
  EXPECT_LE(deputy->MakeInfo().cpu_load, 1.0f);

  const double stop_start = MonotonicSeconds();
  sheriff.StopCommand("busy");
  sheriff.StopCommand("sleeper");
  ASSERT_TRUE(Until([&] {
    return StateIs(sheriff, "busy", CommandState::kStopped) &&
           StateIs(sheriff, "sleeper", CommandState::kStopped);
  }));
  EXPECT_LT(MonotonicSeconds() - stop_start, 5.0)
      << "a command that obeys SIGINT is stopped well within stop_time_allowed";
  const CommandView stopped = sheriff.Command("busy");
  EXPECT_EQ(stopped.pid, 0);
  EXPECT_TRUE(WIFSIGNALED(stopped.exit_code) && WTERMSIG(stopped.exit_code) == SIGINT) << stopped.exit_code;
  const CommandView sleeper = sheriff.Command("sleeper");
  EXPECT_TRUE(WIFSIGNALED(sleeper.exit_code) && WTERMSIG(sleeper.exit_code) == SIGTERM)
      << "its stop_signal = 15";
  EXPECT_NE(kill(busy.pid, 0), 0) << "the process is gone";
  EXPECT_EQ(deputy->counters().kills, 0);
  EXPECT_TRUE(deputy->AllStopped());
}

TEST_F(ProcmanTest, ACommandIgnoringSigintIsKilledAfterStopTimeAllowedWithItsDescendants) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  CollectOutput();
  const SheriffConfig config = Config(R"(
    cmd "stubborn" { exec = "sh -c 'trap \"\" INT; sleep 60 & sleep 60 & echo ignoring; wait'"; deputy = "alpha"; stop_time_allowed = 1; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  sheriff.StartCommand("stubborn");
  ASSERT_TRUE(Until([&] { return StateIs(sheriff, "stubborn", CommandState::kRunning); }));
  const pid_t pid = sheriff.Command("stubborn").pid;
  ASSERT_TRUE(Until([&] { return OutputHas("stubborn", "ignoring"); })) << "the trap is set";

  const double stop_start = MonotonicSeconds();
  sheriff.StopCommand("stubborn");
  ASSERT_TRUE(Until([&] { return StateIs(sheriff, "stubborn", CommandState::kStopped); }));
  const double took_s = MonotonicSeconds() - stop_start;
  EXPECT_GE(took_s, 0.9) << "it ignored SIGINT, so it lived until stop_time_allowed";
  EXPECT_LT(took_s, 6.0);
  const int status = sheriff.Command("stubborn").exit_code;
  EXPECT_TRUE(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL) << status;
  EXPECT_EQ(deputy->counters().kills, 1);
  EXPECT_TRUE(Until([&] { return kill(-pid, 0) != 0; }))
      << "the background sleeps (its descendants) are gone too";
}

TEST_F(ProcmanTest, ACrashingCommandIsRespawnedWithBackoff) {
  DeputyParams params = FastDeputy("alpha");
  auto deputy = StartDeputy(params);
  const SheriffConfig config = Config(R"(
    cmd "crasher" { exec = "sh -c 'exit 3'"; deputy = "alpha"; auto_respawn = "true"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  sheriff.StartCommand("crasher");
  const double start = MonotonicSeconds();
  ASSERT_TRUE(Until([&] { return deputy->counters().respawns >= 5; }));
  // Delays 10, 20, 40, 80, 160 ms: five respawns take at least 310 ms.
  EXPECT_GE(MonotonicSeconds() - start, 0.3);
  bus.SpinFor(1.0);
  // Without backoff there would be hundreds; with it (capped at 1 s) a handful more.
  EXPECT_LE(deputy->counters().respawns, 10);
  const CommandView view = sheriff.Command("crasher");
  EXPECT_TRUE(view.state == CommandState::kRespawning || view.state == CommandState::kRunning)
      << StateName(view.state);
  EXPECT_TRUE(WIFEXITED(view.exit_code) && WEXITSTATUS(view.exit_code) == 3);
  EXPECT_EQ(view.actual_runid, view.desired_runid) << "a respawn keeps the runid";

  sheriff.StopCommand("crasher");
  ASSERT_TRUE(Until([&] { return StateIs(sheriff, "crasher", CommandState::kStopped); }));
  const int64_t respawns = deputy->counters().respawns;
  bus.SpinFor(1.5);
  EXPECT_EQ(deputy->counters().respawns, respawns) << "a stopped command is not respawned";
}

TEST_F(ProcmanTest, ScriptRunsToCompletionAndRestartUsesANewRunid) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const SheriffConfig config = Config(R"(
    group "g" {
      cmd "a" { exec = "sleep 60"; deputy = "alpha"; }
      cmd "b" { exec = "sleep 61"; deputy = "alpha"; }
    }
    cmd "once" { exec = "true"; deputy = "alpha"; }
    script "up" {
      start group "g" wait "running";
      start cmd "once";
      wait cmd "once" status "stopped";
      wait ms 100;
      run_script "bounce";
    }
    script "bounce" { restart cmd "a" wait "running"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  ScriptRunner up(sheriff, config, "up");
  std::optional<CommandView> first_a;
  ASSERT_TRUE(Until([&] {
    if (!first_a && StateIs(sheriff, "a", CommandState::kRunning)) first_a = sheriff.Command("a");
    return up.Step();
  })) << up.Describe();
  EXPECT_FALSE(up.failed()) << up.error();
  ASSERT_TRUE(first_a);
  const CommandView a = sheriff.Command("a");
  EXPECT_EQ(a.state, CommandState::kRunning);
  EXPECT_GT(a.actual_runid, first_a->actual_runid) << "restart sends a new runid";
  EXPECT_NE(a.pid, first_a->pid) << "...and the deputy stopped the old process and started a new one";
  EXPECT_EQ(a.restarts, 0) << "a restart by runid is not a respawn";
  EXPECT_EQ(sheriff.Command("once").state, CommandState::kStopped);
  EXPECT_EQ(sheriff.Command("b").state, CommandState::kRunning);

  sheriff.StopGroup("");
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(ProcmanTest, AScriptFailsWhenACommandFailsInsteadOfRunning) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const SheriffConfig config = Config(R"(
    cmd "broken" { exec = "sh -c 'exit 4'"; deputy = "alpha"; }
    cmd "missing" { exec = "/nonexistent/program"; deputy = "alpha"; }
    script "s" { start cmd "broken"; wait cmd "broken" status "stopped";
                 wait cmd "broken" status "running"; }
    script "m" { start cmd "missing"; wait cmd "missing" status "stopped";
                 wait cmd "missing" status "running"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  CollectOutput();
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  ScriptRunner s(sheriff, config, "s");
  ASSERT_TRUE(Until([&] { return s.Step(); }));
  EXPECT_TRUE(s.failed());
  EXPECT_NE(s.error().find("test.cfg:5: cmd \"broken\" failed"), std::string::npos) << s.error();
  EXPECT_EQ(sheriff.Command("broken").state, CommandState::kFailed);

  ScriptRunner m(sheriff, config, "m");
  ASSERT_TRUE(Until([&] { return m.Step(); }));
  EXPECT_TRUE(m.failed());
  const int status = sheriff.Command("missing").exit_code;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 127);
  EXPECT_TRUE(Until([&] { return OutputHas("missing", "cannot execute '/nonexistent/program'"); }))
      << output["missing"];
}

TEST_F(ProcmanTest, OutputEnvironmentAndExpansionReachTheSheriff) {
  setenv("PROCMAN_TEST_WORD", "expanded", 1);
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const SheriffConfig config = Config(R"(
    cmd "talker" { exec = "GREETING=hello sh -c 'echo $GREETING ${PROCMAN_TEST_WORD}; seq 1 3000'"; deputy = "alpha"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  std::string text;
  int pieces = 0;
  size_t largest_piece = 0;
  sheriff.SetOutputHandler([&](const std::string& d, const std::string& id, const std::string& t) {
    if (d == "alpha" && id == "talker") {
      text += t;
      ++pieces;
      largest_piece = std::max(largest_piece, t.size());
    }
  });
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  sheriff.StartCommand("talker");
  ASSERT_TRUE(Until([&] { return text.find("\n3000\n") != std::string::npos; })) << text.substr(0, 200);
  EXPECT_EQ(text.rfind("hello expanded\n1\n2\n", 0), 0u) << text.substr(0, 100);
  EXPECT_EQ(text.find('\r'), std::string::npos) << "the pty does not turn \\n into \\r\\n";
  // A batch goes out once 4 KB are pending; one pty read adds at most 4 KB more.
  EXPECT_LE(largest_piece, 8192u);
  EXPECT_GE(pieces, 2) << "about 14 KB of output cannot come in one batch";
  EXPECT_TRUE(Until([&] { return StateIs(sheriff, "talker", CommandState::kStopped); }))
      << StateName(sheriff.Command("talker").state) << ", exit status "
      << sheriff.Command("talker").exit_code;
}

procman_lcm::orders_t Orders(const std::string& deputy, int64_t utime) {
  procman_lcm::orders_t orders{};
  orders.utime = utime;
  orders.deputy_id = deputy;
  orders.sheriff_id = "hand-made";
  return orders;
}

void AddCommand(procman_lcm::orders_t& orders, const std::string& id, const std::string& exec, int32_t runid,
                bool force_quit = false) {
  procman_lcm::cmd_desired_t desired{};
  desired.cmd.command_id = id;
  desired.cmd.exec_str = exec;
  desired.desired_runid = runid;
  desired.force_quit = force_quit;
  orders.cmds.push_back(desired);
  orders.ncmds = static_cast<int32_t>(orders.cmds.size());
}

TEST_F(ProcmanTest, OrdersAreTheFullStateAndBadOrdersAreRefused) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  CollectOutput();
  std::map<std::string, procman_lcm::cmd_status_t> reported;
  bus.Subscribe<procman_lcm::deputy_info_t>("PM_INFO",
                                            [&](const procman_lcm::deputy_info_t& info, const MessageInfo&) {
                                              reported.clear();
                                              for (const auto& c : info.cmds) reported[c.cmd.command_id] = c;
                                            });
  auto running = [&](const std::string& id) { return reported.count(id) && reported[id].pid != 0; };

  procman_lcm::orders_t orders = Orders("alpha", NowUtime());
  AddCommand(orders, "x", "sleep 60", 1);
  AddCommand(orders, "y", "sleep 61", 1);
  bus.Publish("PM_ORDERS", orders);
  ASSERT_TRUE(Until([&] { return running("x") && running("y"); }));
  const pid_t y_pid = reported["y"].pid;

  // Orders for another deputy change nothing.
  procman_lcm::orders_t other = Orders("beta", NowUtime());
  bus.Publish("PM_ORDERS", other);
  bus.SpinFor(0.2);
  EXPECT_TRUE(running("x") && running("y"));

  // Stale orders are ignored, and said so.
  procman_lcm::orders_t stale = Orders("alpha", NowUtime() - 61'000'000);
  bus.Publish("PM_ORDERS", stale);
  ASSERT_TRUE(
      Until([&] { return OutputHas("", "ignored orders from sheriff 'hand-made': older than 60 s"); }));
  EXPECT_TRUE(running("x") && running("y"));

  // A command listed twice makes the orders malformed.
  procman_lcm::orders_t twice = Orders("alpha", NowUtime());
  AddCommand(twice, "x", "sleep 60", 1);
  AddCommand(twice, "x", "sleep 60", 2);
  bus.Publish("PM_ORDERS", twice);
  ASSERT_TRUE(Until([&] { return OutputHas("", "command 'x' appears twice"); }));
  EXPECT_EQ(deputy->counters().orders_refused, 2);

  // Truncated orders are counted by the bus guard and change nothing.
  std::vector<uint8_t> bytes(static_cast<size_t>(orders.getEncodedSize()));
  orders.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  bus.PublishRaw("PM_ORDERS", bytes.data(), bytes.size() / 2);
  bus.SpinFor(0.1);
  EXPECT_GE(bus.counters().bad, 1);

  // y is absent from the next orders: stopped and forgotten.
  procman_lcm::orders_t only_x = Orders("alpha", NowUtime());
  AddCommand(only_x, "x", "sleep 60", 1);
  bus.Publish("PM_ORDERS", only_x);
  ASSERT_TRUE(Until([&] { return !reported.count("y") && running("x"); }));
  EXPECT_TRUE(Until([&] { return kill(y_pid, 0) != 0; }));

  // force_quit stops; the same runid without force_quit does not start it again...
  procman_lcm::orders_t quit = Orders("alpha", NowUtime());
  AddCommand(quit, "x", "sleep 60", 1, true);
  bus.Publish("PM_ORDERS", quit);
  ASSERT_TRUE(Until([&] { return reported.count("x") && !running("x"); }));
  procman_lcm::orders_t same = Orders("alpha", NowUtime());
  AddCommand(same, "x", "sleep 60", 1);
  bus.Publish("PM_ORDERS", same);
  bus.SpinFor(0.3);
  EXPECT_FALSE(running("x")) << "runid 1 already ran";
  // ...a new runid does.
  procman_lcm::orders_t again = Orders("alpha", NowUtime());
  AddCommand(again, "x", "sleep 60", 2);
  bus.Publish("PM_ORDERS", again);
  ASSERT_TRUE(Until([&] { return running("x") && reported["x"].actual_runid == 2; }));
  deputy->StopAll();
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(ProcmanTest, TwoDeputiesRunTheirOwnCommandsAndADuplicateIdIsRefused) {
  auto alpha = StartDeputy(FastDeputy("alpha"));
  auto beta = StartDeputy(FastDeputy("beta"));
  const SheriffConfig config = Config(R"(
    cmd "on_alpha" { exec = "sleep 60"; deputy = "alpha"; }
    cmd "on_beta" { exec = "sleep 61"; deputy = "beta"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha") && sheriff.HeardDeputy("beta"); }));
  sheriff.StartGroup("");
  ASSERT_TRUE(Until([&] {
    return StateIs(sheriff, "on_alpha", CommandState::kRunning) &&
           StateIs(sheriff, "on_beta", CommandState::kRunning);
  }));
  EXPECT_EQ(alpha->MakeInfo().ncmds, 1);
  EXPECT_EQ(alpha->MakeInfo().cmds[0].cmd.command_id, "on_alpha");
  EXPECT_EQ(beta->MakeInfo().cmds[0].cmd.command_id, "on_beta");

  DeputyParams duplicate = FastDeputy("alpha");
  duplicate.discovery_s = 1.5;  // alpha answers PM_DISCOVER at once; leave room for a slow machine
  Deputy second(bus, duplicate);
  EXPECT_FALSE(second.Discover()) << "a second deputy 'alpha' must see the first and refuse to run";

  sheriff.StopGroup("");
  ASSERT_TRUE(Until([&] { return alpha->AllStopped() && beta->AllStopped(); }));
}

TEST_F(ProcmanTest, AllowListRefusesExecStringsNotInIt) {
  DeputyParams params = FastDeputy("alpha");
  params.allowed_exec = std::set<std::string>{"sleep 60"};
  auto deputy = StartDeputy(params);
  CollectOutput();
  const SheriffConfig config = Config(R"(
    cmd "allowed" { exec = "sleep 60"; deputy = "alpha"; }
    cmd "evil" { exec = "sh -c 'touch /tmp/pwned'"; deputy = "alpha"; })");
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
  sheriff.StartGroup("");
  ASSERT_TRUE(Until([&] { return StateIs(sheriff, "allowed", CommandState::kRunning); }));
  ASSERT_TRUE(Until([&] {
    return OutputHas(
        "", "refused command 'evil': exec string 'sh -c 'touch /tmp/pwned'' is not in the allow-list");
  })) << output[""];
  bus.SpinFor(0.3);
  EXPECT_EQ(sheriff.Command("evil").state, CommandState::kUnknown) << "the deputy does not take it on";
  EXPECT_GE(deputy->counters().commands_refused, 1);
  EXPECT_EQ(output[""].find("refused command 'evil'"), output[""].rfind("refused command 'evil'"))
      << "said once";
  sheriff.StopGroup("");
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(ProcmanTest, WithAKeyOnlyCorrectlySignedOrdersRun) {
  const std::vector<uint8_t> key(32, 0x5a);
  std::vector<uint8_t> wrong_key = key;
  wrong_key[0] ^= 1;
  DeputyParams params = FastDeputy("alpha");
  params.hmac_key = key;
  auto deputy = StartDeputy(params);
  CollectOutput();
  const SheriffConfig config = Config(R"(cmd "c" { exec = "sleep 60"; deputy = "alpha"; })");

  {
    Sheriff unsigned_sheriff(bus, config, Named("plain"));
    ASSERT_TRUE(Until([&] { return unsigned_sheriff.HeardDeputy("alpha"); }));
    unsigned_sheriff.StartCommand("c");
    ASSERT_TRUE(
        Until([&] { return OutputHas("", "refused orders from sheriff 'plain': no valid signature"); }));
    EXPECT_EQ(unsigned_sheriff.Command("c").state, CommandState::kUnknown);
  }
  {
    SheriffParams wrong = Named("wrong-key");
    wrong.hmac_key = wrong_key;
    Sheriff wrong_sheriff(bus, config, wrong);
    ASSERT_TRUE(Until([&] { return wrong_sheriff.HeardDeputy("alpha"); }));
    wrong_sheriff.StartCommand("c");
    ASSERT_TRUE(
        Until([&] { return OutputHas("", "refused orders from sheriff 'wrong-key': no valid signature"); }));
    EXPECT_EQ(wrong_sheriff.Command("c").state, CommandState::kUnknown);
  }
  EXPECT_GE(deputy->counters().orders_refused, 2);
  EXPECT_EQ(deputy->counters().orders_accepted, 0);

  // Capture the signed orders and their signature to replay them later.
  std::vector<std::vector<uint8_t>> captured_orders, captured_sigs;
  bus.SubscribeRaw("PM_ORDERS", [&](const uint8_t* d, size_t n, const MessageInfo&) {
    captured_orders.emplace_back(d, d + n);
  });
  bus.SubscribeRaw("PM_ORDERS_SIG", [&](const uint8_t* d, size_t n, const MessageInfo&) {
    captured_sigs.emplace_back(d, d + n);
  });
  SheriffParams good = Named("right-key");
  good.hmac_key = key;
  {
    Sheriff sheriff(bus, config, good);
    ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
    sheriff.StartCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kRunning); }));
    EXPECT_GE(deputy->counters().orders_accepted, 1);
    sheriff.StopCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kStopped); }));
  }
  // Replaying the first signed "start" orders is refused.
  ASSERT_FALSE(captured_orders.empty());
  ASSERT_FALSE(captured_sigs.empty());
  const int64_t refused = deputy->counters().orders_refused;
  bus.PublishRaw("PM_ORDERS_SIG", captured_sigs.front().data(), captured_sigs.front().size());
  bus.PublishRaw("PM_ORDERS", captured_orders.front().data(), captured_orders.front().size());
  ASSERT_TRUE(Until([&] { return OutputHas("", "replayed"); })) << output[""];
  EXPECT_EQ(deputy->counters().orders_refused, refused + 1);
  EXPECT_TRUE(deputy->AllStopped());
}

TEST_F(ProcmanTest, AnObserverSendsNoOrdersAndASecondSheriffIsNoticed) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const SheriffConfig config = Config(R"(cmd "c" { exec = "sleep 60"; deputy = "alpha"; })");
  SheriffParams watch = Named("watcher");
  watch.observer = true;
  Sheriff observer(bus, config, watch);
  Sheriff sheriff(bus, config, Named("driver"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha") && observer.HeardDeputy("alpha"); }));
  observer.StartCommand("c");  // an observer's wish goes nowhere
  bus.SpinFor(0.3);
  EXPECT_NE(observer.Command("c").state, CommandState::kRunning);
  sheriff.StartCommand("c");
  ASSERT_TRUE(Until([&] { return StateIs(observer, "c", CommandState::kRunning); }))
      << "the observer sees it run";
  EXPECT_EQ(observer.OtherSheriffs(), std::set<std::string>{"driver"});
  EXPECT_TRUE(sheriff.OtherSheriffs().empty()) << "an observer sends no orders, so it is no second sheriff";
  {
    Sheriff second(bus, config, Named("intruder"));
    ASSERT_TRUE(Until([&] { return sheriff.OtherSheriffs().count("intruder") > 0; }));
    EXPECT_EQ(second.Command("c").state, CommandState::kRunning) << "a new sheriff adopts what already runs";
  }
  sheriff.StopCommand("c");
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(ProcmanTest, OrdersCarryProcmansStopDefaultsExplicitly) {
  // procman's deputy takes stop_signal 0 and stop_time_allowed 0 literally
  // (an immediate SIGKILL), so the sheriff sends SIGINT and 7 s itself.
  const SheriffConfig config = Config(R"(
    cmd "plain" { exec = "sleep 60"; deputy = "procman-host"; }
    cmd "custom" { exec = "sleep 61"; deputy = "procman-host"; stop_signal = 15; stop_time_allowed = 2.5; })");
  std::optional<procman_lcm::orders_t> sent;
  bus.Subscribe<procman_lcm::orders_t>(
      "PM_ORDERS", [&](const procman_lcm::orders_t& orders, const MessageInfo&) { sent = orders; });
  Sheriff sheriff(bus, config, Named("test-sheriff"));
  procman_lcm::deputy_info_t info{};  // a deputy with nothing running, as procman's would report
  info.utime = NowUtime();
  info.deputy_id = "procman-host";
  bus.Publish("PM_INFO", info);
  ASSERT_TRUE(Until([&] { return sent.has_value(); }));
  std::map<std::string, procman_lcm::cmd_t> cmds;
  for (const auto& desired : sent->cmds) cmds[desired.cmd.command_id] = desired.cmd;
  ASSERT_EQ(cmds.size(), 2u);
  EXPECT_EQ(cmds["plain"].stop_signal, SIGINT);
  EXPECT_FLOAT_EQ(cmds["plain"].stop_time_allowed, 7.0f);
  EXPECT_EQ(cmds["custom"].stop_signal, SIGTERM);
  EXPECT_FLOAT_EQ(cmds["custom"].stop_time_allowed, 2.5f);
}

TEST_F(ProcmanTest, ASheriffAsksForPmInfoOnPmDiscoverWhenItStarts) {
  DeputyParams params = FastDeputy("alpha");
  params.info_period_s = 600;  // its periodic report would come far too late
  auto deputy = StartDeputy(params);
  bus.SpinFor(0.3);  // the deputy's first report is gone before the sheriff exists
  std::optional<procman_lcm::discovery_t> discover;
  bus.Subscribe<procman_lcm::discovery_t>(
      "PM_DISCOVER", [&](const procman_lcm::discovery_t& d, const MessageInfo&) { discover = d; });
  Sheriff sheriff(bus, Config(R"(cmd "c" { exec = "sleep 60"; deputy = "alpha"; })"), Named("late-sheriff"));
  ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }))
      << "the sheriff's PM_DISCOVER makes the deputy report at once";
  ASSERT_TRUE(discover);
  EXPECT_EQ(discover->transmitter_id, "late-sheriff");
  EXPECT_EQ(discover->nonce, 0) << "procman's sheriff sends nonce 0";
}

TEST_F(ProcmanTest, TwoDeputiesStartingAtOnceWithOneIdSeeEachOtherOnPmDiscover) {
  // As procman's deputy: during its discovery window a PM_DISCOVER with its
  // own id and another nonce is a second deputy starting now.
  DeputyParams params = FastDeputy("alpha");
  params.discovery_s = 0.5;
  params.nonce = 7;
  const auto other = bus.AddTimer(0.05, [&] {
    procman_lcm::discovery_t announce{};
    announce.utime = NowUtime();
    announce.transmitter_id = "alpha";
    announce.nonce = 8;
    bus.Publish("PM_DISCOVER", announce);
  });
  Deputy starting(bus, params);
  EXPECT_FALSE(starting.Discover()) << "another 'alpha' is announcing itself";
  bus.CancelTimer(other);

  // Its own announcements (same nonce) and a sheriff's (other id, nonce 0) are no conflict.
  const auto sheriff_like = bus.AddTimer(0.05, [&] {
    procman_lcm::discovery_t announce{};
    announce.utime = NowUtime();
    announce.transmitter_id = "some-sheriff";
    announce.nonce = 0;
    bus.Publish("PM_DISCOVER", announce);
  });
  Deputy alone(bus, params);
  EXPECT_TRUE(alone.Discover());
  bus.CancelTimer(sheriff_like);
}

// Signed orders and reports: a restart, future dates, forged reports.
class SignedProcmanTest : public ProcmanTest {
 protected:
  const std::vector<uint8_t> key = std::vector<uint8_t>(32, 0x5a);
  DeputyParams KeyedDeputy(const std::string& id) {
    DeputyParams params = FastDeputy(id);
    params.hmac_key = key;
    return params;
  }
  SheriffParams KeyedSheriff(const std::string& id) {
    SheriffParams params = Named(id);
    params.hmac_key = key;
    return params;
  }
  // Publishes orders signed for `session`, as a sheriff with the key would.
  void PublishSigned(const procman_lcm::orders_t& orders, int64_t session) {
    std::vector<uint8_t> bytes(static_cast<size_t>(orders.getEncodedSize()));
    orders.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    procman_lcm::orders_sig_t sig{};
    sig.utime = NowUtime();
    sig.deputy_id = orders.deputy_id;
    sig.orders_utime = orders.utime;
    sig.deputy_session = session;
    const Hmac mac = SignOrders(key, session, bytes.data(), bytes.size());
    std::copy(mac.begin(), mac.end(), sig.hmac);
    bus.Publish("PM_ORDERS_SIG", sig);
    bus.PublishRaw("PM_ORDERS", bytes.data(), bytes.size());
  }
};

TEST_F(SignedProcmanTest, OrdersCapturedBeforeADeputyRestartAreRefusedAfterIt) {
  auto deputy = StartDeputy(KeyedDeputy("alpha"));
  CollectOutput();
  const SheriffConfig config = Config(R"(cmd "c" { exec = "sleep 60"; deputy = "alpha"; })");
  std::vector<std::vector<uint8_t>> captured_orders, captured_sigs;
  bus.SubscribeRaw("PM_ORDERS", [&](const uint8_t* d, size_t n, const MessageInfo&) {
    captured_orders.emplace_back(d, d + n);
  });
  bus.SubscribeRaw("PM_ORDERS_SIG", [&](const uint8_t* d, size_t n, const MessageInfo&) {
    captured_sigs.emplace_back(d, d + n);
  });
  {
    Sheriff sheriff(bus, config, KeyedSheriff("right-key"));
    ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
    sheriff.StartCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kRunning); }));
    sheriff.StopCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kStopped); }));
  }
  // The signed orders that started c, and their signature.
  std::optional<std::pair<std::vector<uint8_t>, std::vector<uint8_t>>> start;
  for (const auto& bytes : captured_orders) {
    procman_lcm::orders_t orders{};
    if (orders.decode(bytes.data(), 0, static_cast<int>(bytes.size())) < 0) continue;
    if (orders.cmds.empty() || orders.cmds[0].force_quit) continue;
    for (const auto& sig_bytes : captured_sigs) {
      procman_lcm::orders_sig_t sig{};
      if (sig.decode(sig_bytes.data(), 0, static_cast<int>(sig_bytes.size())) < 0) continue;
      if (sig.orders_utime == orders.utime) start.emplace(bytes, sig_bytes);
    }
    if (start) break;
  }
  ASSERT_TRUE(start) << "captured the start orders";

  const int64_t first_session = deputy->session();
  deputy.reset();  // the deputy ends and starts again, with an empty memory of orders
  deputy = StartDeputy(KeyedDeputy("alpha"));
  EXPECT_NE(deputy->session(), first_session);
  bus.PublishRaw("PM_ORDERS_SIG", start->second.data(), start->second.size());
  bus.PublishRaw("PM_ORDERS", start->first.data(), start->first.size());
  ASSERT_TRUE(Until([&] { return OutputHas("", "signed for an earlier run of this deputy"); })) << output[""];
  bus.SpinFor(0.3);
  EXPECT_TRUE(deputy->AllStopped()) << "replayed orders started nothing";
  EXPECT_EQ(deputy->counters().orders_accepted, 0);
  EXPECT_EQ(deputy->counters().orders_refused, 1);
}

TEST_F(SignedProcmanTest, SignedOrdersDatedInTheFutureAreRefused) {
  auto deputy = StartDeputy(KeyedDeputy("alpha"));
  CollectOutput();
  procman_lcm::orders_t ahead = Orders("alpha", NowUtime() + 30'000'000);
  AddCommand(ahead, "c", "sleep 60", 1);
  PublishSigned(ahead, deputy->session());
  ASSERT_TRUE(Until([&] { return OutputHas("", "s in the future (more than 5 s: clock skew?)"); }))
      << output[""];
  EXPECT_TRUE(deputy->AllStopped());
  // It did not become "the last signed orders": orders dated now still run.
  procman_lcm::orders_t now = Orders("alpha", NowUtime());
  AddCommand(now, "c", "sleep 60", 1);
  PublishSigned(now, deputy->session());
  ASSERT_TRUE(Until([&] { return !deputy->AllStopped(); }));
  EXPECT_EQ(deputy->counters().orders_accepted, 1);
  deputy->StopAll();
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(SignedProcmanTest, AKeyedSheriffAdoptsOnlyFromSignedReports) {
  auto deputy = StartDeputy(KeyedDeputy("alpha"));
  const SheriffConfig config = Config(R"(cmd "c" { exec = "sleep 60"; deputy = "alpha"; })");
  {
    Sheriff sheriff(bus, config, KeyedSheriff("keyed"));
    // Before the deputy's own report: a forged one claiming c runs (runid 3).
    procman_lcm::deputy_info_t forged{};
    forged.utime = NowUtime();
    forged.deputy_id = "alpha";
    procman_lcm::cmd_status_t status{};
    status.cmd.command_id = "c";
    status.cmd.exec_str = "sleep 60";
    status.pid = 4242;
    status.actual_runid = 3;
    forged.cmds.push_back(status);
    forged.ncmds = 1;
    bus.Publish("PM_INFO", forged);
    ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("alpha"); }));
    bus.SpinFor(1.5);
    EXPECT_TRUE(deputy->AllStopped()) << "nobody ordered c to start";
    EXPECT_EQ(deputy->counters().starts, 0);
    EXPECT_EQ(sheriff.Command("c").state, CommandState::kStopped);
    EXPECT_GE(sheriff.infos_refused(), 1) << "once the deputy signs, unsigned reports for it are ignored";
    sheriff.StartCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kRunning); }));
  }
  // What really runs, reported in a signed PM_INFO, is adopted by the next sheriff.
  const int32_t pid = deputy->MakeInfo().cmds.at(0).pid;
  Sheriff next(bus, config, KeyedSheriff("next"));
  ASSERT_TRUE(Until([&] { return StateIs(next, "c", CommandState::kRunning); }));
  bus.SpinFor(0.5);
  EXPECT_EQ(next.Command("c").pid, pid) << "adopted, not restarted";
  EXPECT_EQ(deputy->counters().starts, 1);
  next.StopCommand("c");
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

TEST_F(SignedProcmanTest, AKeyedSheriffDrivesADeputyThatDoesNotSignButAdoptsNothingOfIt) {
  auto deputy = StartDeputy(FastDeputy("plain"));  // like procman's own deputy: no key
  const SheriffConfig config = Config(R"(cmd "c" { exec = "sleep 60"; deputy = "plain"; })");
  {
    Sheriff sheriff(bus, config, KeyedSheriff("keyed"));
    ASSERT_TRUE(Until([&] { return sheriff.HeardDeputy("plain"); }));
    sheriff.StartCommand("c");
    ASSERT_TRUE(Until([&] { return StateIs(sheriff, "c", CommandState::kRunning); }));
  }
  Sheriff next(bus, config, KeyedSheriff("next"));
  ASSERT_TRUE(Until([&] { return deputy->AllStopped() && StateIs(next, "c", CommandState::kStopped); }))
      << "an unsigned report of a running command is not adopted: the sheriff's state says stopped";
}

// The exec string of a command whose child leaves its session and process
// group (setsid) and is orphaned, as a daemon would be; it writes the
// daemon's pid to `pid_file`. `then` runs afterwards in the main process.
std::string Daemonising(const std::string& pid_file, const std::string& then) {
  return "sh -c 'setsid sh -c \"sleep 1000 & echo \\$! > " + pid_file + "\"; " + then + "'";
}

// Pids of the processes whose argv is exactly `argv`.
std::vector<pid_t> ProcessesRunning(const std::vector<std::string>& argv) {
  std::string wanted;
  for (const auto& arg : argv) wanted += arg + '\0';
  std::vector<pid_t> found;
  for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
    const std::string name = entry.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(entry.path() / "cmdline", std::ios::binary);
    const std::string cmdline((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmdline == wanted) found.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return found;
}

pid_t ReadPid(const std::string& path) {
  std::ifstream in(path);
  pid_t pid = 0;
  in >> pid;
  return pid;
}

TEST_F(ProcmanTest, AStopReachesDescendantsThatDaemonised) {
  auto deputy = StartDeputy(FastDeputy("alpha"));
  const std::string dir =
      std::filesystem::temp_directory_path() / ("procman_daemon_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::map<std::string, procman_lcm::cmd_status_t> reported;
  bus.Subscribe<procman_lcm::deputy_info_t>("PM_INFO",
                                            [&](const procman_lcm::deputy_info_t& info, const MessageInfo&) {
                                              reported.clear();
                                              for (const auto& c : info.cmds) reported[c.cmd.command_id] = c;
                                            });
  std::vector<pid_t> daemons;
  auto gone = [](pid_t pid) { return kill(pid, 0) != 0; };

  // 1. The command runs on; its daemon is stopped with it.
  procman_lcm::orders_t orders = Orders("alpha", NowUtime());
  AddCommand(orders, "runs_on", Daemonising(dir + "/a", "exec sleep 60"), 1);
  bus.Publish("PM_ORDERS", orders);
  ASSERT_TRUE(Until([&] { return ReadPid(dir + "/a") > 0; }));
  daemons.push_back(ReadPid(dir + "/a"));
  ASSERT_FALSE(gone(daemons[0]));
  ASSERT_TRUE(Until([&] { return reported.count("runs_on") && reported["runs_on"].pid != 0; }));
  EXPECT_NE(getpgid(daemons[0]), reported["runs_on"].pid) << "the daemon left the command's process group";
  procman_lcm::orders_t stop = Orders("alpha", NowUtime());
  AddCommand(stop, "runs_on", Daemonising(dir + "/a", "exec sleep 60"), 1, true);
  bus.Publish("PM_ORDERS", stop);
  ASSERT_TRUE(Until([&] { return reported.count("runs_on") && reported["runs_on"].pid == 0; }));
  EXPECT_TRUE(Until([&] { return gone(daemons[0]); })) << "nothing of it survives a stop";
  EXPECT_EQ(deputy->counters().kills, 0) << "the daemon obeyed the stop signal: no SIGKILL needed";

  // 2. The command's main process ends at once (setsid forks, as the command
  // leads its process group), leaving the daemon; a unique sleep time marks it.
  const std::string marker = "1000." + std::to_string(getpid());
  procman_lcm::orders_t once = Orders("alpha", NowUtime());
  AddCommand(once, "leaves", "setsid sh -c 'sleep " + marker + " & sleep 0.2'", 1);
  bus.Publish("PM_ORDERS", once);
  ASSERT_TRUE(Until([&] {
    return reported.count("leaves") && reported["leaves"].actual_runid == 1 && reported["leaves"].pid == 0;
  }));
  EXPECT_TRUE(Until([&] {
    return ProcessesRunning({"sleep", marker}).empty();
  })) << "when the main process ends, what it left below it goes too";
  for (pid_t pid : ProcessesRunning({"sleep", marker})) daemons.push_back(pid);

  for (pid_t pid : daemons) {
    if (!gone(pid)) kill(pid, SIGKILL);  // do not leave them behind when the test fails
  }
  std::filesystem::remove_all(dir);
  deputy->StopAll();
  ASSERT_TRUE(Until([&] { return deputy->AllStopped(); }));
}

}  // namespace
}  // namespace frontel::procman
