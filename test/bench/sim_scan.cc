#include "sim_scan.h"

#include <algorithm>

#include "frontel/common/view_sampling.h"
#include "frontel/sim_world/depth_renderer.h"
#include "frontel/sim_world/scene_loader.h"

namespace frontel::bench {

PinholeCamera ScanSensorCamera() {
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

SimScan RenderScenario1Scan(int frames_per_poi, int pois) {
  SimScan scan;
  scan.scene = sim::LoadScene(sim::FindSceneDir() + "/scenario1.yaml");
  scan.camera = ScanSensorCamera();
  sim::DepthRenderer renderer(scan.camera);
  renderer.SetScene(scan.scene);
  scan.renderer = renderer.device_description();
  ViewSphereParams sphere;
  sphere.num_rolls = 1;
  sphere.min_latitude_rad = 0.15;
  sphere.max_latitude_rad = 1.2;
  sphere.num_latitudes = 2;
  sphere.num_longitudes = std::max(1, frames_per_poi / 2);
  const size_t count = pois < 0 ? scan.scene.pois.size() : std::min<size_t>(pois, scan.scene.pois.size());
  for (size_t i = 0; i < count; ++i)
    for (const auto& c : SampleViewSphere(scan.scene.pois[i].center_W, 0, sphere))
      scan.frames.push_back({i, c.X_WC, renderer.Render(c.X_WC)});
  return scan;
}

}  // namespace frontel::bench
