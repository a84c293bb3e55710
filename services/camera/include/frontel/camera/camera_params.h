#pragma once
// frontel-camera's parameters (services.frontel-camera in system.yaml) and
// the pieces of its loop that need no bus: opening the configured device and
// the intrinsics a frame is published with.

#include <memory>
#include <string>

#include "frontel/camera/clock_sync.h"
#include "frontel/camera/depth_device.h"
#include "frontel/camera/freenect_device.h"
#include "frontel/camera/openni2_device.h"
#include "frontel/common/config.h"

namespace frontel::camera {

struct CameraParams {
  std::string driver = "freenect";  ///< freenect or openni2
  std::string camera_id = "wrist";  ///< camera_id in DEPTH_RAW (what frontel-sim calls its camera)
  std::string encoding = "raw";     ///< DEPTH_RAW encoding: raw or png
  double max_rate_hz = 0.0;  ///< publish at most this often (frames in between are skipped); 0 = every frame
  double min_range_m = 0.5;  ///< nearer depths become 0 (no return)
  double max_range_m = 4.0;  ///< farther depths become 0
  /// Intrinsics; 0 takes the device's (freenect: focal length from the
  /// zero-plane constants, principal point at the image centre; OpenNI2:
  /// from the stream's field of view).
  double fx = 0.0, fy = 0.0, cx = 0.0, cy = 0.0;
  double frame_timeout_s = 2.0;     ///< no frame for this long: the device is taken as lost
  double reconnect_period_s = 1.0;  ///< wait between attempts to open it again
  ClockSyncParams clock;
  FreenectParams freenect;
  OpenNi2Params openni2;

  template <class V>
  void Visit(V& v) {
    v("driver", driver, "freenect (libfreenect, Kinect v1) or openni2",
      config::OneOf({"freenect", "openni2"}));
    v("camera_id", camera_id, "camera_id in DEPTH_RAW", config::NonEmpty());
    v("encoding", encoding, "DEPTH_RAW encoding", config::OneOf({"raw", "png"}));
    v("max_rate_hz", max_rate_hz, "publish at most this often, Hz (0 = every frame)",
      config::InRange<double>(0.0, 1000.0));
    v("min_range_m", min_range_m, "nearest depth kept, m", config::NonNegative<double>());
    v("max_range_m", max_range_m, "farthest depth kept, m", config::Positive<double>());
    v("fx", fx, "focal length x, px (0 = the device's)", config::NonNegative<double>());
    v("fy", fy, "focal length y, px (0 = the device's)", config::NonNegative<double>());
    v("cx", cx, "principal point x, px (0 = the device's; pixel (0, 0) centred at 0)",
      config::NonNegative<double>());
    v("cy", cy, "principal point y, px (0 = the device's)", config::NonNegative<double>());
    v("frame_timeout_s", frame_timeout_s, "no frame for this long: device lost, s",
      config::Positive<double>());
    v("reconnect_period_s", reconnect_period_s, "wait between reconnection attempts, s",
      config::Positive<double>());
    v("clock", clock, "device clock -> host clock estimator");
    v("freenect", freenect, "libfreenect driver (Kinect v1)");
    v("openni2", openni2, "OpenNI2 driver (devices, .oni files)");
  }

  /// Cross-field checks (min < max range); throws std::invalid_argument
  /// naming the keys.
  void Validate() const;
};

/// Opens the configured driver's device; throws NoDeviceError when there
/// is none, std::runtime_error for a driver this build lacks or a failure.
std::unique_ptr<DepthDevice> OpenDevice(const CameraParams& params);

/// Whether this build has the OpenNI2 driver.
bool HaveOpenNi2();

/// The intrinsics frames go out with: the configured values where given,
/// the device's elsewhere; validated.
PinholeCamera PublishedIntrinsics(const CameraParams& params, const PinholeCamera& device);

}  // namespace frontel::camera
