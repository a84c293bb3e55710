#pragma once
// The initial scan of scenario 1 (config/scenes/scenario1.yaml) as the
// simulated Kinect-like sensor sees it (EGL depth camera of common/sim_world):
// for each POI, frames from the upper half of its view sphere (radius 0.8 m,
// latitudes 0.15-1.2 rad), as an arm would take them. bench_scorer builds its
// map from it; bench_tsdf times fusion on it (the paper's 512³ x 2.9 mm
// volume on the first POI). Needs FRONTEL_WITH_GL (FRONTEL_SIM_WITH_GL).

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/sim_world/scene.h"

namespace frontel::bench {

/// The Kinect-like simulated sensor of the scan: 640x480, F = 525, 0.3-3 m.
PinholeCamera ScanSensorCamera();

struct ScanFrame {
  size_t poi = 0;               ///< index in scene.pois of the view sphere it was taken on
  Eigen::Isometry3d X_WC;       ///< camera pose
  cv::Mat depth_m;              ///< CV_32FC1, metres along z_C, 0 = no return
};

struct SimScan {
  sim::Scene scene;
  PinholeCamera camera;
  std::string renderer;  ///< the EGL device that rendered it (DepthRenderer::device_description)
  std::vector<ScanFrame> frames;
};

/// Renders the scan: frames_per_poi frames (2 latitudes x frames_per_poi / 2
/// longitudes) on each of the first `pois` POIs (-1: all), POI by POI.
/// Throws std::runtime_error where EGL or the scene cannot be loaded.
SimScan RenderScenario1Scan(int frames_per_poi, int pois = -1);

}  // namespace frontel::bench
