// SRP against the ray-casting and OctoMap baselines on one map: scenario 1
// (config/scenes/scenario1.yaml) seen by the simulated depth camera (EGL)
// and fused by frontel-tsdf at the paper's 512³ / 2.9 mm: an initial scan
// (frames from the upper view sphere of each POI, the volume centred on
// that POI), POI_INIT of the three POIs, the volume back on the first POI;
// Σ/Φ as the scorer's replica holds them (0.25 m map blocks split into
// 0.125 m culling cells). 960 views of the first POI (the
// paper's sampling) at 560x540, F = 528 (scorer::PaperVirtualCamera()).
//
//   ./frontel bench scorer --out FILE [--frames N] [--raycast-viewpoints N]
//       [--gl-views N] [--octomap-views N] [--cull-check-views N] [--repeat N]
//       [--skip per_roll,exact_paths,cull_check,lod,raycast,stride2,gl,octomap]
//       [--map-cache FILE] [--gains-out FILE]
//       [--lod-distance M] [--lod-merge M] [--task-map SNAPSHOT.fmap]
//
// A plain program (not Google Benchmark): it takes --benchmark_out=FILE as the
// frontel script passes it and writes one JSON object with the keys of issue
// 18: views, surfels, frontels, width, height, srp_cpu_per_roll_s,
// srp_cpu_shared_s, srp_gl_s, srp_gl_shared_s, rcp_s, rcv_s, rcp_shared_s,
// rcv_shared_s, octomap_s, octomap_threads, speedup_srp_vs_rcp,
// speedup_srp_vs_rcv (SRP per roll against ray casting per view),
// speedup_shared_srp_vs_rcp, speedup_shared_srp_vs_rcv (roll sharing on both
// sides), speedup_srp_variant / speedup_shared_srp_variant (the SRP key each
// ratio divides by), gl_renderer, machine; and per approximation its worst
// relative gain difference and best-view agreement against the exact path,
// and notes. Every variant runs on the same threads, the fastest of --repeat
// runs (default 3). Ray casting runs on --raycast-viewpoints whole viewpoints
// (all 120 by default, 8 rolls each) and is scaled to 960; gl on a software
// renderer and OctoMap on subsets, scaled (named in notes); --skip leaves
// parts out while developing (their keys are then null); --map-cache FILE
// writes the map's disk blocks to FILE after building them, or, when FILE
// exists, reads them instead of simulating (SRP parts only: the ray casters
// and OctoMap need the TSDF, so they must be skipped); --gains-out FILE
// writes every view's SRP gain (per roll, roll sharing) exactly, to compare
// two builds bit for bit. Level of detail (level_of_detail.h, an
// approximation) runs with --lod-distance (1 m) and --lod-merge (6 mm)
// against the exact path, with roll sharing and per roll, and with
// --task-map on a frontel-map snapshot of a task (960 views per POI of
// scenario 1): worst relative difference, best view and the order of the 10
// best views. The full run takes
// about 6 minutes on the 2-core VM (most of it the per-view ray casting).

#include <octomap/octomap.h>

#include <algorithm>
#include <atomic>
#include <initializer_list>
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <thread>
#include <unordered_set>
#include <vector>

#include "../scorer/tsdf_map.h"
#include "frontel/common/cli.h"
#include "frontel/common/machine.h"
#include "frontel/common/time.h"
#include "frontel/common/view_sampling.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/level_of_detail.h"
#include "frontel/scorer/map_disks.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ray_cast.h"
#ifdef FRONTEL_BENCH_SCORER_GL
#include "frontel/scorer/gl_splatter.h"
#endif
#ifdef FRONTEL_SIM_WITH_GL
#include "frontel/sim_world/scene_loader.h"
#include "sim_scan.h"
#endif

namespace frontel::scorer {
namespace {

constexpr double kBlockM = 0.25;      // the map's block_size_m (config/system.yaml)
constexpr double kCullCellM = 0.125;  // the scorer's cull_cell_m (config/system.yaml)
constexpr int kOctomapSubsample = 4;  // OctoMap rays: every 4th pixel of every 4th row
constexpr int kOctomapCellVoxels = 4;  // OctoMap cell edge, TSDF voxels

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double>(b - a).count(); }

std::string Machine() { return MachineDescription() + " at start"; }

std::string Escape(const std::string& s) {
  std::string out;
  for (char c : s) out += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
  return out;
}

// An OctoMap of the fused volume the way ig_active_reconstruction-style
// planners hold it: cells of kOctomapCellVoxels³ voxels, absent when all
// their voxels are unknown, occupied when any voxel is behind the surface
// (w > 0, v < 0), else free.
std::unique_ptr<octomap::OcTree> OctreeOf(const tsdf::TsdfVolume& volume) {
  const double cell = kOctomapCellVoxels * volume.voxel_m();
  auto tree = std::make_unique<octomap::OcTree>(cell);
  const int n = volume.resolution(), m = n / kOctomapCellVoxels;
  for (int z = 0; z < m; ++z)
    for (int y = 0; y < m; ++y)
      for (int x = 0; x < m; ++x) {
        bool known = false, occupied = false;
        for (int c = 0; c < kOctomapCellVoxels * kOctomapCellVoxels * kOctomapCellVoxels; ++c) {
          const tsdf::Voxel& v = volume.at(x * kOctomapCellVoxels + c % kOctomapCellVoxels,
                                           y * kOctomapCellVoxels + (c / kOctomapCellVoxels) % kOctomapCellVoxels,
                                           z * kOctomapCellVoxels + c / (kOctomapCellVoxels * kOctomapCellVoxels));
          if (v.w == 0) continue;
          known = true;
          occupied |= v.v < 0;
        }
        if (!known) continue;
        const Eigen::Vector3d p = volume.VoxelCenter_W(x * kOctomapCellVoxels, y * kOctomapCellVoxels,
                                                       z * kOctomapCellVoxels) +
                                  Eigen::Vector3d::Constant((kOctomapCellVoxels - 1) * volume.voxel_m() / 2);
        tree->updateNode(octomap::point3d(p.x(), p.y(), p.z()), occupied, true);
      }
  tree->updateInnerOccupancy();
  return tree;
}

struct OctomapKeyHash {
  size_t operator()(const octomap::OcTreeKey& k) const { return octomap::OcTreeKey::KeyHash()(k); }
};

// Unknown cells a view would observe: rays (every kOctomapSubsample-th pixel)
// from the camera through the volume box, counting the absent cells they
// cross until their first occupied cell, each cell once per view.
int64_t OctomapUnknownCells(const octomap::OcTree& tree, const Eigen::AlignedBox3d& box,
                            const PinholeCamera& camera, const Isometry3& X_WC) {
  std::unordered_set<octomap::OcTreeKey, OctomapKeyHash> unknown;
  octomap::KeyRay ray;
  const Eigen::Vector3d eye = X_WC.translation();
  for (int v = 0; v < camera.height; v += kOctomapSubsample)
    for (int u = 0; u < camera.width; u += kOctomapSubsample) {
      const Eigen::Vector3d d = X_WC.linear() * camera.Unproject(u, v, 1.0);  // per metre of depth
      double z_in = camera.min_range_m, z_out = camera.max_range_m;
      for (int a = 0; a < 3; ++a) {
        if (std::abs(d[a]) < 1e-12) continue;
        double t0 = (box.min()[a] - eye[a]) / d[a], t1 = (box.max()[a] - eye[a]) / d[a];
        if (t0 > t1) std::swap(t0, t1);
        z_in = std::max(z_in, t0);
        z_out = std::min(z_out, t1);
      }
      if (z_in >= z_out) continue;
      const Eigen::Vector3d a = eye + z_in * d, b = eye + z_out * d;
      if (!tree.computeRayKeys(octomap::point3d(a.x(), a.y(), a.z()), octomap::point3d(b.x(), b.y(), b.z()),
                               ray))
        continue;
      for (const octomap::OcTreeKey& key : ray) {
        const octomap::OcTreeNode* node = tree.search(key);
        if (!node) {
          unknown.insert(key);
        } else if (tree.isNodeOccupied(node)) {
          break;
        }
      }
    }
  return static_cast<int64_t>(unknown.size());
}

// Where the frontels lie (for the notes): on a POI sphere (within 1 cm),
// near a face of the final volume (4 voxels), elsewhere inside it, outside it.
std::string FrontelCensus(const std::vector<map::Element>& frontels, const std::vector<Poi>& pois,
                          const Eigen::AlignedBox3d& volume, double voxel_m) {
  int64_t sphere = 0, face = 0, inside = 0, outside = 0;
  for (const auto& e : frontels) {
    const Eigen::Vector3d p = e.position_W.cast<double>();
    bool on_sphere = false;
    for (const auto& q : pois) on_sphere |= std::abs((p - q.center_W).norm() - q.radius_m) < 0.01;
    const bool in = volume.contains(p);
    if (on_sphere) {
      ++sphere;
    } else if (!in) {
      ++outside;
    } else if (std::min((p - volume.min()).minCoeff(), (volume.max() - p).minCoeff()) < 4 * voxel_m) {
      ++face;
    } else {
      ++inside;
    }
  }
  std::ostringstream out;
  out << sphere << " on the POI spheres, " << face << " on the final volume's faces, " << inside
      << " elsewhere inside it, " << outside << " outside it (left by the scan's other volumes)";
  return out.str();
}

// n of the views, evenly spread (all when n >= their number).
template <class T>
std::vector<T> EvenSubset(const std::vector<T>& all, int n) {
  n = std::clamp(n, 1, static_cast<int>(all.size()));
  std::vector<T> subset;
  for (int i = 0; i < n; ++i) subset.push_back(all[i * all.size() / n]);
  return subset;
}

// What the JSON and notes say about the map, also when it is read from --map-cache.
struct MapSummary {
  size_t surfels = 0, frontels = 0;
  std::string census, device;
  double build_s = 0;
};

// --map-cache: the disk blocks (and the summary) of a map built before, so
// that SRP-only runs while developing skip the two minutes of simulation and
// fusion. A plain binary file of this program's own layout (not a format to
// keep): magic, summary, blocks with their disks.
constexpr uint64_t kMapCacheMagic = 0x31686361434d5246ull;  // "FRMCach1"

template <class T>
void Put(std::ostream& out, const T& x) {
  out.write(reinterpret_cast<const char*>(&x), sizeof(T));
}
void PutString(std::ostream& out, const std::string& s) {
  Put<uint64_t>(out, s.size());
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
}
template <class T>
T Get(std::istream& in) {
  T x{};
  if (!in.read(reinterpret_cast<char*>(&x), sizeof(T))) throw std::runtime_error("map cache: truncated");
  return x;
}
std::string GetString(std::istream& in, uint64_t max) {
  const uint64_t n = Get<uint64_t>(in);
  if (n > max) throw std::runtime_error("map cache: a string of " + std::to_string(n) + " bytes");
  std::string s(n, '\0');
  if (!in.read(s.data(), static_cast<std::streamsize>(n))) throw std::runtime_error("map cache: truncated");
  return s;
}

void WriteMapCache(const std::string& path, const MapSummary& map, const std::vector<DiskBlock>& blocks) {
  std::ofstream out(path, std::ios::binary);
  Put(out, kMapCacheMagic);
  Put<uint64_t>(out, map.surfels);
  Put<uint64_t>(out, map.frontels);
  Put(out, map.build_s);
  PutString(out, map.census);
  PutString(out, map.device);
  Put<uint64_t>(out, blocks.size());
  for (const DiskBlock& b : blocks) {
    Put(out, b.key);
    Put<uint64_t>(out, b.disks.size());
    for (const Disk& d : b.disks) {
      for (int a = 0; a < 3; ++a) Put(out, d.p_W[a]);
      for (int a = 0; a < 3; ++a) Put(out, d.n_W[a]);
      Put(out, d.radius_m);
      Put<uint8_t>(out, d.frontel ? 1 : 0);
    }
  }
  if (!out) throw std::runtime_error("cannot write the map cache " + path);
}

std::vector<DiskBlock> ReadMapCache(const std::string& path, MapSummary* map) {
  std::ifstream in(path, std::ios::binary);
  in.seekg(0, std::ios::end);
  const uint64_t size = static_cast<uint64_t>(in.tellg());
  in.seekg(0);
  if (Get<uint64_t>(in) != kMapCacheMagic) throw std::runtime_error(path + " is no bench_scorer map cache");
  map->surfels = Get<uint64_t>(in);
  map->frontels = Get<uint64_t>(in);
  map->build_s = Get<double>(in);
  map->census = GetString(in, size);
  map->device = GetString(in, size);
  const uint64_t num_blocks = Get<uint64_t>(in);
  constexpr uint64_t kDiskBytes = 7 * sizeof(float) + 1;
  if (num_blocks > size / 8) throw std::runtime_error("map cache: " + std::to_string(num_blocks) + " blocks");
  std::vector<DiskBlock> blocks(num_blocks);
  for (DiskBlock& b : blocks) {
    b.key = Get<std::array<int32_t, 3>>(in);
    const uint64_t n = Get<uint64_t>(in);
    if (n > size / kDiskBytes) throw std::runtime_error("map cache: a block of " + std::to_string(n) + " disks");
    b.disks.resize(n);
    for (Disk& d : b.disks) {
      for (int a = 0; a < 3; ++a) d.p_W[a] = Get<float>(in);
      for (int a = 0; a < 3; ++a) d.n_W[a] = Get<float>(in);
      d.radius_m = Get<float>(in);
      d.frontel = Get<uint8_t>(in) != 0;
    }
    ComputeBounds(&b);
  }
  return blocks;
}

std::string LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::string one, five, fifteen;
  in >> one >> five >> fifteen;
  return one + " " + five + " " + fifteen;
}

std::string Json(double x) { return x >= 0 ? std::to_string(x) : std::string("null"); }

// An approximation (or another path) against its exact path: the worst
// relative gain difference over the views with more than 5% of the exact
// top gain, and whether both pick the same best view.
constexpr int kTopViews = 10;  // the top views whose order an approximation must keep
struct Agreement {
  bool checked = false;
  double worst_relative = -1;
  bool best_view_agrees = false;
  bool top_order_agrees = false;  ///< the kTopViews best views, in the same order
};

// The views by decreasing gain (ties: the lower index first), the first n.
std::vector<size_t> TopViews(const std::vector<float>& gains, int n) {
  std::vector<size_t> order(gains.size());
  for (size_t v = 0; v < order.size(); ++v) order[v] = v;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return gains[a] > gains[b]; });
  order.resize(std::min<size_t>(order.size(), static_cast<size_t>(n)));
  return order;
}

Agreement Compare(const std::vector<float>& exact, const std::vector<float>& other) {
  Agreement a;
  if (exact.empty() || exact.size() != other.size()) return a;
  a.checked = true;
  const float top = *std::max_element(exact.begin(), exact.end());
  a.worst_relative = 0;
  for (size_t v = 0; v < exact.size(); ++v)
    if (exact[v] > 0.05 * top)
      a.worst_relative = std::max<double>(a.worst_relative, std::abs(other[v] - exact[v]) / exact[v]);
  a.best_view_agrees = std::max_element(exact.begin(), exact.end()) - exact.begin() ==
                       std::max_element(other.begin(), other.end()) - other.begin();
  a.top_order_agrees = TopViews(exact, kTopViews) == TopViews(other, kTopViews);
  return a;
}

int Run(int argc, char** argv) {
  CommandLine args(argc, argv, 1, {});
  const std::string out_path = args.String("benchmark_out", "");
  if (args.String("benchmark_out_format", "json") != "json") throw std::invalid_argument("bench_scorer writes json only");
  const int frames = static_cast<int>(args.Int("frames", 16));
  const int raycast_viewpoints = static_cast<int>(args.Int("raycast-viewpoints", 120));
  const int gl_views = static_cast<int>(args.Int("gl-views", 16));
  const int octomap_views = static_cast<int>(args.Int("octomap-views", 8));
  const int cull_check_views = static_cast<int>(args.Int("cull-check-views", 8));
  const int repeat = std::max(1, static_cast<int>(args.Int("repeat", 3)));
  const std::string skip = args.String("skip", "");
  const std::string map_cache = args.String("map-cache", "");
  const std::string gains_out = args.String("gains-out", "");
  // Level of detail (an approximation, measured against the exact path).
  const double lod_distance_m = args.Double("lod-distance", 1.0);
  const double lod_merge_m = args.Double("lod-merge", 0.006);
  const std::string task_map = args.String("task-map", "");
  args.Finish();
  const std::string machine = Machine();
  auto skipped = [&](const std::string& part) { return ("," + skip + ",").find("," + part + ",") != std::string::npos; };
#ifndef FRONTEL_SIM_WITH_GL
  (void)frames;
  (void)skipped;
  throw std::runtime_error("bench_scorer simulates its map with the EGL depth camera: build with FRONTEL_WITH_GL");
#else
  // ---- the map: the initial scan, POI_INIT, extraction ----
  const auto t_map0 = Clock::now();
  const sim::Scene scene = sim::LoadScene(sim::FindSceneDir() + "/scenario1.yaml");
  const Eigen::Vector3d poi = scene.pois.at(0).center_W;
  tsdf::VolumeParams volume_params;  // the paper's 512³, 2.9 mm
  const std::vector<Poi>& pois = scene.pois;
  std::unique_ptr<tsdf::TsdfFusion> fusion;  // null when the disks come from --map-cache
  MapSummary map;
  // As the scorer's replica holds them: map blocks split into culling cells.
  std::vector<DiskBlock> blocks;
  if (!map_cache.empty() && std::ifstream(map_cache)) {
    if (!skipped("raycast") || !skipped("octomap"))
      throw std::invalid_argument("--map-cache " + map_cache +
                                  " holds the disks only (no TSDF for the ray casters): add --skip raycast,octomap");
    blocks = ReadMapCache(map_cache, &map);
  } else {
    fusion = std::make_unique<tsdf::TsdfFusion>(volume_params, poi);
    // Frames from the upper half of each POI's view sphere, as an arm would take them.
    const bench::SimScan scan = bench::RenderScenario1Scan(frames);
    for (size_t i = 0; i < pois.size(); ++i) {
      fusion->ShiftTo(pois[i].center_W);
      for (const bench::ScanFrame& frame : scan.frames)
        if (frame.poi == i) fusion->Integrate(frame.depth_m, scan.camera, frame.X_WC);
    }
    fusion->ShiftTo(poi);
    fusion->InitPois(pois);
    fusion->Observe();
    const auto surfels = fusion->store().Surfels();
    const auto frontels = fusion->store().Frontels();
    for (auto& block : test::BlocksFromElements(surfels, frontels, kBlockM)) {
      for (auto& cell : SplitIntoCells(std::move(block), kCullCellM)) blocks.push_back(std::move(cell));
    }
    map.surfels = surfels.size();
    map.frontels = frontels.size();
    map.census = FrontelCensus(frontels, pois, fusion->volume().Bounds_W(), volume_params.voxel_m);
    map.device = scan.renderer;
    map.build_s = Seconds(t_map0, Clock::now());
    if (!map_cache.empty()) WriteMapCache(map_cache, map, blocks);
  }
  std::cerr << "map: " << map.surfels << " surfels, " << map.frontels << " frontels (" << map.census << "), "
            << blocks.size() << " blocks, built in " << map.build_s << " s"
            << (fusion ? "" : " (read from " + map_cache + ")") << "\n";

  const PinholeCamera camera = PaperVirtualCamera();
  // One list for every scorer: SRP, the ray casters and OctoMap score the same views.
  std::vector<View> views;
  for (const auto& c : SampleViewSphere(poi, 0, ViewSphereParams())) {
    views.push_back({c.X_WC, poi, volume_params.resolution * volume_params.voxel_m});
  }

  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // The fastest of `repeat` runs, the same number for every variant (the
  // machine is shared).
  // Also the process CPU time of that run (all threads): on a loaded
  // machine wall times stretch, CPU times much less.
  std::vector<std::pair<std::string, double>> cpu_times;
  auto fastest_cpu = [&](const std::string& name, auto&& run) {
    double best = 1e300, best_cpu = 0;
    for (int r = 0; r < repeat; ++r) {
      const double c = ProcessCpuSeconds();
      const auto t = Clock::now();
      run();
      const double wall = Seconds(t, Clock::now());
      if (wall < best) best = wall, best_cpu = ProcessCpuSeconds() - c;
    }
    cpu_times.emplace_back(name, best_cpu);
    return best;
  };

  // ---- SRP cpu: per roll (the paper's comparison), and with roll sharing ----
  const CpuSplatter splatter(camera, threads);
  CpuSplatter::CullStats per_roll_stats, shared_stats;
  std::vector<float> per_roll, shared;
  double srp_per_roll_s = -1;
  if (!skipped("per_roll")) {
    srp_per_roll_s = fastest_cpu("srp_cpu_per_roll", [&] {
      per_roll = splatter.Score(blocks, views, CpuSplatter::ScoreOptions{true, false}, &per_roll_stats);
    });
  }
  const double srp_shared_s =
      fastest_cpu("srp_cpu_shared", [&] { shared = splatter.Score(blocks, views, CpuSplatter::ScoreOptions{true, true}, &shared_stats); });
  const Agreement srp_sharing = Compare(per_roll, shared);
  // The exact speedups of issue 18 item 2 against the path before them
  // (block-level culling only): same gains bit for bit, and the time.
  std::vector<float> shared_block_only;
  CpuSplatter::CullStats block_only_stats;
  double srp_shared_block_only_s = -1, disk_occlusion_max_difference = -1;
  if (!skipped("exact_paths")) {
    CpuSplatter::ScoreOptions block_only{true, true, false};
    srp_shared_block_only_s =
        fastest_cpu("srp_cpu_shared_block_cull_only", [&] { shared_block_only = splatter.Score(blocks, views, block_only, &block_only_stats); });
    disk_occlusion_max_difference = 0;
    for (size_t v = 0; v < views.size(); ++v)
      disk_occlusion_max_difference =
          std::max<double>(disk_occlusion_max_difference, std::abs(shared[v] - shared_block_only[v]));
    std::cerr << "srp cpu shared without per-disk occlusion " << srp_shared_block_only_s << " s ("
              << block_only_stats.pixels_tested << " ray-disk tests), largest gain difference "
              << disk_occlusion_max_difference << " m^2; with it " << shared_stats.disks_hidden << " disks hidden\n";
  }
  if (!gains_out.empty()) {
    // Every gain exactly (%a), to compare two builds bit for bit.
    std::ofstream out(gains_out);
    for (size_t v = 0; v < views.size(); ++v) {
      char line[96];
      std::snprintf(line, sizeof line, "%zu %a %a\n", v, per_roll.empty() ? 0.0 : double(per_roll[v]),
                    double(shared[v]));
      out << line;
    }
    if (!out) throw std::runtime_error("cannot write " + gains_out);
  }
  // ---- level of detail for far cells (issue 18 item 2): an approximation,
  // against the exact path on this map and on a recorded task map ----
  double lod_build_s = -1, srp_shared_lod_s = -1, srp_per_roll_lod_s = -1, task_exact_s = -1, task_lod_s = -1;
  Agreement lod_shared, lod_per_roll, lod_task;
  CpuSplatter::CullStats lod_stats, task_exact_stats, task_lod_stats;
  size_t lod_disks = 0, disks_total = 0, task_views = 0, task_surfels = 0, task_frontels = 0;
  if (!skipped("lod")) {
    const auto t0 = Clock::now();
    for (DiskBlock& b : blocks) BuildLevelOfDetail(&b, lod_merge_m);
    lod_build_s = Seconds(t0, Clock::now());
    for (const DiskBlock& b : blocks) lod_disks += b.lod_disks.size(), disks_total += b.disks.size();
    CpuSplatter::ScoreOptions lod_options{true, true, true, lod_distance_m};
    std::vector<float> shared_lod, per_roll_lod;
    srp_shared_lod_s = fastest_cpu("srp_cpu_shared_lod",
                                   [&] { shared_lod = splatter.Score(blocks, views, lod_options, &lod_stats); });
    lod_shared = Compare(shared, shared_lod);
    if (!per_roll.empty()) {
      CpuSplatter::ScoreOptions per_roll_lod_options = lod_options;
      per_roll_lod_options.roll_sharing = false;
      srp_per_roll_lod_s = fastest_cpu("srp_cpu_per_roll_lod",
                                       [&] { per_roll_lod = splatter.Score(blocks, views, per_roll_lod_options); });
      lod_per_roll = Compare(per_roll, per_roll_lod);
    }
    std::cerr << "lod (cells deeper than " << lod_distance_m << " m, merged per " << lod_merge_m << " m: "
              << disks_total << " disks -> " << lod_disks << ", built in " << lod_build_s << " s): roll sharing "
              << srp_shared_lod_s << " s (" << lod_stats.blocks_lod << " cells drawn merged, "
              << lod_stats.pixels_tested << " ray-disk tests), worst " << lod_shared.worst_relative << ", best view "
              << (lod_shared.best_view_agrees ? "same" : "DIFFERENT") << ", top " << kTopViews << " order "
              << (lod_shared.top_order_agrees ? "same" : "DIFFERENT") << "; per roll " << srp_per_roll_lod_s
              << " s, worst " << lod_per_roll.worst_relative << "\n";
    if (!task_map.empty()) {
      // The task's scoring: 960 views of each POI of scenario 1, the volume on that POI, roll sharing.
      const map::MapStore store = map::ReadSnapshot(task_map);
      task_surfels = static_cast<size_t>(store.Counts().surfels);
      task_frontels = static_cast<size_t>(store.Counts().frontels);
      std::vector<DiskBlock> task_blocks = DiskBlocksOf(store.blocks(), kCullCellM);
      for (DiskBlock& b : task_blocks) BuildLevelOfDetail(&b, lod_merge_m);
      std::vector<View> all;
      for (size_t i = 0; i < pois.size(); ++i)
        for (const auto& c : SampleViewSphere(pois[i].center_W, static_cast<int>(i), ViewSphereParams()))
          all.push_back({c.X_WC, pois[i].center_W, volume_params.resolution * volume_params.voxel_m});
      task_views = all.size();
      std::vector<float> exact, approx;
      task_exact_s = fastest_cpu("task_srp_cpu_shared", [&] {
        exact = splatter.Score(task_blocks, all, CpuSplatter::ScoreOptions{true, true}, &task_exact_stats);
      });
      task_lod_s = fastest_cpu("task_srp_cpu_shared_lod",
                               [&] { approx = splatter.Score(task_blocks, all, lod_options, &task_lod_stats); });
      lod_task = Compare(exact, approx);
      std::cerr << "task map " << task_map << " (" << task_surfels << " surfels, " << task_frontels << " frontels, "
                << task_views << " views): exact " << task_exact_s << " s, lod " << task_lod_s << " s ("
                << task_lod_stats.blocks_lod << " cells drawn merged), worst " << lod_task.worst_relative
                << ", best view " << (lod_task.best_view_agrees ? "same" : "DIFFERENT") << ", top " << kTopViews
                << " order " << (lod_task.top_order_agrees ? "same" : "DIFFERENT") << "\n";
    }
  }
  double total_shared = 0;
  for (float g : shared) total_shared += g;
  // Culling must not change a gain: a subset of the views drawn per roll
  // with and without it (every cell, in map order), compared bit for bit.
  double cull_max_difference = -1;
  size_t cull_checked = 0;
  if (!skipped("cull_check")) {
    const std::vector<View> subset = EvenSubset(views, cull_check_views);
    const auto culled = splatter.Score(blocks, subset, CpuSplatter::ScoreOptions{true, false});
    const auto unculled = splatter.Score(blocks, subset, CpuSplatter::ScoreOptions{false, false});
    cull_max_difference = 0;
    for (size_t v = 0; v < subset.size(); ++v)
      cull_max_difference = std::max<double>(cull_max_difference, std::abs(culled[v] - unculled[v]));
    cull_checked = subset.size();
    std::cerr << "culling check: " << subset.size() << " views, largest gain difference culled vs not "
              << cull_max_difference << " m^2\n";
  }
  if (srp_per_roll_s > 0)
    std::cerr << "srp cpu per roll: " << per_roll_stats.renders << " renders; blocks drawn " << per_roll_stats.blocks_drawn
              << ", culled " << per_roll_stats.blocks_culled << ", occluded " << per_roll_stats.blocks_occluded << "; "
              << per_roll_stats.pixels_tested << " ray-disk tests; disks drawn " << per_roll_stats.disks_drawn
              << ", hidden " << per_roll_stats.disks_hidden << ", splatted " << per_roll_stats.disks_splatted
              << ", pruned " << per_roll_stats.disks_pruned << "; thread time render " << per_roll_stats.render_s
              << " s, reduce " << per_roll_stats.reduce_s << " s\n";
  std::cerr << "srp cpu: per roll " << srp_per_roll_s << " s, roll sharing " << srp_shared_s << " s ("
            << shared_stats.renders << " renders; blocks drawn " << shared_stats.blocks_drawn << ", culled "
            << shared_stats.blocks_culled << ", occluded " << shared_stats.blocks_occluded << "; "
            << shared_stats.pixels_tested << " ray-disk tests; disks drawn " << shared_stats.disks_drawn << ", hidden "
            << shared_stats.disks_hidden << ", splatted " << shared_stats.disks_splatted << ", pruned " << shared_stats.disks_pruned << "; thread time render " << shared_stats.render_s << " s, reduce "
            << shared_stats.reduce_s << " s); sharing vs per roll: worst "
            << srp_sharing.worst_relative << ", best view "
            << (!srp_sharing.checked ? "-" : srp_sharing.best_view_agrees ? "same" : "DIFFERENT")
            << "\n";

  // ---- RCP / RCV: frontel-tsdf's ray casting on the volume shifted to the
  // POI, every pixel (stride 1), each measure alone, per roll and with roll
  // sharing, on whole viewpoints (all views by default); and the service's
  // default stride 2 ----
  std::vector<View> cast_subset;
  {
    std::vector<Isometry3> poses;
    for (const auto& v : views) poses.push_back(v.X_WC);
    const auto groups = tsdf::RayCaster::GroupRolls(poses);
    for (const auto& g : EvenSubset(groups, raycast_viewpoints))
      for (size_t i : g) cast_subset.push_back(views[i]);
  }
  const double cast_scale = static_cast<double>(views.size()) / std::max<size_t>(1, cast_subset.size());
  double rcp_s = -1, rcv_s = -1, rcp_shared_s = -1, rcv_shared_s = -1, rcp2_s = -1, rcp2_shared_s = -1;
  Agreement rcp_sharing, rcv_sharing, rcp2_sharing;
  double shift_s = 0;
  if (!skipped("raycast")) {
    auto cast = [&](int stride, bool sharing, tsdf::RayCastMeasure measure, std::vector<float>* gains) {
      tsdf::RayCastParams params;
      params.ray_stride = stride;
      params.roll_sharing_rcp = params.roll_sharing_rcv = sharing;
      params.threads = threads;
      double best = 1e300, best_cpu = 0;
      std::vector<tsdf::RayCastScore> scores;
      for (int r = 0; r < repeat; ++r) {
        tsdf::RayCastTimings timings;
        const double c = ProcessCpuSeconds();
        scores = tsdf::ScoreViews(*fusion, camera, cast_subset, params, &timings, measure);
        const double cpu = ProcessCpuSeconds() - c;
        // The shift is built once per request whatever the views: not extrapolated.
        const double wall = timings.raycast_s * cast_scale + timings.shift_s;
        if (wall < best) best = wall, best_cpu = cpu * cast_scale;
        shift_s = timings.shift_s;
      }
      cpu_times.emplace_back(std::string(measure == tsdf::RayCastMeasure::kRcp ? "rcp" : "rcv") +
                                 (stride == 2 ? "_stride2" : "") + (sharing ? "_shared" : "") + "_scaled",
                             best_cpu);
      gains->clear();
      for (const auto& s : scores)
        gains->push_back(static_cast<float>(measure == tsdf::RayCastMeasure::kRcp ? s.rcp_gain_m2 : s.rcv_gain_voxels));
      return best;
    };
    std::vector<float> a, b;
    rcp_s = cast(1, false, tsdf::RayCastMeasure::kRcp, &a);
    rcp_shared_s = cast(1, true, tsdf::RayCastMeasure::kRcp, &b);
    rcp_sharing = Compare(a, b);
    rcv_s = cast(1, false, tsdf::RayCastMeasure::kRcv, &a);
    rcv_shared_s = cast(1, true, tsdf::RayCastMeasure::kRcv, &b);
    rcv_sharing = Compare(a, b);
    if (!skipped("stride2")) {
      rcp2_s = cast(2, false, tsdf::RayCastMeasure::kRcp, &a);
      rcp2_shared_s = cast(2, true, tsdf::RayCastMeasure::kRcp, &b);
      rcp2_sharing = Compare(a, b);
    }
    std::cerr << "rcp " << rcp_s << " s, shared " << rcp_shared_s << " s (worst " << rcp_sharing.worst_relative
              << ", best view " << (rcp_sharing.best_view_agrees ? "same" : "DIFFERENT") << "); rcv " << rcv_s
              << " s, shared " << rcv_shared_s << " s (worst " << rcv_sharing.worst_relative << ", best view "
              << (rcv_sharing.best_view_agrees ? "same" : "DIFFERENT") << "); stride 2 rcp " << rcp2_s
              << " s, shared " << rcp2_shared_s << " s; " << cast_subset.size() << " views cast\n";
  }

  // ---- SRP gl (llvmpipe here; a GPU where EGL finds one): all views on a
  // hardware renderer, else a subset extrapolated; gains against the cpu ----
  double srp_gl_s = -1, gl_worst_relative = -1, srp_gl_shared_s = -1, gl_shared_worst_relative = -1;
  size_t gl_timed = 0, gl_shared_timed = 0;
  int64_t gl_draw_calls = 0, gl_shared_draw_calls = 0;
  std::string gl_renderer;
#ifdef FRONTEL_BENCH_SCORER_GL
  if (!skipped("gl")) {
    try {
      GlSplatter gl(camera);
      gl_renderer = gl.renderer();
      GlSplatter::Stats stats;
      gl.Score(blocks, {views.front()}, true, &stats, 1);  // uploads the map
      // Per roll: every view on a GPU, else an even subset scaled.
      std::vector<View> timed = gl.hardware() ? views : EvenSubset(views, gl_views);
      gl_timed = timed.size();
      std::vector<float> gl_gains;
      srp_gl_s = fastest_cpu("srp_gl_timed_views", [&] { gl_gains = gl.Score(blocks, timed, true, &stats, 1); }) *
                 static_cast<double>(views.size()) / timed.size();
      gl_draw_calls = stats.draw_calls;
      const std::vector<float> cpu_gains = splatter.Score(blocks, timed, CpuSplatter::ScoreOptions{true, false});
      gl_worst_relative = Compare(cpu_gains, gl_gains).worst_relative;
      std::cerr << "srp gl (" << gl_renderer << "): " << srp_gl_s << " s for " << views.size() << " views (timed "
                << timed.size() << ", " << stats.draw_calls << " draws), worst relative difference to cpu "
                << gl_worst_relative << "\n";
      // Roll sharing: whole viewpoints (every view on a GPU), against the cpu's roll sharing.
      std::vector<View> shared_timed;
      if (gl.hardware()) {
        shared_timed = views;
      } else {
        const auto groups = CpuSplatter::GroupRolls(views);
        for (const auto& g : EvenSubset(groups, std::max(1, gl_views / 8)))
          for (size_t i : g) shared_timed.push_back(views[i]);
      }
      gl_shared_timed = shared_timed.size();
      const GlSplatter::ScoreOptions sharing{true, true};
      srp_gl_shared_s = fastest_cpu("srp_gl_shared_timed_views", [&] {
                          gl_gains = gl.Score(blocks, shared_timed, sharing, &stats, 1);
                        }) * static_cast<double>(views.size()) / shared_timed.size();
      gl_shared_draw_calls = stats.draw_calls;
      const std::vector<float> cpu_shared_gains =
          splatter.Score(blocks, shared_timed, CpuSplatter::ScoreOptions{true, true});
      gl_shared_worst_relative = Compare(cpu_shared_gains, gl_gains).worst_relative;
      std::cerr << "srp gl shared: " << srp_gl_shared_s << " s for " << views.size() << " views (timed "
                << shared_timed.size() << ", " << stats.renders << " images, " << stats.draw_calls
                << " draws), worst relative difference to cpu roll sharing " << gl_shared_worst_relative << "\n";
    } catch (const std::exception& e) {
      std::cerr << "srp gl: " << e.what() << "\n";
    }
  }
#endif

  // ---- OctoMap: threaded over views like the others ----
  double octomap_s = -1, octomap_build_s = -1, octomap_measured_s = -1;
  int64_t unknown_cells = 0, octomap_nodes = 0;
  double octomap_resolution = 0;
  const std::vector<View> octomap_subset = EvenSubset(views, octomap_views);
  if (!skipped("octomap")) {
    auto t0 = Clock::now();
    const auto tree = OctreeOf(fusion->volume());
    octomap_build_s = Seconds(t0, Clock::now());
    octomap_nodes = static_cast<int64_t>(tree->size());
    octomap_resolution = tree->getResolution();
    octomap_measured_s = fastest_cpu("octomap_timed_views", [&] {
      std::atomic<size_t> next{0};
      std::atomic<int64_t> cells{0};
      auto work = [&] {
        for (size_t i = next++; i < octomap_subset.size(); i = next++)
          cells += OctomapUnknownCells(*tree, fusion->volume().Bounds_W(), camera, octomap_subset[i].X_WC);
      };
      std::vector<std::thread> pool;
      for (int t = 1; t < threads; ++t) pool.emplace_back(work);
      work();
      for (auto& t : pool) t.join();
      unknown_cells = cells;
    });
    octomap_s = octomap_measured_s * static_cast<double>(views.size()) / octomap_subset.size() * kOctomapSubsample *
                kOctomapSubsample;
    std::cerr << "octomap: " << octomap_s << " s (extrapolated, " << threads << " threads), tree of "
              << octomap_nodes << " nodes built in " << octomap_build_s << " s\n";
  }

  auto ratio = [](double baseline, double srp) { return baseline > 0 && srp > 0 ? baseline / srp : -1.0; };
  std::ostringstream notes;
  notes << "Map: scenario1 simulated (EGL depth camera, " << map.device << "), "
        << 2 * std::max(1, frames / 2)
        << " 640x480 frames from the upper view sphere of each of the 3 POIs with the volume centred on it, "
           "fused at 512^3 x 2.9 mm, POI_INIT of the 3 POIs with the volume back on POI 0, OBSERVE. Frontels: "
        << map.census << " (the paper's Table I: ~0.5 M surfels, ~0.3 M frontels after a continuous scan). "
        << "Every variant: " << threads << " threads, the fastest of " << repeat
        << " runs. Like for like: speedup_srp_vs_rcp/rcv divide the per-view ray casting (rcp_s, rcv_s) by SRP "
           "cpu per roll (srp_cpu_per_roll_s, key speedup_srp_variant); speedup_shared_* divide ray casting with "
           "roll sharing (rcp_shared_s, rcv_shared_s) by SRP cpu with roll sharing (srp_cpu_shared_s, key "
           "speedup_shared_srp_variant); the gl times enter no ratio. "
        << "SRP cpu: block culling (frustum, range, beyond the counted region, outside the hull of the eye and the "
           "counted box), occlusion culling per cell and per disk, per-disk pruning outside the counted box seen from "
           "inside it (all exact: the same gains bit for bit); roll sharing rendered "
        << shared_stats.renders << " images for " << views.size() << " views (blocks drawn "
        << shared_stats.blocks_drawn << ", culled " << shared_stats.blocks_culled << ", occluded "
        << shared_stats.blocks_occluded << "; " << shared_stats.pixels_tested << " ray-disk tests), total gain "
        << total_shared << " m^2";
  if (cull_checked > 0)
    notes << ". Culling check: " << cull_checked << " views per roll with and without culling, largest gain "
          << "difference " << cull_max_difference << " m^2 (cull_max_difference)";
  notes << ". Approximations against their exact path (*_worst_relative_difference over the views with > 5% of "
           "the exact top gain, *_best_view_agrees: the same argmax): roll sharing for SRP (vs per roll), RCP and "
           "RCV (vs per-roll casting). RCP and RCV: frontel-tsdf's ScoreViews (each measure alone: RCP without "
           "RCV's unique-voxel bookkeeping) on the volume shifted to the POI, every pixel (stride 1), cast on "
        << cast_subset.size() << " views (" << cast_subset.size() / 8
        << " whole viewpoints of 8 rolls) and scaled to " << views.size()
        << " (the shift, " << shift_s << " s, counted once); rcp_stride2_s / rcp_stride2_shared_s: RCP at the "
           "service's default ray_stride 2. "
        << "OctoMap: an OcTree of " << kOctomapCellVoxels << "^3-voxel cells (" << octomap_resolution
        << " m, unknown = absent, occupied = any voxel with w > 0 and v < 0) built in " << octomap_build_s
        << " s (not in octomap_s); per view castRay-style computeRayKeys through the volume box counting unique "
           "absent cells until the first occupied one, on every "
        << kOctomapSubsample << "th pixel of every " << kOctomapSubsample << "th row, " << threads
        << " threads over views, timed on " << octomap_subset.size() << " views (" << octomap_measured_s
        << " s, mean " << unknown_cells / static_cast<int64_t>(std::max<size_t>(1, octomap_subset.size()))
        << " unknown cells per view) and extrapolated to full resolution and " << views.size()
        << " views. srp_gl_s: "
        << (gl_renderer.empty() ? std::string("the gl backend is not available in this build or machine")
                                : "the gl backend (per roll) on " + gl_renderer + ", map uploaded before timing, " +
                                      std::to_string(gl_timed) + " views timed (" + std::to_string(gl_draw_calls) +
                                      " multi-draws) and scaled to " + std::to_string(views.size()) +
                                      ", worst relative gain difference vs cpu " + std::to_string(gl_worst_relative) +
                                      "; srp_gl_shared_s: the gl backend with roll sharing, " +
                                      std::to_string(gl_shared_timed) + " views of whole viewpoints timed (" +
                                      std::to_string(gl_shared_draw_calls) + " multi-draws) and scaled, worst "
                                      "relative gain difference vs cpu roll sharing " +
                                      std::to_string(gl_shared_worst_relative))
        << ". cpu_time_s: the process CPU time "
           "(all threads) of each variant's fastest run (ray casting scaled as its wall time), less stretched "
           "than wall time when the machine is shared. ";
  if (lod_build_s >= 0) {
    notes << "Level of detail (an approximation; lod_default: whether the scorer uses it by default): cells "
             "wholly deeper than lod_distance_m = "
          << lod_distance_m << " m drawn from their disks merged per " << lod_merge_m << " m cube, kind and normal axis ("
          << disks_total << " disks -> " << lod_disks << ", built in " << lod_build_s
          << " s), with roll sharing (srp_cpu_shared_lod_s against srp_cpu_shared_s) and per roll "
             "(srp_cpu_per_roll_lod_s against srp_cpu_per_roll_s); lod_*_top"
          << kTopViews << "_order_agrees: the " << kTopViews << " best views in the same order";
    if (task_views > 0)
      notes << "; lod_task_*: the recorded task map " << task_map << " (" << task_surfels << " surfels, "
            << task_frontels << " frontels), " << task_views
            << " views (960 per POI of scenario 1, the volume on that POI), roll sharing, exact against level of "
               "detail";
    notes << ". ";
  }
  notes << "Keys of parts left out with --skip are null.";
  std::ostringstream json;
  json.precision(6);
  auto agreement = [&](const std::string& key, const Agreement& a) {
    json << "  \"" << key << "_worst_relative_difference\": " << Json(a.worst_relative) << ",\n"
         << "  \"" << key << "_best_view_agrees\": " << (a.checked ? (a.best_view_agrees ? "true" : "false") : "null")
         << ",\n"
         << "  \"" << key << "_top" << kTopViews << "_order_agrees\": "
         << (a.checked ? (a.top_order_agrees ? "true" : "false") : "null") << ",\n";
  };
  json << "{\n"
       << "  \"views\": " << views.size() << ",\n"
       << "  \"surfels\": " << map.surfels << ",\n"
       << "  \"frontels\": " << map.frontels << ",\n"
       << "  \"width\": " << camera.width << ",\n"
       << "  \"height\": " << camera.height << ",\n"
       << "  \"threads\": " << threads << ",\n"
       << "  \"repeat\": " << repeat << ",\n"
       << "  \"srp_cpu_per_roll_s\": " << Json(srp_per_roll_s) << ",\n"
       << "  \"srp_cpu_shared_s\": " << Json(srp_shared_s) << ",\n"
       << "  \"srp_gl_s\": " << Json(srp_gl_s) << ",\n"
       << "  \"srp_gl_shared_s\": " << Json(srp_gl_shared_s) << ",\n"
       << "  \"rcp_s\": " << Json(rcp_s) << ",\n"
       << "  \"rcv_s\": " << Json(rcv_s) << ",\n"
       << "  \"rcp_shared_s\": " << Json(rcp_shared_s) << ",\n"
       << "  \"rcv_shared_s\": " << Json(rcv_shared_s) << ",\n"
       << "  \"rcp_stride2_s\": " << Json(rcp2_s) << ",\n"
       << "  \"rcp_stride2_shared_s\": " << Json(rcp2_shared_s) << ",\n"
       << "  \"octomap_s\": " << Json(octomap_s) << ",\n"
       << "  \"octomap_threads\": " << threads << ",\n"
       << "  \"speedup_srp_variant\": \"srp_cpu_per_roll_s\",\n"
       << "  \"speedup_srp_vs_rcp\": " << Json(ratio(rcp_s, srp_per_roll_s)) << ",\n"
       << "  \"speedup_srp_vs_rcv\": " << Json(ratio(rcv_s, srp_per_roll_s)) << ",\n"
       << "  \"speedup_srp_vs_octomap\": " << Json(ratio(octomap_s, srp_per_roll_s)) << ",\n"
       << "  \"speedup_shared_srp_variant\": \"srp_cpu_shared_s\",\n"
       << "  \"speedup_shared_srp_vs_rcp\": " << Json(ratio(rcp_shared_s, srp_shared_s)) << ",\n"
       << "  \"speedup_shared_srp_vs_rcv\": " << Json(ratio(rcv_shared_s, srp_shared_s)) << ",\n";
  agreement("srp_shared", srp_sharing);
  agreement("rcp_shared", rcp_sharing);
  agreement("rcv_shared", rcv_sharing);
  agreement("rcp_stride2_shared", rcp2_sharing);
  json << "  \"lod_distance_m\": " << lod_distance_m << ",\n"
       << "  \"lod_merge_m\": " << lod_merge_m << ",\n"
       << "  \"lod_build_s\": " << Json(lod_build_s) << ",\n"
       << "  \"lod_disks\": " << lod_disks << ",\n"
       << "  \"lod_cells_drawn_merged\": " << lod_stats.blocks_lod << ",\n"
       << "  \"lod_ray_disk_tests\": " << lod_stats.pixels_tested << ",\n"
       << "  \"srp_cpu_shared_lod_s\": " << Json(srp_shared_lod_s) << ",\n"
       << "  \"srp_cpu_per_roll_lod_s\": " << Json(srp_per_roll_lod_s) << ",\n";
  agreement("lod_shared", lod_shared);
  agreement("lod_per_roll", lod_per_roll);
  json << "  \"lod_task_map\": " << (task_map.empty() ? std::string("null") : "\"" + Escape(task_map) + "\"") << ",\n"
       << "  \"lod_task_views\": " << task_views << ",\n"
       << "  \"lod_task_surfels\": " << task_surfels << ",\n"
       << "  \"lod_task_frontels\": " << task_frontels << ",\n"
       << "  \"lod_task_exact_s\": " << Json(task_exact_s) << ",\n"
       << "  \"lod_task_lod_s\": " << Json(task_lod_s) << ",\n";
  agreement("lod_task", lod_task);
  // Whether the splatter (and so the service, lod_distance_m 0) uses it by default.
  json << "  \"lod_default\": " << (CpuSplatter::ScoreOptions{}.lod_distance_m > 0 ? "true" : "false") << ",\n";
  json << "  \"cpu_time_s\": {";
  {
    bool first = true;
    for (const auto& [name, t] : cpu_times) {
      if (name.empty()) continue;
      json << (first ? "" : ", ") << "\"" << name << "\": " << t;
      first = false;
    }
  }
  json << "},\n";
  json << "  \"gl_worst_relative_difference\": " << Json(gl_worst_relative) << ",\n"
       << "  \"gl_shared_worst_relative_difference\": " << Json(gl_shared_worst_relative) << ",\n"
       << "  \"cull_max_difference\": " << Json(cull_max_difference) << ",\n"
       << "  \"srp_cpu_shared_block_cull_only_s\": " << Json(srp_shared_block_only_s) << ",\n"
       << "  \"disk_occlusion_max_difference\": " << Json(disk_occlusion_max_difference) << ",\n"
       << "  \"disks_hidden\": " << shared_stats.disks_hidden << ",\n"
       << "  \"disks_drawn\": " << shared_stats.disks_drawn << ",\n"
       << "  \"disks_splatted\": " << shared_stats.disks_splatted << ",\n"
       << "  \"disks_pruned\": " << shared_stats.disks_pruned << ",\n"
       << "  \"per_roll_disks\": {\"drawn\": " << per_roll_stats.disks_drawn << ", \"hidden\": "
       << per_roll_stats.disks_hidden << ", \"splatted\": " << per_roll_stats.disks_splatted << ", \"pruned\": "
       << per_roll_stats.disks_pruned << ", \"ray_disk_tests\": " << per_roll_stats.pixels_tested << "},\n"
       << "  \"ray_disk_tests\": " << shared_stats.pixels_tested << ",\n"
       << "  \"ray_disk_tests_block_cull_only\": " << block_only_stats.pixels_tested << ",\n"
       << "  \"total_gain_m2\": " << total_shared << ",\n"
       << "  \"map_build_s\": " << map.build_s << ",\n"
       << "  \"octomap_build_s\": " << Json(octomap_build_s) << ",\n"
       << "  \"gl_renderer\": " << (gl_renderer.empty() ? std::string("null") : "\"" + Escape(gl_renderer) + "\"") << ",\n"
       << "  \"machine\": \"" << Escape(machine) << "\",\n"
       << "  \"load_average_at_end\": \"" << Escape(LoadAverage()) << "\",\n"
       << "  \"notes\": \"" << Escape(notes.str()) << "\"\n"
       << "}\n";
  std::cout << json.str();
  if (!out_path.empty()) {
    std::ofstream out(out_path);
    out << json.str();
    if (!out) throw std::runtime_error("cannot write " + out_path);
  }
  return 0;
#endif
}

}  // namespace
}  // namespace frontel::scorer

int main(int argc, char** argv) {
  try {
    return frontel::scorer::Run(argc, argv);
  } catch (const std::exception& error) {
    std::cerr << "bench_scorer: " << error.what() << "\n";
    return 2;
  }
}
