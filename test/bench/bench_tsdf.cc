// TSDF fusion speed: ms per 640x480 frame of frontel's TsdfVolume (with
// unknown space, culling, threads) against Open3D's UniformTSDFVolume on the
// same frames of livingroom1-clean-micro in the same run, at 256³ and 512³,
// plus surfel/frontel extraction time per volume, a KinFu LS shift at the
// paper's 512³ / 2.9 mm (moving vs. extraction) and RCV/RCP ray casting.
//
//   ./frontel bench tsdf --out FILE [--frames N] [--sizes 256,512] [--repeat R] [--open3d 0] [--shift 0]
//
// A plain program (not Google Benchmark) because the record is ours: it takes
// --benchmark_out=FILE as the frontel script passes it and writes
//   {"machine": ..., "records": [{"volume", "voxel_m", "frames",
//     "frontel_ms_per_frame", "open3d_ms_per_frame", "speedup_vs_open3d", ...}]}
// Frames are picked evenly over the sequence; all are decoded before timing.

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../tsdf/open3d_reference.h"
#include "frontel/common/depth_image.h"
#include "frontel/tsdf/dataset.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ray_cast.h"
#include "frontel/tsdf/tsdf_volume.h"

namespace frontel::tsdf {
namespace {

// The volume of the benchmark: a 4 m cube holding the living room from the
// first camera (Open3D's examples use the same edge and truncation).
constexpr double kVolumeEdgeM = 4.0;
constexpr double kTruncationM = 0.04;
const Eigen::Vector3d kOrigin_W(-1.5, -2.0, -0.5);
constexpr double kMaxDepthM = 3.0;  // Open3D's default depth_trunc
constexpr int kRayCastViews = 4;    // timed, then extrapolated to 960

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

std::string Machine() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line, model = "unknown CPU";
  while (std::getline(cpuinfo, line))
    if (line.rfind("model name", 0) == 0) {
      model = line.substr(line.find(':') + 2);
      break;
    }
  std::ostringstream out;
  std::ifstream loadavg("/proc/loadavg");
  std::string load = "?";
  loadavg >> load;
  // The load says how much the shared machine was busy with other work.
  out << model << ", " << std::thread::hardware_concurrency()
      << " hardware threads, no GPU used, load average " << load << " at start";
  return out.str();
}

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out;
}

struct Record {
  int volume = 0;
  double voxel_m = 0;
  int frames = 0;
  double frontel_ms = 0, open3d_ms = 0, extract_ms = 0;
  size_t surfels = 0, frontels = 0;
  int64_t voxels_updated_per_frame = 0;
  int64_t blocks_updated_per_frame = 0;
};

int Run(int argc, char** argv) {
  std::string out_path, data_dir;
  int frames = 40, repeat = 1;
  bool with_open3d = true;  // --open3d 0 times ours alone (profiling)
  bool with_shift = true;   // --shift 0 skips the shift record
  std::vector<int> sizes = {256, 512};
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](const std::string& key) -> std::optional<std::string> {
      if (arg.rfind(key + "=", 0) == 0) return arg.substr(key.size() + 1);
      if (arg == key && i + 1 < argc) return std::string(argv[++i]);
      return std::nullopt;
    };
    if (auto v = value("--benchmark_out")) {
      out_path = *v;
    } else if (auto f = value("--benchmark_out_format")) {
      if (*f != "json") throw std::invalid_argument("bench_tsdf writes json only");
    } else if (auto n = value("--frames")) {
      frames = std::stoi(*n);
    } else if (auto r = value("--repeat")) {
      repeat = std::stoi(*r);
    } else if (auto sh = value("--shift")) {
      with_shift = *sh != "0";
    } else if (auto o = value("--open3d")) {
      with_open3d = *o != "0";
    } else if (auto d = value("--data")) {
      data_dir = *d;
    } else if (auto s = value("--sizes")) {
      sizes.clear();
      std::stringstream list(*s);
      for (std::string item; std::getline(list, item, ',');) sizes.push_back(std::stoi(item));
    } else {
      throw std::invalid_argument("bench_tsdf: unknown argument " + arg);
    }
  }
  if (data_dir.empty()) {
    const char* env = std::getenv("FRONTEL_DATA_DIR");
    const char* source = std::getenv("FRONTEL_SOURCE_DIR");
    data_dir = (env ? std::string(env) : std::string(source ? source : ".") + "/../shared/data") +
               "/livingroom1-clean-micro";
  }
  Dataset dataset = LoadOpen3dDataset(data_dir);
  dataset.camera.min_range_m = 0.0;
  dataset.camera.max_range_m = kMaxDepthM;
  frames = std::min<int>(frames, static_cast<int>(dataset.frames.size()));
  if (frames < 1 || repeat < 1) throw std::invalid_argument("bench_tsdf: --frames and --repeat must be >= 1");

  // Decode the frames once: the bench times fusion, not PNG decoding.
  std::vector<cv::Mat> depth_m;
  std::vector<std::shared_ptr<open3d::geometry::RGBDImage>> rgbd;
  std::vector<Isometry3> poses;
  for (int i = 0; i < frames; ++i) {
    const size_t index = static_cast<size_t>(i) * dataset.frames.size() / frames;
    const cv::Mat mm = ReadDepthPng(dataset.frames[index].depth_path);
    depth_m.push_back(DepthToMetres(mm, dataset.depth_unit_m));
    rgbd.push_back(test::Open3dRgbd(mm, kMaxDepthM));
    poses.push_back(dataset.frames[index].X_WC);
  }
  const auto intrinsic = test::Open3dIntrinsic(dataset.camera);

  std::vector<Record> records;
  for (int size : sizes) {
    Record record;
    record.volume = size;
    record.voxel_m = kVolumeEdgeM / size;
    record.frames = frames * repeat;
    VolumeParams params;
    params.resolution = size;
    params.voxel_m = record.voxel_m;
    params.truncation_m = kTruncationM;
    params.max_weight = 65535;  // Open3D does not cap weights
    const Eigen::Vector3i origin_k = (kOrigin_W / record.voxel_m).array().round().cast<int>();
    // Frame by frame, ours then Open3D's, so both see the same machine load
    // (the shared VM runs other builds); the best of the repeats counts.
    double best_ours = 1e30, best_open3d = 1e30;
    for (int r = 0; r < repeat; ++r) {
      TsdfVolume volume(params, origin_k);
      std::unique_ptr<open3d::pipelines::integration::UniformTSDFVolume> reference;
      if (with_open3d)
        reference = std::make_unique<open3d::pipelines::integration::UniformTSDFVolume>(
            kVolumeEdgeM, size, kTruncationM, open3d::pipelines::integration::TSDFVolumeColorType::NoColor,
            kOrigin_W);
      int64_t updated = 0, blocks = 0;
      double ours_ms = 0, open3d_ms = 0;
      for (int i = 0; i < frames; ++i) {
        const auto t0 = Clock::now();
        const IntegrationStats stats = volume.Integrate(depth_m[i], dataset.camera, poses[i]);
        updated += stats.voxels_updated;
        blocks += stats.blocks_updated;
        const auto t1 = Clock::now();
        if (reference) reference->Integrate(*rgbd[i], intrinsic, test::Open3dExtrinsic(poses[i]));
        const auto t2 = Clock::now();
        ours_ms += Ms(t0, t1);
        open3d_ms += Ms(t1, t2);
      }
      best_ours = std::min(best_ours, ours_ms / frames);
      best_open3d = std::min(best_open3d, open3d_ms / frames);
      record.voxels_updated_per_frame = updated / frames;
      record.blocks_updated_per_frame = blocks / frames;
      const auto t3 = Clock::now();
      const Extraction extraction = Extract(volume);
      const auto t4 = Clock::now();
      record.extract_ms = Ms(t3, t4);
      record.surfels = extraction.surfels.size();
      record.frontels = extraction.frontels.size();
    }
    record.frontel_ms = best_ours;
    record.open3d_ms = best_open3d;
    std::cerr << "bench_tsdf " << size << "^3: frontel " << best_ours << " ms/frame, Open3D " << best_open3d
              << " ms/frame, speedup " << best_open3d / best_ours << "x; extraction " << record.extract_ms
              << " ms (" << record.surfels << " surfels, " << record.frontels << " frontels)\n";
    records.push_back(record);
  }

  // KinFu LS shift at the paper's parameters (512³, 2.9 mm): fuse a few
  // frames, then shift by E/3 sideways; time the extraction of the old volume
  // against moving the voxels out (point cloud, Ω) and in.
  double shift_ms = 0, shift_extraction_ms = 0, ray_cast_ms_per_view = 0;
  size_t shift_cloud = 0;
  int64_t shift_omega_nodes = 0, shift_omega_voxels = 0;
  if (with_shift) {
    VolumeParams params;
    params.resolution = 512;
    params.voxel_m = 0.0029;
    params.truncation_m = 0.03;
    const double E = params.resolution * params.voxel_m;
    TsdfFusion fusion(params, poses[0] * Eigen::Vector3d(0, 0, E / 2));
    for (int i = 0; i < std::min(frames, 5); ++i) fusion.Integrate(depth_m[i], dataset.camera, poses[i]);
    fusion.ShiftTo(fusion.volume().Center_W() + poses[0].linear() * Eigen::Vector3d(E / 3, 0, 0));
    // RCV/RCP: ray cast kRayCastViews dataset poses through the shifted
    // volume, extrapolated to the paper's 960 views.
    RayCaster caster(fusion.volume());
    const auto r0 = Clock::now();
    for (int i = 0; i < kRayCastViews; ++i) caster.Score(dataset.camera, poses[i % frames]);
    ray_cast_ms_per_view = Ms(r0, Clock::now()) / kRayCastViews;
    shift_ms = fusion.stats().last_shift_ms;
    shift_extraction_ms = fusion.stats().last_extraction_ms;
    shift_cloud = fusion.cloud_size();
    shift_omega_nodes = fusion.omega().NodeCount();
    shift_omega_voxels = fusion.omega().KnownVoxels();
    std::cerr << "bench_tsdf shift 512^3 e=2.9mm by E/3: moving " << shift_ms << " ms, extraction "
              << shift_extraction_ms << " ms; point cloud " << shift_cloud << ", omega " << shift_omega_voxels
              << " voxels in " << shift_omega_nodes << " nodes\n";
  }

  std::ostringstream json;
  json << "{\n  \"benchmark\": \"tsdf\",\n  \"machine\": \"" << Escape(Machine()) << "\",\n"
       << "  \"dataset\": \"" << Escape(data_dir) << "\",\n  \"image\": [" << dataset.camera.width << ", "
       << dataset.camera.height << "],\n  \"volume_edge_m\": " << kVolumeEdgeM
       << ",\n  \"truncation_m\": " << kTruncationM
       << ",\n  \"threads\": " << std::thread::hardware_concurrency() << ",\n  \"records\": [\n";
  for (size_t i = 0; i < records.size(); ++i) {
    const Record& r = records[i];
    json << "    {\"volume\": " << r.volume << ", \"voxel_m\": " << r.voxel_m << ", \"frames\": " << r.frames
         << ", \"frontel_ms_per_frame\": " << r.frontel_ms << ", \"open3d_ms_per_frame\": " << r.open3d_ms
         << ", \"speedup_vs_open3d\": " << r.open3d_ms / r.frontel_ms
         << ", \"voxels_updated_per_frame\": " << r.voxels_updated_per_frame
         << ", \"blocks_updated_per_frame\": " << r.blocks_updated_per_frame << ", \"blocks_total\": "
         << static_cast<int64_t>(r.volume / kBlockEdge) * (r.volume / kBlockEdge) * (r.volume / kBlockEdge)
         << ", \"extraction_ms\": " << r.extract_ms << ", \"surfels\": " << r.surfels
         << ", \"frontels\": " << r.frontels << "}" << (i + 1 < records.size() ? "," : "") << "\n";
  }
  json << "  ]";
  if (with_shift) {
    json << ",\n  \"shift\": {\"volume\": 512, \"voxel_m\": 0.0029, \"by\": \"E/3\", \"shift_ms\": "
         << shift_ms << ", \"extraction_ms\": " << shift_extraction_ms
         << ", \"point_cloud_voxels\": " << shift_cloud << ", \"omega_voxels\": " << shift_omega_voxels
         << ", \"omega_nodes\": " << shift_omega_nodes
         << ", \"paper_shift_ms\": 781, \"paper_extraction_ms\": 132}";
    json << ",\n  \"ray_cast\": {\"views_timed\": " << kRayCastViews
         << ", \"ms_per_view\": " << ray_cast_ms_per_view
         << ", \"ms_for_960_views\": " << ray_cast_ms_per_view * 960 << ", \"image\": ["
         << dataset.camera.width << ", " << dataset.camera.height
         << "], \"note\": \"RCV and RCP share one ray cast; no simulated shift\"}";
  }
  json << "\n}\n";
  std::cout << json.str();
  if (!out_path.empty()) {
    std::ofstream out(out_path);
    if (!(out << json.str())) throw std::runtime_error("bench_tsdf: cannot write " + out_path);
  }
  return 0;
}

}  // namespace
}  // namespace frontel::tsdf

int main(int argc, char** argv) {
  try {
    return frontel::tsdf::Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "bench_tsdf: " << error.what() << "\n";
    return 2;
  }
}
