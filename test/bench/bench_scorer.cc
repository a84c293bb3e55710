// SRP against the ray-casting and OctoMap baselines on one map: scenario 1
// (config/scenes/scenario1.yaml) seen by the simulated depth camera (EGL)
// and fused by frontel-tsdf at the paper's 512³ / 2.9 mm: an initial scan
// (frames from the upper view sphere of each POI, the volume centred on
// that POI), POI_INIT of the three POIs, the volume back on the first POI;
// Σ/Φ as the scorer's replica holds them (0.25 m map blocks split into
// 0.125 m culling cells). 960 views of the first POI (the
// paper's sampling) at 560x540, F = 528 (scorer::PaperVirtualCamera()).
//
//   ./frontel bench scorer --out FILE [--frames N] [--raycast-views N]
//       [--gl-views N] [--octomap-views N] [--cull-check-views N] [--repeat N]
//       [--skip per_roll,cull_check,raycast,gl,octomap]
//
// A plain program (not Google Benchmark): it takes --benchmark_out=FILE as the
// frontel script passes it and writes one JSON object with the keys views,
// surfels, frontels, width, height, srp_cpu_s, srp_cpu_roll_sharing_s, srp_gl_s,
// rcp_s, rcv_s, octomap_s, speedup_srp_vs_rcv, speedup_srp_vs_rcp,
// speedup_srp_vs_octomap, gl_renderer, machine, notes (and a few more).
// Baselines too slow to run on every view here are timed on an even subset
// of the views and extrapolated (named in notes); --skip leaves parts out
// while developing (their keys are then null).

#include <octomap/octomap.h>

#include <algorithm>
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
#include "frontel/common/view_sampling.h"
#include "frontel/tsdf/fusion.h"
#include "frontel/tsdf/ray_cast.h"
#include "services/scorer/block_cull.h"
#include "services/scorer/cpu_splatter.h"
#ifdef FRONTEL_BENCH_SCORER_GL
#include "services/scorer/gl_splatter.h"
#endif
#ifdef FRONTEL_SIM_WITH_GL
#include "frontel/sim_world/depth_renderer.h"
#include "frontel/sim_world/scene_loader.h"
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

// The Kinect-like simulated sensor that builds the map.
PinholeCamera SensorCamera() {
  PinholeCamera c;
  c.width = 640;
  c.height = 480;
  c.fx = c.fy = 525;
  c.cx = 319.5;
  c.cy = 239.5;
  c.min_range_m = 0.3;
  c.max_range_m = 3.0;
  return c;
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
std::string FrontelCensus(const std::vector<tsdf::Element>& frontels, const std::vector<Poi>& pois,
                          const Eigen::AlignedBox3d& volume, double voxel_m) {
  int64_t sphere = 0, face = 0, inside = 0, outside = 0;
  for (const auto& e : frontels) {
    const Eigen::Vector3d p = (e.k.cast<double>().array() + 0.5).matrix() * voxel_m;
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

std::string Json(double x) { return x >= 0 ? std::to_string(x) : std::string("null"); }

int Run(int argc, char** argv) {
  CommandLine args(argc, argv, 1, {});
  const std::string out_path = args.String("benchmark_out", "");
  if (args.String("benchmark_out_format", "json") != "json") throw std::invalid_argument("bench_scorer writes json only");
  const int frames = static_cast<int>(args.Int("frames", 16));
  const int raycast_views = static_cast<int>(args.Int("raycast-views", 16));
  const int gl_views = static_cast<int>(args.Int("gl-views", 16));
  const int octomap_views = static_cast<int>(args.Int("octomap-views", 8));
  const int cull_check_views = static_cast<int>(args.Int("cull-check-views", 8));
  const int repeat = std::max(1, static_cast<int>(args.Int("repeat", 3)));
  const std::string skip = args.String("skip", "");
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
  tsdf::TsdfFusion fusion(volume_params, poi);
  std::vector<Poi> pois;
  for (const auto& p : scene.pois) pois.push_back({p.center_W, p.radius_m});
  const PinholeCamera sensor = SensorCamera();
  sim::DepthRenderer renderer(sensor);
  renderer.SetScene(scene);
  // Frames from the upper half of each POI's view sphere, as an arm would take them.
  ViewSphereParams sphere;
  sphere.num_rolls = 1;
  sphere.min_latitude_rad = 0.15;
  sphere.max_latitude_rad = 1.2;
  sphere.num_latitudes = 2;
  sphere.num_longitudes = std::max(1, frames / 2);
  for (const auto& p : pois) {
    fusion.ShiftTo(p.center_W);
    for (const auto& c : SampleViewSphere(p.center_W, 0, sphere))
      fusion.Integrate(renderer.Render(c.X_WC), sensor, c.X_WC);
  }
  fusion.ShiftTo(poi);
  fusion.InitPois(pois);
  fusion.Observe();
  const auto t_map1 = Clock::now();
  const auto surfels = fusion.store().Surfels();
  const auto frontels = fusion.store().Frontels();
  // As the scorer's replica holds them: map blocks split into culling cells.
  std::vector<DiskBlock> blocks;
  for (auto& block : test::BlocksFromElements(surfels, frontels, volume_params.voxel_m, kBlockM)) {
    for (auto& cell : SplitIntoCells(std::move(block), kCullCellM)) blocks.push_back(std::move(cell));
  }
  const std::string census = FrontelCensus(frontels, pois, fusion.volume().Bounds_W(), volume_params.voxel_m);
  std::cerr << "map: " << surfels.size() << " surfels, " << frontels.size() << " frontels (" << census << "), "
            << blocks.size() << " blocks, built in " << Seconds(t_map0, t_map1) << " s\n";

  const PinholeCamera camera = PaperVirtualCamera();
  std::vector<View> views;
  std::vector<tsdf::RayCastView> cast_views;
  for (const auto& c : SampleViewSphere(poi, 0, ViewSphereParams())) {
    views.push_back({c.X_WC, poi, volume_params.resolution * volume_params.voxel_m});
    cast_views.push_back({c.X_WC, poi});
  }

  // ---- SRP cpu: per roll, and with roll sharing ----
  const CpuSplatter splatter(camera);
  CpuSplatter::CullStats per_roll_stats, shared_stats;
  std::vector<float> per_roll;
  double srp_cpu_s = -1;
  auto t0 = Clock::now();
  if (!skipped("per_roll")) {
    per_roll = splatter.Score(blocks, views, CpuSplatter::ScoreOptions{true, false}, &per_roll_stats);
    srp_cpu_s = Seconds(t0, Clock::now());
  }
  // The machine is shared: the fastest of `repeat` runs (as for the ray caster below).
  std::vector<float> shared;
  double srp_shared_s = 1e300;
  for (int r = 0; r < repeat; ++r) {
    t0 = Clock::now();
    shared = splatter.Score(blocks, views, CpuSplatter::ScoreOptions{true, true}, &shared_stats);
    srp_shared_s = std::min(srp_shared_s, Seconds(t0, Clock::now()));
  }
  double total = 0, total_shared = 0, worst_relative = -1, max_gain = 0;
  for (size_t v = 0; v < views.size(); ++v) {
    total_shared += shared[v];
    max_gain = std::max<double>(max_gain, shared[v]);
  }
  if (!per_roll.empty()) {
    worst_relative = 0;
    for (size_t v = 0; v < views.size(); ++v) {
      total += per_roll[v];
      if (per_roll[v] > 0.05 * max_gain)
        worst_relative = std::max<double>(worst_relative, std::abs(shared[v] - per_roll[v]) / per_roll[v]);
    }
  }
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
  std::cerr << "srp cpu: per roll " << srp_cpu_s << " s, roll sharing " << srp_shared_s << " s ("
            << shared_stats.renders << " renders; blocks drawn " << shared_stats.blocks_drawn << ", culled "
            << shared_stats.blocks_culled << ", occluded " << shared_stats.blocks_occluded << "; "
            << shared_stats.pixels_tested << " ray-disk tests)\n";

  // ---- RCP / RCV: frontel-tsdf's ray casting on the volume shifted to the
  // POI (one pass gives both): every pixel (stride 1) on a subset of the
  // views, extrapolated, and at the service's default stride 2 on all ----
  double raycast_s = -1, raycast_stride2_s = -1;
  const std::vector<tsdf::RayCastView> cast_subset = EvenSubset(cast_views, raycast_views);
  if (!skipped("raycast")) {
    tsdf::RayCastParams stride1;
    stride1.ray_stride = 1;
    tsdf::RayCastTimings timings1, timings2;
    raycast_s = 1e300;
    for (int r = 0; r < repeat; ++r) {
      tsdf::ScoreViews(fusion, camera, cast_subset, stride1, &timings1);
      raycast_s = std::min(raycast_s, timings1.raycast_s * static_cast<double>(views.size()) / cast_subset.size() +
                                          timings1.shift_s);
    }
    tsdf::RayCastParams stride2;
    stride2.ray_stride = 2;
    t0 = Clock::now();
    tsdf::ScoreViews(fusion, camera, cast_views, stride2, &timings2);
    raycast_stride2_s = Seconds(t0, Clock::now());
    std::cerr << "rcp/rcv: stride 1 " << raycast_s << " s (extrapolated from " << cast_subset.size()
              << " views), stride 2 " << raycast_stride2_s << " s (all views)\n";
  }

  // ---- SRP gl (llvmpipe here; a GPU where EGL finds one): all views on a
  // hardware renderer, else a subset extrapolated; gains against the cpu ----
  double srp_gl_s = -1, gl_worst_relative = -1;
  size_t gl_timed = 0;
  std::string gl_renderer;
#ifdef FRONTEL_BENCH_SCORER_GL
  if (!skipped("gl")) {
    try {
      GlSplatter gl(camera);
      gl_renderer = gl.renderer();
      GlSplatter::Stats stats;
      gl.Score(blocks, {views.front()}, true, &stats, 1);  // uploads the map
      std::vector<View> timed = gl.hardware() ? views : EvenSubset(views, gl_views);
      gl_timed = timed.size();
      t0 = Clock::now();
      const auto gl_gains = gl.Score(blocks, timed, true, &stats, 1);
      srp_gl_s = Seconds(t0, Clock::now()) * static_cast<double>(views.size()) / timed.size();
      const std::vector<float> cpu_gains = splatter.Score(blocks, timed, CpuSplatter::ScoreOptions{true, false});
      gl_worst_relative = 0;
      for (size_t v = 0; v < timed.size(); ++v) {
        if (cpu_gains[v] > 0.05 * max_gain)
          gl_worst_relative = std::max<double>(gl_worst_relative, std::abs(gl_gains[v] - cpu_gains[v]) / cpu_gains[v]);
      }
      std::cerr << "srp gl (" << gl_renderer << "): " << srp_gl_s << " s for " << views.size() << " views (timed "
                << timed.size() << "), worst relative difference to cpu " << gl_worst_relative << "\n";
    } catch (const std::exception& e) {
      std::cerr << "srp gl: " << e.what() << "\n";
    }
  }
#endif

  // ---- OctoMap ----
  double octomap_s = -1, octomap_build_s = -1, octomap_measured_s = -1;
  int64_t unknown_cells = 0, octomap_nodes = 0;
  double octomap_resolution = 0;
  const std::vector<tsdf::RayCastView> octomap_subset = EvenSubset(cast_views, octomap_views);
  if (!skipped("octomap")) {
    t0 = Clock::now();
    const auto tree = OctreeOf(fusion.volume());
    octomap_build_s = Seconds(t0, Clock::now());
    octomap_nodes = static_cast<int64_t>(tree->size());
    octomap_resolution = tree->getResolution();
    t0 = Clock::now();
    for (const auto& v : octomap_subset)
      unknown_cells += OctomapUnknownCells(*tree, fusion.volume().Bounds_W(), camera, v.X_WC);
    octomap_measured_s = Seconds(t0, Clock::now());
    octomap_s = octomap_measured_s * static_cast<double>(views.size()) / octomap_subset.size() * kOctomapSubsample *
                kOctomapSubsample;
    std::cerr << "octomap: " << octomap_s << " s (extrapolated), tree of " << octomap_nodes << " nodes built in "
              << octomap_build_s << " s\n";
  }

  double srp_best = srp_shared_s;
  for (double t : {srp_cpu_s, srp_gl_s})
    if (t > 0) srp_best = std::min(srp_best, t);
  auto speedup = [&](double baseline) { return baseline > 0 ? baseline / srp_best : -1.0; };
  std::ostringstream notes;
  notes << "Map: scenario1 simulated (EGL depth camera, " << renderer.device_description() << "), "
        << sphere.num_latitudes * sphere.num_longitudes
        << " 640x480 frames from the upper view sphere of each of the 3 POIs with the volume centred on it, "
           "fused at 512^3 x 2.9 mm, POI_INIT of the 3 POIs with the volume back on POI 0, OBSERVE. Frontels: "
        << census
        << " (the paper's Table I: ~0.5 M surfels, ~0.3 M frontels after a continuous scan). "
        << "srp_cpu_s and rcp_s/rcv_s: the fastest of " << repeat << " runs each. "
        << "SRP cpu: block culling (frustum, range, beyond the counted region) and occlusion culling, "
        << std::thread::hardware_concurrency() << " threads; roll sharing rendered " << shared_stats.renders
        << " images for " << views.size() << " views (blocks drawn " << shared_stats.blocks_drawn << ", culled "
        << shared_stats.blocks_culled << ", occluded " << shared_stats.blocks_occluded << "; "
        << shared_stats.pixels_tested << " ray-disk tests)";
  if (!per_roll.empty())
    notes << ", worst relative gain difference vs per roll " << worst_relative
          << " (views with > 5% of the top gain), total gain " << total << " vs " << total_shared << " m^2";
  if (cull_checked > 0)
    notes << ". Culling check: " << cull_checked << " views per roll with and without culling, largest gain "
          << "difference " << cull_max_difference << " m^2 (cull_max_difference)";
  notes << ". RCP and RCV are one ray-casting pass of frontel-tsdf's ScoreViews (rcp_s = rcv_s) on the volume "
           "shifted to the POI: every pixel, timed on "
        << cast_subset.size() << " views and extrapolated to " << views.size()
        << " (rcp_s, rcv_s); at the service's default ray_stride 2 on all views (rcp_stride2_s). "
        << "OctoMap: an OcTree of " << kOctomapCellVoxels << "^3-voxel cells (" << octomap_resolution
        << " m, unknown = absent, occupied = any voxel with w > 0 and v < 0) built in " << octomap_build_s
        << " s (not in octomap_s); per view castRay-style computeRayKeys through the volume box counting unique "
           "absent cells until the first occupied one, on every "
        << kOctomapSubsample << "th pixel of every " << kOctomapSubsample << "th row, timed on "
        << octomap_subset.size() << " views (" << octomap_measured_s << " s, mean "
        << unknown_cells / static_cast<int64_t>(octomap_subset.size())
        << " unknown cells per view) and extrapolated to full resolution and " << views.size() << " views. srp_gl_s: "
        << (gl_renderer.empty() ? std::string("the gl backend is not available in this build or machine")
                                : "the gl backend on " + gl_renderer + ", map uploaded before timing, " +
                                      std::to_string(gl_timed) + " views timed and extrapolated to " +
                                      std::to_string(views.size()) + ", worst relative gain difference vs cpu " +
                                      std::to_string(gl_worst_relative))
        << ". Keys of parts left out with --skip are null.";
  std::ostringstream json;
  json.precision(6);
  json << "{\n"
       << "  \"views\": " << views.size() << ",\n"
       << "  \"surfels\": " << surfels.size() << ",\n"
       << "  \"frontels\": " << frontels.size() << ",\n"
       << "  \"width\": " << camera.width << ",\n"
       << "  \"height\": " << camera.height << ",\n"
       << "  \"srp_cpu_s\": " << Json(srp_shared_s) << ",\n"
       << "  \"srp_cpu_per_roll_s\": " << Json(srp_cpu_s) << ",\n"
       << "  \"srp_cpu_roll_sharing_s\": " << Json(srp_shared_s) << ",\n"
       << "  \"srp_gl_s\": " << Json(srp_gl_s) << ",\n"
       << "  \"rcp_s\": " << Json(raycast_s) << ",\n"
       << "  \"rcv_s\": " << Json(raycast_s) << ",\n"
       << "  \"rcp_stride2_s\": " << Json(raycast_stride2_s) << ",\n"
       << "  \"octomap_s\": " << Json(octomap_s) << ",\n"
       << "  \"speedup_srp_vs_rcv\": " << Json(speedup(raycast_s)) << ",\n"
       << "  \"speedup_srp_vs_rcp\": " << Json(speedup(raycast_s)) << ",\n"
       << "  \"speedup_srp_vs_octomap\": " << Json(speedup(octomap_s)) << ",\n"
       << "  \"roll_sharing_speedup\": " << Json(srp_cpu_s > 0 ? srp_cpu_s / srp_shared_s : -1) << ",\n"
       << "  \"roll_sharing_worst_relative_difference\": " << Json(worst_relative) << ",\n"
       << "  \"gl_worst_relative_difference\": " << Json(gl_worst_relative) << ",\n"
       << "  \"cull_max_difference\": " << Json(cull_max_difference) << ",\n"
       << "  \"total_gain_m2\": " << total_shared << ",\n"
       << "  \"map_build_s\": " << Seconds(t_map0, t_map1) << ",\n"
       << "  \"octomap_build_s\": " << Json(octomap_build_s) << ",\n"
       << "  \"gl_renderer\": " << (gl_renderer.empty() ? std::string("null") : "\"" + Escape(gl_renderer) + "\"") << ",\n"
       << "  \"machine\": \"" << Escape(machine) << "\",\n"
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
