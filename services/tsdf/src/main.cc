// frontel-tsdf: the TSDF fusion process.
//
//   frontel-tsdf fuse DIR --out DIR [--config FILE] [--frames N]
//                [--resolution N] [--voxel-m E] [--truncation-m T]
//                [--snapshot FILE [--block-size-m B]] [--fx --fy --cx --cy]
//       fuses a dataset folder (Open3D layout: trajectory.log, depth/*.png,
//       camera_intrinsics.json; or TUM RGB-D: depth.txt, groundtruth.txt,
//       camera from --fx.. defaulting to 525, 525, 319.5, 239.5) with KinFu
//       LS shifting and writes Σ/Φ as surfels.ply and frontels.ply (x y z nx
//       ny nz radius, world frame) and, with --snapshot, a frontel-map
//       snapshot of them.
//   frontel-tsdf [run] [--config FILE] [--checkpoint-dir DIR]
//       the LCM service: DEPTH_FRAME, POI_INIT, OBSERVE, SCORE_REQUEST (RCP/RCV)
//       in; MAP_DELTA, COLLISION_MAP, TSDF_ACK, SCORE_RESULT, TSDF_STATUS, HEARTBEAT
//       out.
//       Checkpoints its state to DIR (else services.frontel-tsdf.checkpoint.dir)
//       and restores it at start-up.
// Exit status 0 on success, 1 on a runtime failure, 2 on bad usage/config.

#include <chrono>
#include <filesystem>
#include <limits>
#include <iostream>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/config.h"
#include "frontel/common/dataset.h"
#include "frontel/common/depth_png.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ply.h"
#include "frontel/tsdf/tsdf_params.h"
#include "frontel/tsdf/tsdf_volume.h"
#include "services/tsdf/service/map_delta.h"
#include "services/tsdf/service/tsdf_service.h"

namespace frontel::tsdf {
namespace {

constexpr char kProcess[] = "frontel-tsdf";

constexpr char kUsage[] =
    "usage: frontel-tsdf [run] [--config FILE] [--checkpoint-dir DIR]\n"
    "           the fusion service (DEPTH_FRAME, POI_INIT, OBSERVE, SCORE_REQUEST RCP/RCV in;\n"
    "           MAP_DELTA, COLLISION_MAP, TSDF_ACK, SCORE_RESULT, TSDF_STATUS out); checkpoints\n"
    "           its state to DIR (default services.frontel-tsdf.checkpoint.dir) and restores it\n"
    "           at start\n"
    "       frontel-tsdf fuse DIR --out DIR [--config FILE] [--frames N] [--resolution N]\n"
    "                         [--snapshot FILE [--block-size-m B]] [--fx F --fy F --cx C --cy C]\n"
    "                         [--voxel-m E] [--truncation-m T]\n"
    "           fuse a dataset folder (Open3D or TUM layout), write surfels.ply and\n"
    "           frontels.ply to --out and, with --snapshot, a map snapshot\n";

int Fuse(int argc, char** argv) {
  CommandLine cli(argc, argv, 2, {});
  const std::string dir = cli.Positional(1, 1, "one dataset folder")[0];
  const std::string out = cli.String("out", "");
  const std::string config_file = cli.String("config", "");
  TsdfParams params;
  if (!config_file.empty()) params = SystemConfig::LoadFile(config_file).ServiceParams<TsdfParams>(kProcess);
  params.volume.resolution = static_cast<int>(cli.Int("resolution", params.volume.resolution));
  params.volume.voxel_m = cli.Double("voxel-m", params.volume.voxel_m);
  params.volume.truncation_m = cli.Double("truncation-m", params.volume.truncation_m);
  const long max_frames = cli.Int("frames", -1);
  const std::string snapshot = cli.String("snapshot", "");
  PinholeCamera tum;  // TUM RGB-D ships no intrinsics in the folder
  tum.fx = cli.Double("fx", 525.0);
  tum.fy = cli.Double("fy", 525.0);
  tum.cx = cli.Double("cx", 319.5);
  tum.cy = cli.Double("cy", 239.5);
  const double block_size_m = cli.Double("block-size-m", 0.25);
  cli.Finish();
  if (out.empty()) throw UsageError("fuse needs --out DIR");
  params.volume.Validate();
  std::cerr << config::ToString(params, std::string("services.") + kProcess);

  Dataset dataset = LoadDataset(dir, tum);
  dataset.camera.min_range_m = params.min_depth_m;
  dataset.camera.max_range_m = params.max_depth_m;
  if (dataset.frames.empty()) throw std::runtime_error(dir + ": no frames");
  // KinFu LS: the volume starts centred E/2 ahead of the first camera and
  // shifts as the camera moves; each shift extracts the old volume first.
  const double e = params.volume.voxel_m;
  const double E = params.volume.resolution * e;
  TsdfFusion fusion(params.volume, dataset.frames[0].X_WC * Eigen::Vector3d(0, 0, E / 2));
  const size_t n = max_frames < 0 ? dataset.frames.size()
                                  : std::min(dataset.frames.size(), static_cast<size_t>(max_frames));
  double shift_ms = 0, shift_extraction_ms = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < n; ++i) {
    const cv::Mat depth = DepthToMetres(ReadDepthPng(dataset.frames[i].depth_path), dataset.depth_unit_m);
    const int shifts = fusion.stats().shifts;
    fusion.Integrate(depth, dataset.camera, dataset.frames[i].X_WC);
    if (fusion.stats().shifts != shifts) {
      shift_ms += fusion.stats().last_shift_ms;
      shift_extraction_ms += fusion.stats().last_extraction_ms;
    }
  }
  const auto t1 = std::chrono::steady_clock::now();
  fusion.Observe();
  const auto t2 = std::chrono::steady_clock::now();
  const ElementStore& store = fusion.store();
  std::filesystem::create_directories(out);
  WritePly(out + "/surfels.ply", store.Surfels(), e);
  WritePly(out + "/frontels.ply", store.Frontels(), e);
  if (!snapshot.empty()) {
    // A map snapshot frontel-map can start from (and `frontel-map inspect` reads).
    map::MapStore map_store(block_size_m);
    ElementDelta all;
    all.kind = ElementDelta::Kind::kBox;
    all.surfels = store.Surfels();
    all.frontels = store.Frontels();
    // Everything the elements span (the store covers what every shift extracted).
    all.box.lo = Eigen::Vector3i::Constant(std::numeric_limits<int>::max());
    all.box.hi = Eigen::Vector3i::Constant(std::numeric_limits<int>::min());
    for (const auto* part : {&all.surfels, &all.frontels}) {
      for (const Element& el : *part) {
        all.box.lo = all.box.lo.cwiseMin(el.k);
        all.box.hi = all.box.hi.cwiseMax(el.k);
      }
    }
    map_store.Apply(ToMapDelta({all}, e, "frontel-tsdf fuse", 1));
    map::WriteSnapshot(map_store, snapshot);
    FRONTEL_LOG(Info) << "wrote map snapshot " << snapshot << " (version " << map_store.version() << ")";
  }
  const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  FRONTEL_LOG(Info) << "fused " << n << " frames in " << ms(t0, t1) << " ms (" << ms(t0, t1) / n
                    << " ms/frame), extracted " << store.surfel_count() << " surfels and "
                    << store.frontel_count() << " frontels in " << ms(t1, t2) << " ms; "
                    << fusion.stats().shifts << " shifts (" << shift_ms << " ms moving voxels, "
                    << shift_extraction_ms << " ms extracting); wrote " << out << "/{surfels,frontels}.ply";
  return 0;
}

int Run(int argc, char** argv, int first) {
  CommandLine cli(argc, argv, first, {});
  const std::string config_file = cli.String("config", "");
  const std::string checkpoint_dir = cli.String("checkpoint-dir", "");
  cli.Finish();
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(config_file));
  auto params = system.ServiceParams<TsdfParams>(kProcess);
  if (!checkpoint_dir.empty()) params.checkpoint.dir = checkpoint_dir;
  params.volume.Validate();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, std::string("services.") + kProcess);
  InstallStopSignals();
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  TsdfService service(bus, system.channels, params, heartbeat);
  heartbeat.SetState(heartbeat_t::STATE_READY);
  service.Run([] { return StopRequested(); });
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  return 0;
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const std::string command = argc < 2 ? "" : argv[1];
  try {
    if (command == "fuse") return Fuse(argc, argv);
    if (command == "run") return Run(argc, argv, 2);
    if (command.empty() || command.rfind("--", 0) == 0) return Run(argc, argv, 1);
    throw UsageError("unknown command '" + command + "'");
  } catch (const UsageError&) {
    throw;
  } catch (const config::ConfigError& error) {
    FRONTEL_LOG(Error) << error.what();
    return 2;
  } catch (const std::invalid_argument& error) {
    FRONTEL_LOG(Error) << error.what();
    return 2;
  }
}

}  // namespace
}  // namespace frontel::tsdf

int main(int argc, char** argv) {
  return frontel::RunMain(
      frontel::tsdf::kProcess, frontel::tsdf::kUsage, argc, argv,
      [&] { return frontel::tsdf::Main(argc, argv); }, 1);
}
