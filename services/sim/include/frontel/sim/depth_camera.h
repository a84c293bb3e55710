#pragma once
// The simulated depth camera as frontel-sim uses it: intrinsics, renderer
// and noise in one Params struct (services.frontel-sim.camera in
// system.yaml, say), and Capture = render the true scene + noise.

#include <opencv2/core.hpp>

#include "frontel/common/camera.h"
#include "frontel/common/config.h"
#include "frontel/sim/depth_noise.h"
#include "frontel/sim_world/depth_renderer.h"
#include "frontel/sim_world/scene.h"

namespace frontel::sim {

struct DepthCameraParams {
  int width = 640;
  int height = 480;
  double fx = 528.0;  ///< paper: F = 528 px
  double fy = 528.0;
  double cx = 319.5;
  double cy = 239.5;
  double min_range_m = 0.5;  ///< Kinect v1
  double max_range_m = 4.0;
  double rate_hz = 30.0;  ///< frame rate; used by the caller's loop
  DepthRendererParams renderer;
  DepthNoiseParams noise;

  template <class V>
  void Visit(V& v) {
    v("width", width, "image width, px", config::InRange<int>(1, 8192));
    v("height", height, "image height, px", config::InRange<int>(1, 8192));
    v("fx", fx, "focal length x, px", config::Positive<double>());
    v("fy", fy, "focal length y, px", config::Positive<double>());
    v("cx", cx, "principal point x, px (pixel (0, 0) centred at 0)");
    v("cy", cy, "principal point y, px");
    v("min_range_m", min_range_m, "nearest return, m", config::NonNegative<double>());
    v("max_range_m", max_range_m, "farthest return, m", config::Positive<double>());
    v("rate_hz", rate_hz, "frame rate, Hz", config::Positive<double>());
    v("renderer", renderer, "EGL/OpenGL depth renderer");
    v("noise", noise, "Kinect-like noise model");
  }

  /// Throws std::invalid_argument naming the bad field (PinholeCamera::Validate).
  PinholeCamera Camera() const;
};

class SimDepthCamera {
 public:
  explicit SimDepthCamera(const DepthCameraParams& params);

  void SetScene(const Scene& scene) {
    renderer_.SetScene(scene);
    last_render_ = cv::Mat();
  }
  void SetObjectPose(size_t index, const Eigen::Isometry3d& X_WO) {
    renderer_.SetObjectPose(index, X_WO);
    last_render_ = cv::Mat();
  }

  /// Depth z in metres (CV_32FC1, 0 = no return) seen from X_WC, noise applied.
  /// The true image of an unchanged pose and scene is reused (the arm at
  /// rest: no render, which on llvmpipe costs most of a core at 30 Hz), and
  /// with it its missing-return mask (the noise model's per-pixel normals:
  /// most of the rest); the noise is drawn afresh for every frame either way.
  cv::Mat Capture(const Eigen::Isometry3d& X_WC) {
    if (last_render_.empty() || X_WC.matrix() != last_X_WC_.matrix()) {
      last_render_ = renderer_.Render(X_WC);
      last_X_WC_ = X_WC;
      last_missing_ = noise_.params().enabled ? noise_.MissingMask(last_render_, camera_) : cv::Mat();
      ++renders_;
    }
    if (!noise_.params().enabled) return last_render_.clone();
    return noise_.ApplyWithMask(last_render_, last_missing_, camera_);
  }
  /// Images rendered (captures from a new pose or scene).
  int64_t renders() const { return renders_; }
  /// The same as CV_16UC1 millimetres (what DEPTH_RAW carries).
  cv::Mat CaptureMillimetres(const Eigen::Isometry3d& X_WC) { return DepthToMillimetres(Capture(X_WC)); }

  const PinholeCamera& camera() const { return camera_; }
  const DepthRenderer& renderer() const { return renderer_; }

 private:
  PinholeCamera camera_;
  DepthRenderer renderer_;
  DepthNoise noise_;
  cv::Mat last_render_;   ///< the true image of last_X_WC_ (empty: none or stale)
  cv::Mat last_missing_;  ///< its MissingMask (noise on)
  Eigen::Isometry3d last_X_WC_ = Eigen::Isometry3d::Identity();
  int64_t renders_ = 0;
};

}  // namespace frontel::sim
