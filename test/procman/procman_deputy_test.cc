// The deputy and the sheriff in one process on memq://, with real child
// processes: start, report, stop (and kill), respawn with backoff, scripts,
// restarts, output, orders that must be refused, allow-list and signatures.

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <csignal>
#include <memory>

#include "frontel/common/bus.h"
#include "frontel/common/time.h"
#include "frontel/procman/deputy.h"
#include "frontel/procman/sheriff.h"
#include "procman_lcm/output_t.hpp"

namespace frontel::procman {
namespace {

constexpr double kTimeoutS = 10.0;  // generous: a loaded 2-core machine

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
  // /proc usage comes with the 1 Hz reports.
  ASSERT_TRUE(Until([&] {
    const auto v = sheriff.Command("busy");
    return v.cpu_usage > 0.05 && v.mem_rss_bytes > 0 && v.mem_vsize_bytes >= v.mem_rss_bytes;
  })) << "cpu "
      << sheriff.Command("busy").cpu_usage << " rss " << sheriff.Command("busy").mem_rss_bytes;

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

}  // namespace
}  // namespace frontel::procman
