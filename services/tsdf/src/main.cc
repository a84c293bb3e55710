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
//   frontel-tsdf fuse RUN.lcmlog --out DIR [--snapshot FILE] [--config FILE]
//                [--source auto|posed|raw] [--extract-at-end] [--frames N] ...
//       the same from an LCM log (service/log_fusion.h): DEPTH_FRAME, or
//       DEPTH_RAW + JOINT_STATE posed with frontel-sensor's code, with the
//       log's POI_INITs and OBSERVEs, every frame in order, through the
//       service's own handling; the snapshot is the map frontel-map would
//       hold (its digest is printed, as the map's heartbeat reports it).
//   frontel-tsdf [run] [--config FILE] [--checkpoint-dir DIR] [--max-pending-frames N]
//       the LCM service: DEPTH_FRAME, POI_INIT, OBSERVE, SCORE_REQUEST (RCP/RCV)
//       in; MAP_DELTA, COLLISION_MAP, TSDF_ACK, SCORE_RESULT, TSDF_STATUS, HEARTBEAT
//       out.
//       Checkpoints its state to DIR (else services.frontel-tsdf.checkpoint.dir)
//       and restores it at start-up.
// Exit status 0 on success, 1 on a runtime failure, 2 on bad usage/config.

#include <chrono>
#include <cstdio>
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
#include "frontel/robot/robot_model.h"
#include "frontel/posing/frame_poser.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ply.h"
#include "frontel/tsdf/tsdf_params.h"
#include "frontel/tsdf/tsdf_volume.h"
#include "services/tsdf/service/log_fusion.h"
#include "services/tsdf/service/tsdf_service.h"

namespace frontel::tsdf {
namespace {

constexpr char kProcess[] = "frontel-tsdf";

constexpr char kUsage[] =
    "usage: frontel-tsdf [run] [--config FILE] [--checkpoint-dir DIR] [--max-pending-frames N]\n"
    "           the fusion service (DEPTH_FRAME, POI_INIT, OBSERVE, SCORE_REQUEST RCP/RCV in;\n"
    "           MAP_DELTA, COLLISION_MAP, TSDF_ACK, SCORE_RESULT, TSDF_STATUS out); checkpoints\n"
    "           its state to DIR (default services.frontel-tsdf.checkpoint.dir) and restores it\n"
    "           at start; N frames wait for fusion before the oldest is dropped (default\n"
    "           services.frontel-tsdf.max_pending_frames; a replay queues up to 64)\n"
    "       frontel-tsdf fuse DIR --out DIR [--config FILE] [--frames N] [--resolution N]\n"
    "                         [--snapshot FILE [--block-size-m B]] [--fx F --fy F --cx C --cy C]\n"
    "                         [--voxel-m E] [--truncation-m T]\n"
    "           fuse a dataset folder (Open3D or TUM layout), write surfels.ply and\n"
    "           frontels.ply to --out and, with --snapshot, a map snapshot\n"
    "       frontel-tsdf fuse RUN.lcmlog --out DIR [--snapshot FILE] [--config FILE]\n"
    "                         [--source auto|posed|raw] [--extract-at-end] [--frames N]\n"
    "                         [--resolution N] [--voxel-m E] [--truncation-m T] [--block-size-m B]\n"
    "           fuse an LCM log: DEPTH_FRAME (posed) or DEPTH_RAW + JOINT_STATE (posed here as\n"
    "           frontel-sensor poses them; auto: DEPTH_FRAME when the log has it) with its\n"
    "           POI_INITs and OBSERVEs, as frontel-tsdf run would; extracts at the end when\n"
    "           the log has no OBSERVE (or with --extract-at-end); the snapshot is the map\n"
    "           frontel-map would hold; config from --config, FRONTEL_CONFIG or the nearest\n"
    "           config/system.yaml\n";

int FuseLogFile(const std::string& log_path, CommandLine& cli) {
  const std::string out = cli.String("out", "");
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(cli.String("config", "")));
  LogFusionOptions options;
  options.tsdf = system.ServiceParams<TsdfParams>(kProcess);
  options.tsdf.volume.resolution = static_cast<int>(cli.Int("resolution", options.tsdf.volume.resolution));
  options.tsdf.volume.voxel_m = cli.Double("voxel-m", options.tsdf.volume.voxel_m);
  options.tsdf.volume.truncation_m = cli.Double("truncation-m", options.tsdf.volume.truncation_m);
  options.max_frames = cli.Int("frames", -1);
  // The map's blocks: the tsdf's own delta_block_size_m, which the shipped
  // config keeps equal to services.frontel-map.block_size_m (the digest
  // depends on it), or --block-size-m.
  options.block_size_m = cli.Double("block-size-m", options.tsdf.delta_block_size_m);
  const std::string snapshot = cli.String("snapshot", "");
  const std::string source = cli.String("source", "auto");
  options.extract_at_end = cli.Flag("extract-at-end");
  cli.Finish();
  if (out.empty()) throw UsageError("fuse needs --out DIR");
  if (source == "auto") {
    options.source = LogFusionOptions::Source::kAuto;
  } else if (source == "posed") {
    options.source = LogFusionOptions::Source::kPosed;
  } else if (source == "raw") {
    options.source = LogFusionOptions::Source::kRaw;
  } else {
    throw UsageError("--source must be auto, posed or raw (got '" + source + "')");
  }
  if (!(options.block_size_m > 0)) throw UsageError("--block-size-m must be positive");
  options.tsdf.volume.Validate();
  options.channels = system.channels;
  options.sensor = system.ServiceParams<sensor::SensorParams>("frontel-sensor");
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  options.X_FC = robot_params.HandEye();
  // Only raw frames need the arm, but a config whose URDF does not load is wrong either way.
  options.robot = std::make_shared<robot::RobotModel>(robot::RobotModel::FromUrdfFile(
      system.ResolvePath(robot_params.urdf), robot_params.base_link, robot_params.flange_link));
  options.tsdf.checkpoint.dir.clear();  // offline: no checkpoints
  std::cerr << "config " << system.source() << "\n"
            << config::ToString(options.tsdf, std::string("services.") + kProcess);

  const auto t0 = std::chrono::steady_clock::now();
  const LogFusionResult r = FuseLog(log_path, options);
  const auto t1 = std::chrono::steady_clock::now();
  std::filesystem::create_directories(out);
  WritePly(out + "/surfels.ply", r.surfels);
  WritePly(out + "/frontels.ply", r.frontels);
  if (!snapshot.empty()) {
    map::WriteSnapshot(*r.map, snapshot);
    FRONTEL_LOG(Info) << "wrote map snapshot " << snapshot << " (version " << r.map->version() << ")";
  }
  const map::MapCounts counts = r.map->Counts();
  FRONTEL_LOG(Info) << "read " << r.events << " events of " << log_path << " in "
                    << std::chrono::duration<double>(t1 - t0).count() << " s: " << r.frames_in_log << " on "
                    << r.frames_channel << ", " << r.frames_to_tsdf << " posed frames to the tsdf ("
                    << r.raw_dropped_no_pose << " without joint states, " << r.raw_dropped_moving
                    << " moving too fast, " << r.raw_dropped_overflow << " overflowed), " << r.frames_fused
                    << " fused, " << r.frames_idle_skipped << " at rest skipped, " << r.frames_bad << " bad; "
                    << r.poi_inits << " POI_INIT and " << r.observes << " OBSERVE (" << r.acks_ok << " ok, "
                    << r.acks_failed << " failed, " << r.acks_rejected << " rejected)"
                    << (r.idle_frames_fused ? ", frames at rest fused (no OBSERVE)" : "")
                    << (r.extracted_at_end ? ", extracted at the end" : "") << "; " << r.deltas
                    << " map deltas; " << r.messages_bad << " messages refused"
                    << (r.log_problem.empty() ? "" : "; the log ends early: " + r.log_problem);
  // One line a script can read: the numbers frontel-map's heartbeat reports.
  std::printf("map_version %lld map_digest %lld surfels %lld frontels %lld frames_fused %lld\n",
              static_cast<long long>(r.map->version()),
              static_cast<long long>(map::DigestCounter(map::DigestHash(r.map->blocks()))),
              static_cast<long long>(counts.surfels), static_cast<long long>(counts.frontels),
              static_cast<long long>(r.frames_fused));
  return r.frames_fused > 0 ? 0 : 1;
}

int Fuse(int argc, char** argv) {
  CommandLine cli(argc, argv, 2, {"extract-at-end"});
  const std::string dir = cli.Positional(1, 1, "one dataset folder or LCM log")[0];
  if (IsLcmLog(dir)) return FuseLogFile(dir, cli);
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
  const map::ElementMap& store = fusion.store();
  std::filesystem::create_directories(out);
  WritePly(out + "/surfels.ply", store.Surfels());
  WritePly(out + "/frontels.ply", store.Frontels());
  if (!snapshot.empty()) {
    // A map snapshot frontel-map can start from (and `frontel-map inspect` reads).
    map::MapStore map_store(block_size_m);
    map::MapDelta all;
    all.source = "frontel-tsdf fuse";
    all.delta_id = 1;
    all.surfels = store.Surfels();
    all.frontels = store.Frontels();
    map_store.Apply(all);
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
  const std::string max_pending = cli.String("max-pending-frames", "");
  cli.Finish();
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(config_file));
  auto params = system.ServiceParams<TsdfParams>(kProcess);
  if (!checkpoint_dir.empty()) params.checkpoint.dir = checkpoint_dir;
  // A replay (config/procman/replay.cfg) queues every frame rather than drop one as stale.
  if (!max_pending.empty()) {
    size_t used = 0;
    long n = 0;
    try {
      n = std::stol(max_pending, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != max_pending.size() || n < 1 || n > 64) {
      throw UsageError("--max-pending-frames must be an integer in [1, 64] (got '" + max_pending + "')");
    }
    params.max_pending_frames = static_cast<int>(n);
  }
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
