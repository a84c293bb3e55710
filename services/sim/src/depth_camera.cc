#include "frontel/sim/depth_camera.h"

namespace frontel::sim {

PinholeCamera DepthCameraParams::Camera() const {
  PinholeCamera c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  c.min_range_m = min_range_m;
  c.max_range_m = max_range_m;
  c.Validate();
  return c;
}

SimDepthCamera::SimDepthCamera(const DepthCameraParams& params)
    : camera_(params.Camera()), renderer_(camera_, params.renderer), noise_(params.noise) {}

}  // namespace frontel::sim
