#pragma once
// What frontel-camera needs of a depth camera, whatever the library behind
// it (libfreenect, OpenNI2): open it, take the next frame with the device's
// own timestamp, say when it is gone. No bus here.

#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include <opencv2/core.hpp>

#include "frontel/common/camera.h"

namespace frontel::camera {

/// No device to open: none attached, or none matching the selection. The
/// message says what was looked for and what was found.
class NoDeviceError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The device was open and stopped answering (unplugged, USB error, end of
/// a recording): frontel-camera closes it and opens it again.
class DeviceLostError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One depth image as the device delivered it.
struct DeviceFrame {
  cv::Mat depth;  ///< CV_16UC1, depth z along the optical axis in depth_unit_m, 0 = no return
  double depth_unit_m =
      0.001;  ///< metres per count (the device's unit: 1 mm, or 100 µm for some OpenNI2 devices)
  uint64_t device_time_us = 0;  ///< exposure on the device clock, µs, unwrapped (any epoch)
  int64_t arrival_utime = 0;    ///< host wall-clock time the frame reached us, µs
};

class DepthDevice {
 public:
  virtual ~DepthDevice() = default;

  /// Which device this is (library, serial/URI, mode), for logs.
  virtual std::string Describe() const = 0;
  /// The intrinsics the device reports (size, focal length, principal point).
  virtual PinholeCamera DeviceIntrinsics() const = 0;
  /// Waits at most timeout_s for the next frame; nothing on a timeout.
  /// Throws DeviceLostError when the device is gone.
  virtual std::optional<DeviceFrame> Next(double timeout_s) = 0;
};

}  // namespace frontel::camera
