// bench_shift: frontel-tsdf's KinFu LS shifts on a recorded state. A
// frontel-tsdf checkpoint folder (a demo's RUN_DIR/tsdf: the volume, Ω, the
// TSDF point cloud and Σ/Φ after a whole task) is restored, then the volume
// is shifted by E/3 along +x, +y, -x, -y, +z, -z in turn (back where it
// began), as a moving camera shifts it. Each shift is timed (wall and CPU,
// with its extraction and its parts); the digests of the voxels, of the
// element map and of the point cloud after the round are printed, so a
// change that must not change a shift's result can be held to them.
// Writes JSON to stdout and --benchmark_out.
//
//   bench_shift --state DIR [--benchmark_out FILE] [--threads N]

#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "frontel/common/cli.h"
#include "frontel/common/machine.h"
#include "frontel/common/time.h"
#include "frontel/tsdf/checkpoint.h"
#include "frontel/tsdf/fusion.h"

namespace frontel::tsdf {
namespace {

constexpr uint64_t kFnvBasis = 1469598103934665603ull, kFnvPrime = 1099511628211ull;

uint64_t Mix(uint64_t h, const void* data, size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) h = (h ^ p[i]) * kFnvPrime;
  return h;
}

uint64_t VoxelDigest(const TsdfVolume& volume) {
  const int nb = volume.blocks_per_edge();
  uint64_t h = kFnvBasis;
  for (int z = 0; z < nb; ++z)
    for (int y = 0; y < nb; ++y)
      for (int x = 0; x < nb; ++x) h = Mix(h, volume.block_data(x, y, z), TsdfVolume::kBlockVoxels * sizeof(Voxel));
  return h;
}

// Order-free: the sum of each voxel's own hash (the cloud's iteration order
// is its container's, not a result).
uint64_t CloudDigest(const TsdfFusion& fusion) {
  uint64_t sum = 0;
  fusion.ForEachCloudVoxel([&](const Eigen::Vector3i& k, const Voxel& v) {
    uint64_t h = Mix(kFnvBasis, k.data(), 3 * sizeof(int));
    sum += Mix(h, &v, sizeof(v));
  });
  return sum;
}

// Ω leaf by leaf in the tree's order: its structure, not only its voxels
// (a checkpoint writes its leaves).
uint64_t OmegaDigest(const EmptyOctree& omega) {
  uint64_t h = kFnvBasis;
  constexpr int kHalf = 1 << 15;  // the fusion's Ω (depth 16)
  omega.ForEachLeafInBox(Eigen::Vector3i::Constant(-kHalf), Eigen::Vector3i::Constant(kHalf - 1),
                         [&](const Eigen::Vector3i& o, int edge, uint16_t w, const uint16_t* brick) {
                           h = Mix(h, o.data(), 3 * sizeof(int));
                           h = Mix(h, &edge, sizeof(edge));
                           h = Mix(h, &w, sizeof(w));
                           if (brick) h = Mix(h, brick, EmptyOctree::kBrickVoxels * sizeof(uint16_t));
                         });
  const int64_t nodes = omega.NodeCount();
  return Mix(h, &nodes, sizeof(nodes));
}

uint64_t StoreDigest(const map::ElementMap& store) {
  uint64_t h = kFnvBasis;
  for (const auto& [key, block] : store.blocks()) {  // std::map: key order
    h = Mix(h, key.data(), sizeof(key));
    for (const auto* elements : {&block.surfels, &block.frontels})
      for (const map::Element& e : *elements) {
        h = Mix(h, e.position_W.data(), 3 * sizeof(float));
        h = Mix(h, e.normal_W.data(), 3 * sizeof(float));
      }
  }
  return h;
}

int Run(int argc, char** argv) {
  CommandLine args(argc, argv, 1, {});
  const std::string out_path = args.String("benchmark_out", "");
  args.String("benchmark_out_format", "json");
  const std::string state = args.String("state", "");
  const int threads = static_cast<int>(args.Int("threads", std::max(1u, std::thread::hardware_concurrency())));
  args.Finish();
  if (state.empty()) throw std::invalid_argument("--state DIR (a frontel-tsdf checkpoint folder) is required");
  // Load renames refused files: read a copy.
  const std::filesystem::path copy = std::filesystem::temp_directory_path() / "frontel_bench_shift";
  std::filesystem::remove_all(copy);
  std::filesystem::copy(state, copy);

  VolumeParams params;  // the demo's (config/system.yaml): 512 voxels of 2.9 mm, v_max 3 cm, w <= 128
  params.threads = threads;
  TsdfFusion fusion(params, Eigen::Vector3d(0, 0, 0.7));
  CheckpointParams cp;
  cp.dir = copy.string();
  TsdfCheckpointer checkpointer(cp);
  const CheckpointLoadResult load = checkpointer.Load(fusion);
  std::filesystem::remove_all(copy);
  if (!load.restored) throw std::runtime_error("no usable checkpoint in " + state);
  const size_t cloud = fusion.cloud_size();
  const int64_t omega_nodes = fusion.omega().NodeCount();
  std::cerr << "bench_shift: restored " << load.files_applied << " files; point cloud " << cloud
            << " voxels, Ω " << omega_nodes << " nodes, " << fusion.store().surfel_count() << " surfels, "
            << fusion.store().frontel_count() << " frontels\n";

  const double E = params.resolution * params.voxel_m;
  const Eigen::Vector3d steps[6] = {{1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
  std::ostringstream shifts;
  double wall_sum = 0, cpu_sum = 0;
  for (int i = 0; i < 6; ++i) {
    const double cpu0 = ProcessCpuSeconds(), wall0 = MonotonicSeconds();
    fusion.ShiftTo(fusion.volume().Center_W() + steps[i] * (E / 3));
    const double wall_ms = 1e3 * (MonotonicSeconds() - wall0), cpu_ms = 1e3 * (ProcessCpuSeconds() - cpu0);
    wall_sum += wall_ms;
    cpu_sum += cpu_ms;
    const FusionStats& s = fusion.stats();
    std::cerr << "bench_shift " << i << ": " << wall_ms << " ms (CPU " << cpu_ms << "): extraction "
              << s.last_extraction_ms << ", out " << s.last_shift_out_ms << ", move " << s.last_shift_move_ms
              << ", in " << s.last_shift_in_ms << "; point cloud " << fusion.cloud_size() << "\n";
    shifts << (i ? ",\n    " : "") << "{\"ms\": " << wall_ms << ", \"cpu_ms\": " << cpu_ms
           << ", \"extraction_ms\": " << s.last_extraction_ms << ", \"out_ms\": " << s.last_shift_out_ms
           << ", \"move_ms\": " << s.last_shift_move_ms << ", \"in_ms\": " << s.last_shift_in_ms
           << ", \"cloud_voxels\": " << fusion.cloud_size() << "}";
  }
  const uint64_t voxels = VoxelDigest(fusion.volume()), store = StoreDigest(fusion.store()),
                 cloud_digest = CloudDigest(fusion), omega_digest = OmegaDigest(fusion.omega());
  std::cerr << "bench_shift: mean " << wall_sum / 6 << " ms (CPU " << cpu_sum / 6 << "); digests: voxels "
            << std::hex << voxels << ", element map " << store << ", point cloud " << cloud_digest << ", Ω " << omega_digest << std::dec
            << "\n";
  std::ostringstream json;
  json << "{\n  \"benchmark\": \"shift\",\n  \"machine\": \"" << MachineDescription() << "\",\n  \"threads\": "
       << threads << ",\n  \"state\": \"" << state << "\",\n  \"volume\": " << params.resolution
       << ",\n  \"voxel_m\": " << params.voxel_m << ",\n  \"by\": \"E/3\",\n  \"cloud_voxels\": " << cloud
       << ",\n  \"omega_nodes\": " << omega_nodes << ",\n  \"mean_ms\": " << wall_sum / 6
       << ",\n  \"mean_cpu_ms\": " << cpu_sum / 6 << ",\n  \"shifts\": [\n    " << shifts.str()
       << "\n  ],\n  \"voxel_digest\": \"" << std::hex << voxels << "\",\n  \"element_map_digest\": \"" << store
       << "\",\n  \"cloud_digest\": \"" << cloud_digest << "\",\n  \"omega_digest\": \"" << omega_digest << std::dec
       << "\"\n}\n";
  std::cout << json.str();
  if (!out_path.empty()) std::ofstream(out_path) << json.str();
  return 0;
}

}  // namespace
}  // namespace frontel::tsdf

int main(int argc, char** argv) {
  try {
    return frontel::tsdf::Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "bench_shift: " << error.what() << "\n";
    return 2;
  }
}
