// frontel-deputy: runs the commands a procman sheriff orders on this host.
//
//   frontel-deputy [--id ID] [--allow PROCESS_SET.cfg] [--key KEY_FILE] [--config system.yaml]
//
// --id       deputy id (default: the hostname)
// --allow    allow-list mode: run only exec strings that appear in this process-set file
// --key      run only orders signed (HMAC-SHA256) with this shared key (procman/README.md)
//
// Exit status 0 after SIGINT/SIGTERM (its commands stopped first), 2 on bad
// usage or configuration, 3 if another deputy already runs with the same id.

#include <sys/prctl.h>

#include <csignal>
#include <cstdio>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/procman/deputy.h"
#include "frontel/procman/options.h"

namespace frontel {
namespace {

constexpr char kProcess[] = "frontel-deputy";
constexpr char kUsage[] =
    "usage: frontel-deputy [--id ID] [--allow PROCESS_SET.cfg] [--key KEY_FILE] [--config FILE]\n"
    "           run the commands a procman sheriff orders on this host\n"
    "  --id     deputy id (default: the hostname)\n"
    "  --allow  run only exec strings that appear in this process-set file\n"
    "  --key    run only orders signed (HMAC-SHA256) with this shared key\n";

void PutCounters(const Heartbeat::CounterSink& put, const procman::DeputyCounters& c) {
  put("orders_accepted", c.orders_accepted);
  put("orders_refused", c.orders_refused);
  put("commands_refused", c.commands_refused);
  put("starts", c.starts);
  put("respawns", c.respawns);
  put("kills", c.kills);
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  SystemConfig system;
  procman::DeputyParams params;
  try {
    CommandLine args(argc, argv, 1, {});
    system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
    params.deputy_id = args.String("id", "");
    params.reap_orphans = true;
    const std::string allow = args.String("allow", "");
    const std::string key = args.String("key", "");
    args.Finish();
    if (!allow.empty()) params.allowed_exec = procman::LoadAllowList(allow);
    if (!key.empty()) params.hmac_key = procman::LoadKeyFile(key);
  } catch (const std::exception& e) {
    throw UsageError(e.what());  // a bad config, allow list or key file is bad usage too
  }
  InstallStopSignals();
  std::signal(SIGPIPE, SIG_IGN);
  procman::PrependOwnDirectoryToPath();
  // Descendants that outlive their command are re-parented to us, so we can reap them.
  prctl(PR_SET_CHILD_SUBREAPER, 1);

  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  procman::Deputy deputy(bus, params, procman::ProcmanChannels::From(system.channels));
  if (!deputy.Discover()) {
    std::fprintf(stderr, "%s: another deputy already runs with id '%s'; exiting\n", kProcess,
                 deputy.id().c_str());
    return 3;
  }
  deputy.Start();
  heartbeat.SetState(heartbeat_t::STATE_READY);
  const Heartbeat::CounterRegistration counters =
      heartbeat.AddCounters([&](const Heartbeat::CounterSink& put) { PutCounters(put, deputy.counters()); });
  while (!StopRequested()) bus.SpinOnce(0.1);

  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  FRONTEL_LOG(Info) << "stopping every command";
  deputy.StopAll();
  // The deputy sends SIGKILL after each command's stop_time_allowed, so this ends.
  bus.SpinUntil([&] { return deputy.AllStopped(); }, 300.0);
  return 0;
}

}  // namespace
}  // namespace frontel

int main(int argc, char** argv) {
  return frontel::RunMain(
      frontel::kProcess, frontel::kUsage, argc, argv, [&] { return frontel::Main(argc, argv); }, 1);
}
