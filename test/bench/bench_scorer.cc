// The cpu splatter of frontel-scorer: 960 views of one POI (the paper's
// sampling) at 560x540, F = 528, on a synthetic map of about 50k elements
// (a frontel shell around the POI, a surfel table, floor and wall) in 0.25 m
// blocks, with block culling on and off (same gains).
//   ./frontel bench scorer --out build/bench/scorer.json

#include <benchmark/benchmark.h>

#include <cmath>
#include <map>
#include <random>

#include "frontel/common/view_sampling.h"
#include "services/scorer/cpu_splatter.h"
#ifdef FRONTEL_BENCH_SCORER_GL
#include "services/scorer/gl_splatter.h"
#endif

namespace frontel::scorer {
namespace {

constexpr float kBlockM = 0.25f;
constexpr float kRadius = 0.0050229f;  // sqrt(3) e, e = 2.9 mm
const Eigen::Vector3d kPoi(1.0, 0.0, 0.9);

const std::vector<DiskBlock>& Map() {
  static const std::vector<DiskBlock> blocks = [] {
    std::mt19937 random(5);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Disk> disks;
    const Eigen::Vector3f poi = kPoi.cast<float>();
    for (int i = 0; i < 10000; ++i) {  // frontel shell, r = 0.15 m
      const float z = 2 * u(random) - 1, a = static_cast<float>(2 * M_PI) * u(random);
      const float s = std::sqrt(1 - z * z);
      Disk d;
      d.n_W = Eigen::Vector3f(s * std::cos(a), s * std::sin(a), z);
      d.p_W = poi + 0.15f * d.n_W;
      d.radius_m = kRadius;
      d.frontel = true;
      disks.push_back(d);
    }
    auto plane = [&](int n, const Eigen::Vector3f& origin, const Eigen::Vector3f& e1,
                     const Eigen::Vector3f& e2) {
      const Eigen::Vector3f normal = e1.cross(e2).normalized();
      for (int i = 0; i < n; ++i) {
        Disk d;
        d.p_W = origin + u(random) * e1 + u(random) * e2;
        d.n_W = normal;
        d.radius_m = 2.5f * kRadius;
        disks.push_back(d);
      }
    };
    plane(10000, {0.5f, -0.5f, 0.7f}, {1, 0, 0}, {0, 1, 0});     // table top
    plane(15000, {-1.0f, -2.0f, 0.0f}, {4, 0, 0}, {0, 4, 0});    // floor
    plane(15000, {3.0f, -2.0f, 0.0f}, {0, 4, 0}, {0, 0, 2.5f});  // wall
    std::map<std::array<int32_t, 3>, DiskBlock> by_key;
    for (const Disk& d : disks) {
      std::array<int32_t, 3> key;
      for (int k = 0; k < 3; ++k) key[k] = static_cast<int32_t>(std::floor(d.p_W[k] / kBlockM));
      by_key[key].key = key;
      by_key[key].disks.push_back(d);
    }
    std::vector<DiskBlock> out;
    for (auto& [key, block] : by_key) {
      ComputeBounds(&block);
      out.push_back(std::move(block));
    }
    return out;
  }();
  return blocks;
}

void BM_Score960Views(benchmark::State& state) {
  const bool cull = state.range(0) != 0;
  const CpuSplatter splatter(PaperVirtualCamera());
  std::vector<View> views;
  for (const auto& c : SampleViewSphere(kPoi, 0, ViewSphereParams())) views.push_back({c.X_WC, kPoi, 1.5});
  size_t elements = 0;
  for (const auto& b : Map()) elements += b.disks.size();
  CpuSplatter::CullStats stats;
  double total = 0;
  for (auto _ : state) {
    const auto gains = splatter.Score(Map(), views, cull, &stats);
    total = 0;
    for (float g : gains) total += g;
    benchmark::DoNotOptimize(total);
  }
  state.counters["views"] = static_cast<double>(views.size());
  state.counters["elements"] = static_cast<double>(elements);
  state.counters["blocks"] = static_cast<double>(Map().size());
  state.counters["blocks_culled_per_view"] = static_cast<double>(stats.blocks_culled) / views.size();
  state.counters["total_gain_m2"] = total;
  state.SetLabel(cull ? "culling on" : "culling off");
}
BENCHMARK(BM_Score960Views)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

#ifdef FRONTEL_BENCH_SCORER_GL
// The gl backend on the same map and views: the map is uploaded in the first
// iteration only (one map version), phases from GlSplatter::Stats of the last.
void BM_Score960ViewsGl(benchmark::State& state) {
  const bool cull = state.range(0) != 0;
  GlSplatter splatter(PaperVirtualCamera());
  std::vector<View> views;
  for (const auto& c : SampleViewSphere(kPoi, 0, ViewSphereParams())) views.push_back({c.X_WC, kPoi, 1.5});
  GlSplatter::Stats stats;
  double total = 0, upload_s = 0;
  for (auto _ : state) {
    const auto gains = splatter.Score(Map(), views, cull, &stats, /*map_version=*/1);
    upload_s += stats.upload_s;
    total = 0;
    for (float g : gains) total += g;
    benchmark::DoNotOptimize(total);
  }
  state.counters["views"] = static_cast<double>(views.size());
  state.counters["upload_s"] = upload_s;
  state.counters["render_s"] = stats.render_s;
  state.counters["reduce_s"] = stats.reduce_s;
  state.counters["download_s"] = stats.download_s;
  state.counters["quad_blocks_per_view"] = static_cast<double>(stats.quad_blocks) / views.size();
  state.counters["blocks_culled_per_view"] = static_cast<double>(stats.blocks_culled) / views.size();
  state.counters["total_gain_m2"] = total;
  state.SetLabel(std::string(cull ? "culling on, " : "culling off, ") + splatter.renderer());
}
BENCHMARK(BM_Score960ViewsGl)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);
#endif

}  // namespace
}  // namespace frontel::scorer

BENCHMARK_MAIN();
