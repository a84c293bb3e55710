// frontel-scorer: SRP view scoring (paper Sec. III-C/D) for a shard of each
// SCORE_REQUEST, on a replica of Σ/Φ kept through the map sync client.
//
//   frontel-scorer [--config FILE]

#include <cstdio>

#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "services/scorer/scorer_service.h"

namespace frontel::scorer {
namespace {

constexpr char kProcess[] = "frontel-scorer";

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  CommandLine args(argc, argv, 1, {});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  args.Finish();
  InstallStopSignals();
  const auto params = system.ServiceParams<ScorerParams>(kProcess);
  params.Check();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-scorer");
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  ScorerService service(bus, system.channels, params, heartbeat.instance(), &heartbeat);
  FRONTEL_LOG(Info) << "backend " << service.backend() << " (" << service.backend_description() << "), shard "
                    << params.shard_index << " of " << params.num_shards << ", culling "
                    << (params.culling ? "on" : "off") << ", roll sharing " << (params.roll_sharing ? "on" : "off");
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested()) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  return 0;
}

}  // namespace
}  // namespace frontel::scorer

int main(int argc, char** argv) {
  return frontel::RunMain(
      "frontel-scorer", [&] { return frontel::scorer::Main(argc, argv); }, 2);
}
