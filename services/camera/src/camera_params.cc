#include "frontel/camera/camera_params.h"

#include <stdexcept>

namespace frontel::camera {

void CameraParams::Validate() const {
  if (!(min_range_m < max_range_m)) {
    throw std::invalid_argument("services.frontel-camera: min_range_m (" + std::to_string(min_range_m) +
                                ") must be < max_range_m (" + std::to_string(max_range_m) + ")");
  }
}

bool HaveOpenNi2() {
#ifdef FRONTEL_CAMERA_WITH_OPENNI2
  return true;
#else
  return false;
#endif
}

std::unique_ptr<DepthDevice> OpenDevice(const CameraParams& params) {
  params.Validate();
  if (params.driver == "freenect") {
    return std::make_unique<FreenectDevice>(params.freenect, params.min_range_m, params.max_range_m);
  }
  if (params.driver == "openni2") {
#ifdef FRONTEL_CAMERA_WITH_OPENNI2
    return std::make_unique<OpenNi2Device>(params.openni2, params.min_range_m, params.max_range_m);
#else
    throw std::runtime_error(
        "this frontel-camera was built without OpenNI2 (install libopenni2-dev and rebuild)");
#endif
  }
  throw std::invalid_argument("services.frontel-camera.driver: unknown driver '" + params.driver + "'");
}

PinholeCamera PublishedIntrinsics(const CameraParams& params, const PinholeCamera& device) {
  PinholeCamera c = device;
  if (params.fx > 0) c.fx = params.fx;
  if (params.fy > 0) c.fy = params.fy;
  if (params.cx > 0) c.cx = params.cx;
  if (params.cy > 0) c.cy = params.cy;
  c.min_range_m = params.min_range_m;
  c.max_range_m = params.max_range_m;
  c.Validate();
  return c;
}

}  // namespace frontel::camera
