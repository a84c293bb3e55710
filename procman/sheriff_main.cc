// frontel-sheriff: loads a process set, drives the deputies, shows a status table.
//
//   frontel-sheriff PROCESS_SET.cfg [--script NAME [--exit-when-done] [--script-timeout S]]
//                   [--lone [--deputy-id ID]] [--observer] [--start all|ID,GROUP...] [--output all|ID,ID...]
//                   [--output-dir DIR] [--table-period S] [--no-table] [--for S] [--id ID] [--key KEY_FILE]
//                   [--config system.yaml]
//
// --script          run this script of the process set
// --exit-when-done  exit when the script ends: 0 if it completed and no command failed, else 1
// --lone            embed a deputy and run every command on it (single machine)
// --observer        only watch: send no orders
// --start           start these commands or groups (or all) once their deputies are heard
// --output          stream these commands' output (prefixed with the command id)
// --output-dir      append every command's output to DIR/<command>.log
// --for             exit after S seconds (0: run until SIGINT/SIGTERM)
// --key             sign orders with this shared key (deputies started with --key need it)
//
// Exit status 2 on bad usage or a bad process-set file (the message names the line).

#include <sys/prctl.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <memory>
#include <sstream>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/procman/deputy.h"
#include "frontel/procman/options.h"
#include "frontel/procman/output_logs.h"
#include "frontel/procman/sheriff.h"

namespace frontel {
namespace {

constexpr char kProcess[] = "frontel-sheriff";
constexpr char kUsage[] =
    "usage: frontel-sheriff PROCESS_SET.cfg [--script NAME [--exit-when-done] [--script-timeout S]]\n"
    "                       [--lone [--deputy-id ID]] [--observer] [--start all|ID,GROUP...]\n"
    "                       [--output all|ID,ID...] [--output-dir DIR] [--table-period S] [--no-table]\n"
    "                       [--for S] [--id ID] [--key KEY_FILE] [--config FILE]\n"
    "           load a process set, drive the deputies, show a status table\n"
    "  --script          run this script of the process set\n"
    "  --exit-when-done  exit when the script ends: 0 if it completed and no command failed, else 1\n"
    "  --lone            embed a deputy and run every command on it (single machine)\n"
    "  --observer        only watch: send no orders\n"
    "  --start           start these commands or groups (or all) once their deputies are heard\n"
    "  --output          stream these commands' output (prefixed with the command id)\n"
    "  --output-dir      append every command's output to DIR/<command>.log (DIR/deputy-<id>.log)\n"
    "  --for             exit after S seconds (0: run until SIGINT/SIGTERM)\n"
    "  --key             sign orders with this shared key\n";

std::string LastExit(const procman::CommandView& view) {
  if (view.actual_runid == 0 || view.pid != 0) return "-";
  if (WIFEXITED(view.exit_code)) return "exit " + std::to_string(WEXITSTATUS(view.exit_code));
  if (WIFSIGNALED(view.exit_code)) return "signal " + std::to_string(WTERMSIG(view.exit_code));
  return "-";
}

void PrintTable(const procman::Sheriff& sheriff, const procman::ScriptRunner* script, bool clear) {
  std::ostringstream out;
  if (clear) out << "\033[H\033[2J";
  char line[256];
  std::snprintf(line, sizeof line, "%-24s %-16s %-10s %7s %6s %9s %8s %-10s\n", "command", "deputy", "state",
                "pid", "cpu%", "rss MB", "restarts", "last exit");
  out << line;
  for (const auto& v : sheriff.Commands()) {
    std::snprintf(line, sizeof line, "%-24s %-16s %-10s %7d %6.1f %9.1f %8d %-10s\n", v.config.id.c_str(),
                  v.config.deputy.c_str(), procman::StateName(v.state), v.pid, v.cpu_usage * 100.0,
                  v.mem_rss_bytes / 1048576.0, v.restarts, LastExit(v).c_str());
    out << line;
  }
  out << "deputies:";
  for (const auto& d : sheriff.Deputies()) out << " " << d;
  out << "\n";
  if (!sheriff.OtherSheriffs().empty()) {
    out << "WARNING: another sheriff drives these deputies:";
    for (const auto& s : sheriff.OtherSheriffs()) out << " " << s;
    out << "\n";
  }
  if (script) out << script->Describe() << "\n";
  std::fputs(out.str().c_str(), stdout);
  std::fflush(stdout);
}

std::set<std::string> SplitList(const std::string& text) {
  std::set<std::string> items;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) {
    if (!item.empty()) items.insert(item);
  }
  return items;
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  SystemConfig system;
  procman::SheriffConfig config;
  procman::SheriffParams params;
  std::string script_name, output, output_dir, lone_id, start;
  bool exit_when_done = false, lone = false, no_table = false;
  double table_period_s = 1, duration_s = 0, script_timeout_s = 60;
  try {
    CommandLine args(argc, argv, 1, {"exit-when-done", "lone", "observer", "no-table"});
    system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
    script_name = args.String("script", "");
    exit_when_done = args.Flag("exit-when-done");
    script_timeout_s = args.Double("script-timeout", script_timeout_s);
    lone = args.Flag("lone");
    lone_id = args.String("deputy-id", "");
    params.observer = args.Flag("observer");
    params.sheriff_id = args.String("id", "");
    output = args.String("output", "");
    output_dir = args.String("output-dir", "");
    start = args.String("start", "");
    table_period_s = args.Double("table-period", table_period_s);
    no_table = args.Flag("no-table");
    duration_s = args.Double("for", 0);
    const std::string key = args.String("key", "");
    const std::string process_set = args.Positional(1, 1, "one process-set file")[0];
    args.Finish();
    config = procman::SheriffConfig::LoadFile(process_set);
    if (!script_name.empty() && !config.scripts.count(script_name)) {
      throw std::invalid_argument("no script '" + script_name + "' in " + config.source);
    }
    if (exit_when_done && script_name.empty()) throw std::invalid_argument("--exit-when-done needs --script");
    if (lone && params.observer) throw std::invalid_argument("--lone and --observer exclude each other");
    if (params.observer && (!script_name.empty() || !start.empty())) {
      throw std::invalid_argument("an --observer cannot run scripts or start commands");
    }
    for (const auto& name : SplitList(start)) {
      if (name != "all" && !config.FindCommand(name) && config.CommandsInGroup(name).empty()) {
        throw std::invalid_argument("--start " + name + ": no such command or group in " + config.source);
      }
    }
    if (!(table_period_s > 0) || duration_s < 0 || !(script_timeout_s > 0)) {
      throw std::invalid_argument("--table-period and --script-timeout must be > 0, --for >= 0");
    }
    if (!key.empty()) params.hmac_key = procman::LoadKeyFile(key);
  } catch (const UsageError&) {
    throw;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProcess, e.what());
    return 2;
  }
  InstallStopSignals();
  std::signal(SIGPIPE, SIG_IGN);
  procman::PrependOwnDirectoryToPath();

  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  const auto channels = procman::ProcmanChannels::From(system.channels);

  std::unique_ptr<procman::Deputy> deputy;
  if (lone) {
    prctl(PR_SET_CHILD_SUBREAPER, 1);
    procman::DeputyParams deputy_params;
    deputy_params.deputy_id = lone_id;
    deputy_params.hmac_key = params.hmac_key;
    deputy_params.reap_orphans = true;
    deputy = std::make_unique<procman::Deputy>(bus, deputy_params, channels);
    if (!deputy->Discover()) {
      std::fprintf(stderr, "%s: a deputy '%s' already runs; --lone needs its own\n", kProcess,
                   deputy->id().c_str());
      return 3;
    }
    for (auto& command : config.commands) command.deputy = deputy->id();  // every command runs here
    deputy->Start();
  }

  procman::Sheriff sheriff(bus, config, params, channels);
  const std::set<std::string> shown = SplitList(output);
  std::unique_ptr<procman::OutputLogs> logs;
  if (!output_dir.empty()) {
    try {
      logs = std::make_unique<procman::OutputLogs>(output_dir);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "%s: %s\n", kProcess, e.what());
      return 2;
    }
  }
  if (!shown.empty() || logs) {
    sheriff.SetOutputHandler(
        [&](const std::string& deputy_id, const std::string& id, const std::string& text) {
          if (logs) logs->Write(deputy_id, id, text);
          if (!shown.count("all") && !shown.count(id)) return;
          std::istringstream lines(text);
          for (std::string l; std::getline(lines, l);) {
            std::printf("[%s] %s\n", id.empty() ? ("deputy " + deputy_id).c_str() : id.c_str(), l.c_str());
          }
          std::fflush(stdout);
        });
  }
  std::unique_ptr<procman::ScriptRunner> script;
  if (!script_name.empty())
    script = std::make_unique<procman::ScriptRunner>(sheriff, config, script_name, script_timeout_s);

  // --start: each name once its deputy has been heard (orders go only to deputies heard).
  std::set<std::string> to_start = SplitList(start);
  bus.AddTimer(0.1, [&] {
    for (auto it = to_start.begin(); it != to_start.end();) {
      std::vector<const procman::CommandConfig*> commands;
      if (*it == "all") {
        commands = config.CommandsInGroup("");
      } else if (const auto* command = config.FindCommand(*it)) {
        commands = {command};
      } else {
        commands = config.CommandsInGroup(*it);
      }
      bool heard = true;
      for (const auto* c : commands) heard = heard && sheriff.HeardDeputy(c->deputy);
      if (!heard) {
        ++it;
        continue;
      }
      for (const auto* c : commands) sheriff.StartCommand(c->id);
      it = to_start.erase(it);
    }
  });

  const bool clear = isatty(STDOUT_FILENO) && shown.empty();
  if (!no_table)
    bus.AddTimer(
        table_period_s, [&] { PrintTable(sheriff, script.get(), clear); }, table_period_s);
  bool warned_other = false;
  heartbeat.SetState(heartbeat_t::STATE_READY);
  FRONTEL_LOG(Info) << (params.observer ? "observing " : "sheriff '" + sheriff.id() + "' driving ")
                    << config.source << " (" << config.commands.size() << " commands)";

  int status = 0;
  const double end = duration_s > 0 ? MonotonicSeconds() + duration_s : 1e300;
  while (!StopRequested() && MonotonicSeconds() < end) {
    bus.SpinOnce(0.05);
    if (!warned_other && !sheriff.OtherSheriffs().empty()) {
      warned_other = true;
      std::fprintf(stderr, "%s: WARNING: another sheriff (%s) sends orders on this bus\n", kProcess,
                   sheriff.OtherSheriffs().begin()->c_str());
    }
    if (script && !script->done() && script->Step()) {
      bool any_failed = false;
      for (const auto& v : sheriff.Commands()) any_failed |= v.state == procman::CommandState::kFailed;
      status = script->failed() || any_failed ? 1 : 0;
      std::printf("script \"%s\" %s%s\n", script_name.c_str(),
                  script->failed() ? script->error().c_str() : "completed",
                  any_failed && !script->failed() ? ", but a command failed" : "");
      std::fflush(stdout);
      if (exit_when_done) break;
    }
  }
  if (!no_table) PrintTable(sheriff, script.get(), false);
  if (deputy) {
    deputy->StopAll();
    bus.SpinUntil([&] { return deputy->AllStopped(); }, 300.0);
  }
  return status;
}

}  // namespace
}  // namespace frontel

int main(int argc, char** argv) {
  return frontel::RunMain(
      frontel::kProcess, frontel::kUsage, argc, argv, [&] { return frontel::Main(argc, argv); }, 1);
}
