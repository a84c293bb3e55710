// frontel-map: the versioned surfel/frontel store and its sync server.
//
//   frontel-map [run] [--config FILE] [--snapshot-dir DIR] [--for S]
//       serve MAP_DELTA and MAP_SYNC_REQUEST; MAP_STATUS, HEARTBEAT
//   frontel-map export --ply OUT [--snapshot FILE | --snapshot-dir DIR] [--config FILE]
//       the newest good snapshot (or FILE) as PLY: x y z normal_* radius frontel
//   frontel-map inspect SNAPSHOT
//       counts, bounds and version of a snapshot file
//
// Exit status 0 on success, 1 when a snapshot cannot be read, 2 on bad usage
// or configuration.

#include <cstdio>
#include <iostream>
#include <limits>

#include "frontel/bus/bus.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/map_model/ply.h"
#include "frontel/map_model/snapshot.h"

namespace frontel::map {
namespace {

constexpr char kProcess[] = "frontel-map";

constexpr char kUsage[] =
    "usage: frontel-map [run] [--config FILE] [--snapshot-dir DIR] [--for S]\n"
    "           serve MAP_DELTA and MAP_SYNC_REQUEST; MAP_STATUS, HEARTBEAT out\n"
    "       frontel-map export --ply OUT [--snapshot FILE | --snapshot-dir DIR] [--config FILE]\n"
    "           the newest good snapshot (or FILE) as PLY\n"
    "       frontel-map inspect SNAPSHOT\n"
    "           counts, bounds and version of a snapshot file\n";

int Inspect(const std::string& path) {
  MapStore store = ReadSnapshot(path);
  const MapCounts c = store.Counts();
  Eigen::Vector3f lo = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi = -lo;
  int64_t tombstones = 0;
  for (const auto& [key, block] : store.blocks()) {
    tombstones += block.empty() ? 1 : 0;
    for (const auto* part : {&block.surfels, &block.frontels}) {
      for (const Element& e : *part) {
        lo = lo.cwiseMin(e.position_W);
        hi = hi.cwiseMax(e.position_W);
      }
    }
  }
  std::printf("snapshot %s\n", path.c_str());
  std::printf("version %lld\nblock_size_m %g\nblocks %lld (and %lld emptied)\nsurfels %lld\nfrontels %lld\n",
              static_cast<long long>(store.version()), store.block_size_m(), static_cast<long long>(c.blocks),
              static_cast<long long>(tombstones), static_cast<long long>(c.surfels),
              static_cast<long long>(c.frontels));
  if (c.surfels + c.frontels > 0) {
    std::printf("bounds_min_W %.4f %.4f %.4f\nbounds_max_W %.4f %.4f %.4f\n", lo.x(), lo.y(), lo.z(), hi.x(),
                hi.y(), hi.z());
  }
  std::printf("applied_deltas %zu", store.applied().size());
  if (!store.applied().empty()) {
    std::printf(" (latest id %lld -> version %lld)", static_cast<long long>(store.applied().back().delta_id),
                static_cast<long long>(store.applied().back().version));
  }
  std::printf("\n");
  return 0;
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  int first = 1;
  std::string mode = "run";
  if (argc > 1 && argv[1][0] != '-') {
    mode = argv[1];
    first = 2;
  }
  if (mode != "run" && mode != "export" && mode != "inspect")
    throw UsageError("unknown command '" + mode + "'");

  CommandLine args(argc, argv, first, {});
  if (mode == "inspect") {
    const std::string file = args.Positional(1, 1, "one SNAPSHOT file")[0];
    args.Finish();
    try {
      return Inspect(file);
    } catch (const SnapshotError& e) {
      std::fprintf(stderr, "frontel-map: %s: %s\n", file.c_str(), e.what());
      return 1;
    }
  }

  const std::string config_file = args.String("config", "");
  const std::string snapshot_dir = args.String("snapshot-dir", "");
  SystemConfig system;
  MapParams params;
  std::string ply, snapshot;
  double duration_s = 0;
  if (mode == "export") {
    ply = args.String("ply", "");
    snapshot = args.String("snapshot", "");
  } else {
    duration_s = args.Double("for", 0);
  }
  args.Finish();
  system = SystemConfig::LoadFile(FindSystemConfig(config_file));
  params = system.ServiceParams<MapParams>(kProcess);
  if (!snapshot_dir.empty()) params.snapshot_dir = snapshot_dir;

  if (mode == "export") {
    if (ply.empty()) throw UsageError("export needs --ply OUT");
    std::unique_ptr<MapStore> store;
    if (!snapshot.empty()) {
      try {
        store = std::make_unique<MapStore>(ReadSnapshot(snapshot));
      } catch (const SnapshotError& e) {
        std::fprintf(stderr, "frontel-map: %s: %s\n", snapshot.c_str(), e.what());
        return 1;
      }
    } else {
      // The newest good snapshot and the deltas logged after it (a map server that was killed).
      LoadedMap loaded = LoadMapDirectory(params.snapshot_dir, params.block_size_m);
      for (const auto& r : loaded.rejected) std::fprintf(stderr, "frontel-map: skipped %s\n", r.c_str());
      for (const auto& p : loaded.log_problems) std::fprintf(stderr, "frontel-map: delta log %s\n", p.c_str());
      if (loaded.snapshot.empty() && loaded.deltas_replayed == 0) {
        std::fprintf(stderr, "frontel-map: no good snapshot in %s\n", params.snapshot_dir.c_str());
        return 1;
      }
      store = std::move(loaded.store);
      snapshot = (loaded.snapshot.empty() ? params.snapshot_dir + " (no snapshot)" : loaded.snapshot) +
                 (loaded.deltas_replayed > 0 ? " + " + std::to_string(loaded.deltas_replayed) + " logged deltas" : "");
    }
    WritePly(*store, ply);
    const MapCounts c = store->Counts();
    std::printf("exported %s (version %lld): %lld surfels, %lld frontels -> %s\n", snapshot.c_str(),
                static_cast<long long>(store->version()), static_cast<long long>(c.surfels),
                static_cast<long long>(c.frontels), ply.c_str());
    return 0;
  }

  InstallStopSignals();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-map");
  MapService service(params);
  Bus bus(system.EffectiveLcmUrl());
  MapServerNode node(bus, system, service, kProcess);
  FRONTEL_LOG(Info) << "serving on " << bus.url() << " as " << node.server_id() << ", map version "
                    << service.store().version();
  const double end =
      duration_s > 0 ? MonotonicSeconds() + duration_s : std::numeric_limits<double>::infinity();
  node.Run([&] { return StopRequested() || MonotonicSeconds() > end; });
  node.heartbeat().SetState(heartbeat_t::STATE_STOPPING);
  service.SaveSnapshotIfDirty();
  return 0;
}

}  // namespace
}  // namespace frontel::map

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::map::kProcess, frontel::map::kUsage, argc, argv,
                          [&] { return frontel::map::Main(argc, argv); });
}
