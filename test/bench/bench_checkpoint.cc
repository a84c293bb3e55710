// bench_checkpoint: frontel-tsdf's checkpoint at the demo's volume (512³ ×
// 2.9 mm): the living room fused (5 frames), shifted by E/3 (Ω and the point
// cloud fill), a POI cleared and extracted; then a full checkpoint, an
// incremental one after two more frames and an OBSERVE, one after nothing,
// and the restore of the chain. With --state DIR the state is a frontel-tsdf
// checkpoint folder instead (a demo's RUN_DIR/tsdf: a whole task's volume,
// Ω, point cloud and Σ/Φ), and "after_observe" follows a shift by E/3 and an
// OBSERVE, as each view of a task does. Writes JSON (sizes in bytes, times
// in s) to stdout and --benchmark_out.
//
//   bench_checkpoint [--benchmark_out FILE] [--frames N] [--dir DIR] [--state DIR]

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "frontel/common/cli.h"
#include "frontel/common/dataset.h"
#include "frontel/common/depth_png.h"
#include "frontel/common/machine.h"
#include "frontel/tsdf/checkpoint.h"
#include "frontel/tsdf/fusion.h"
#include "support/paths.h"

namespace frontel::tsdf {
namespace {

double Since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string Record(const char* name, const CheckpointWriteStats& s) {
  std::ostringstream o;
  o << "\"" << name << "\": {\"full\": " << (s.full ? "true" : "false") << ", \"items\": " << s.items
    << ", \"puts\": " << s.puts << ", \"deletes\": " << s.deletes << ", \"raw_bytes\": " << s.raw_bytes
    << ", \"file_bytes\": " << s.file_bytes << ", \"scan_s\": " << s.scan_s << ", \"write_s\": " << s.write_s
    << "}";
  std::cerr << "bench_checkpoint " << name << ": " << (s.full ? "full" : "incremental") << ", " << s.puts
            << " of " << s.items << " items, " << s.deletes << " deleted, " << s.file_bytes / 1e6 << " MB ("
            << s.raw_bytes / 1e6 << " MB raw), scan " << s.scan_s << " s, write " << s.write_s << " s\n";
  return o.str();
}

int Run(int argc, char** argv) {
  CommandLine args(argc, argv, 1, {});
  const std::string out_path = args.String("benchmark_out", "");
  args.String("benchmark_out_format", "json");
  const int frames = static_cast<int>(args.Int("frames", 5));
  std::string dir = args.String("dir", "");
  const std::string state = args.String("state", "");
  args.Finish();
  if (dir.empty()) dir = (std::filesystem::temp_directory_path() / "frontel_bench_checkpoint").string();
  std::filesystem::remove_all(dir);
  VolumeParams params;  // the demo's: 512 voxels of 2.9 mm, v_max 3 cm
  const double E = params.resolution * params.voxel_m;
  Dataset dataset;
  auto depth = [&](int i) {
    return DepthToMetres(ReadDepthPng(dataset.frames[i].depth_path), dataset.depth_unit_m);
  };
  Poi poi{"poi", Eigen::Vector3d::Zero(), 0.2};
  Eigen::Vector3d start_W(0, 0, 0.7);
  if (state.empty()) {
    dataset = LoadOpen3dDataset(test::DataDir() + "/livingroom1-clean-micro");
    dataset.camera.min_range_m = 0.0;
    dataset.camera.max_range_m = 3.0;
    if (dataset.frames.size() < static_cast<size_t>(frames + 2)) throw std::invalid_argument("too few frames");
    start_W = dataset.frames[0].X_WC * Eigen::Vector3d(0, 0, E / 2);
    poi.center_W = dataset.frames[0].X_WC * Eigen::Vector3d(0, 0, 1.5);
  }
  TsdfFusion fusion(params, start_W);
  if (state.empty()) {
    for (int i = 0; i < frames; ++i) fusion.Integrate(depth(i), dataset.camera, dataset.frames[i].X_WC);
    fusion.ShiftTo(fusion.volume().Center_W() + dataset.frames[0].X_WC.linear() * Eigen::Vector3d(E / 3, 0, 0));
    fusion.InitPois({poi});
    fusion.Observe();
  } else {
    const std::filesystem::path copy = std::filesystem::temp_directory_path() / "frontel_bench_checkpoint_state";
    std::filesystem::remove_all(copy);
    std::filesystem::copy(state, copy);  // Load renames refused files: read a copy
    CheckpointParams in;
    in.dir = copy.string();
    TsdfCheckpointer reader(in);
    const bool restored = reader.Load(fusion).restored;
    std::filesystem::remove_all(copy);
    if (!restored) throw std::runtime_error("no usable checkpoint in " + state);
    poi.center_W = fusion.volume().Center_W();
  }
  int64_t touched = 0;
  const int nb = fusion.volume().blocks_per_edge();
  for (int z = 0; z < nb; ++z)
    for (int y = 0; y < nb; ++y)
      for (int x = 0; x < nb; ++x) touched += fusion.volume().BlockTouched(x, y, z);
  std::cerr << "bench_checkpoint state: " << touched << " of " << int64_t{nb} * nb * nb
            << " blocks touched, cloud " << fusion.cloud_size() << " voxels, Ω " << fusion.omega().NodeCount()
            << " nodes, " << fusion.store().surfel_count() << " surfels, " << fusion.store().frontel_count()
            << " frontels\n";

  CheckpointParams cp;
  cp.dir = dir;
  cp.full_ratio = 100.0;  // keep the chain: the bench restores it
  TsdfCheckpointer checkpointer(cp);
  const std::vector<uint8_t> service(4096, 7);  // about the service's share (acks, ids)
  const CheckpointWriteStats full = checkpointer.Write(fusion, service);
  if (state.empty()) {
    for (int i = frames; i < frames + 2; ++i) fusion.Integrate(depth(i), dataset.camera, dataset.frames[i].X_WC);
  } else {
    fusion.ShiftTo(fusion.volume().Center_W() + Eigen::Vector3d(E / 3, 0, 0));
  }
  fusion.Observe();
  const CheckpointWriteStats observe = checkpointer.Write(fusion, service);
  const CheckpointWriteStats idle = checkpointer.Write(fusion, service);

  const auto t0 = std::chrono::steady_clock::now();
  TsdfFusion restored(params, start_W);
  TsdfCheckpointer reader(cp);
  const CheckpointLoadResult load = reader.Load(restored);
  const double load_s = Since(t0);
  const int64_t unknown = fusion.UnknownInPois({poi}), unknown_restored = restored.UnknownInPois({poi});
  std::cerr << "bench_checkpoint restore: " << load.files_applied << " files in " << load_s
            << " s; unknown voxels in the POI " << unknown << " live, " << unknown_restored << " restored\n";
  if (!load.restored || unknown != unknown_restored) throw std::runtime_error("the restored state differs");

  std::ostringstream json;
  json << "{\n  \"benchmark\": \"checkpoint\",\n  \"machine\": \"" << MachineDescription()
       << "\",\n  \"volume\": " << params.resolution << ",\n  \"voxel_m\": " << params.voxel_m
       << ",\n  \"frames\": " << frames << ",\n  \"blocks_touched\": " << touched
       << ",\n  \"cloud_voxels\": " << fusion.cloud_size()
       << ",\n  \"omega_nodes\": " << fusion.omega().NodeCount()
       << ",\n  \"surfels\": " << fusion.store().surfel_count()
       << ",\n  \"frontels\": " << fusion.store().frontel_count() << ",\n  " << Record("full", full)
       << ",\n  " << Record("after_observe", observe) << ",\n  " << Record("unchanged", idle)
       << ",\n  \"restore_s\": " << load_s << ",\n  \"restore_files\": " << load.files_applied
       << ",\n  \"unknown_in_poi\": " << unknown << ",\n  \"unknown_in_poi_restored\": " << unknown_restored
       << "\n}\n";
  std::cout << json.str();
  if (!out_path.empty()) std::ofstream(out_path) << json.str();
  std::filesystem::remove_all(dir);
  return 0;
}

}  // namespace
}  // namespace frontel::tsdf

int main(int argc, char** argv) {
  try {
    return frontel::tsdf::Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "bench_checkpoint: " << error.what() << "\n";
    return 2;
  }
}
