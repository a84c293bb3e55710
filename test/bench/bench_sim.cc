// The simulated depth camera: scenario 1 rendered at 640 x 480 from views
// on the 0.8 m sphere around each POI (as the NBV loop requests them), with
// and without the Kinect noise model, plus the noise model alone.
//   ./frontel bench sim --out build/bench/sim.json

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <numbers>

#include "frontel/common/geometry.h"
#include "frontel/sim/depth_noise.h"
#include "frontel/sim_world/depth_renderer.h"
#include "frontel/sim_world/scene_loader.h"

namespace frontel::sim {
namespace {

const Scene& Scenario1() {
  static const Scene scene = LoadScene(FindSceneDir() + "/scenario1.yaml");
  return scene;
}

std::vector<Eigen::Isometry3d> Views() {
  std::vector<Eigen::Isometry3d> views;
  for (const auto& poi : Scenario1().pois) {
    for (int k = 0; k < 4; ++k) {
      const double azimuth = std::numbers::pi * (0.75 + 0.25 * k), elevation = 0.8;
      const Eigen::Vector3d direction(std::cos(elevation) * std::cos(azimuth),
                                      std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
      views.push_back(LookAt(poi.center_W + 0.8 * direction, poi.center_W, 0.0));
    }
  }
  return views;
}

DepthRenderer& Renderer() {
  static DepthRenderer renderer{PinholeCamera{}};  // 640 x 480, F = 528
  return renderer;
}

void BM_SimDepthFrame(benchmark::State& state) {
  const bool noisy = state.range(0) != 0;
  DepthRenderer& renderer = Renderer();
  renderer.SetScene(Scenario1());
  DepthNoiseParams params;
  params.enabled = noisy;
  DepthNoise noise(params);
  const auto views = Views();
  size_t i = 0;
  for (auto _ : state) {
    cv::Mat depth = noise.Apply(renderer.Render(views[i++ % views.size()]), renderer.camera());
    benchmark::DoNotOptimize(depth.data);
  }
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.SetLabel(std::string(noisy ? "noise on, " : "noise off, ") + renderer.device_description());
}
BENCHMARK(BM_SimDepthFrame)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SimDepthNoiseOnly(benchmark::State& state) {
  DepthRenderer& renderer = Renderer();
  renderer.SetScene(Scenario1());
  const cv::Mat depth = renderer.Render(Views()[0]);
  DepthNoise noise(DepthNoiseParams{});
  for (auto _ : state) benchmark::DoNotOptimize(noise.Apply(depth, renderer.camera()).data);
  state.counters["fps"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_SimDepthNoiseOnly)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace frontel::sim

BENCHMARK_MAIN();
