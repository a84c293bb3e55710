#pragma once
// OpenNI2 depth cameras (Kinect v1, Asus Xtion, Orbbec Astra through their
// OpenNI2 drivers; Debian libopenni2-0) and .oni recordings through
// OpenNI2's own file device. Depth comes in the unit the stream reports:
// PIXEL_FORMAT_DEPTH_1_MM (1 mm) or PIXEL_FORMAT_DEPTH_100_UM (100 µm);
// frame timestamps are µs on the device clock.

#include <memory>
#include <string>

#include "frontel/camera/depth_device.h"
#include "frontel/common/config.h"

namespace frontel::camera {

struct OpenNi2Params {
  std::string uri = "";  ///< "" = the first device; a device URI; or a path ending in .oni (playback)
  int width = 640;
  int height = 480;
  int fps = 30;
  std::string pixel_format = "auto";  ///< auto (the device's default), 1mm or 100um
  bool oni_realtime = true;           ///< .oni playback at recorded speed (false: as fast as read)

  template <class V>
  void Visit(V& v) {
    v("uri", uri, "device URI, .oni file, or \"\" for the first device");
    v("width", width, "depth mode width, px", config::InRange<int>(1, 4096));
    v("height", height, "depth mode height, px", config::InRange<int>(1, 4096));
    v("fps", fps, "depth mode frame rate, Hz", config::InRange<int>(1, 1000));
    v("pixel_format", pixel_format, "depth unit: auto, 1mm or 100um",
      config::OneOf({"auto", "1mm", "100um"}));
    v("oni_realtime", oni_realtime, ".oni playback at recorded speed");
  }
};

/// Metres per count of an OpenNI2 depth pixel format (openni::PixelFormat:
/// DEPTH_1_MM 0.001, DEPTH_100_UM 0.0001); throws std::invalid_argument for
/// any other format (shift formats carry no metric depth).
double OpenNi2DepthUnitMetres(int pixel_format);

/// Focal length in pixels of an image `width` wide with horizontal field
/// of view hfov_rad (what OpenNI2 streams report instead of intrinsics).
double FocalLengthFromFov(int width, double hfov_rad);

class OpenNi2Device : public DepthDevice {
 public:
  /// Initialises OpenNI2 and opens the device or file; throws NoDeviceError
  /// when there is none (the message lists what OpenNI2 enumerated and its
  /// own error), std::runtime_error when the depth mode is not offered.
  OpenNi2Device(const OpenNi2Params& params, double min_range_m, double max_range_m);
  ~OpenNi2Device() override;

  std::string Describe() const override;
  PinholeCamera DeviceIntrinsics() const override;
  std::optional<DeviceFrame> Next(double timeout_s) override;

 private:
  struct Lib;
  std::unique_ptr<Lib> lib_;
  OpenNi2Params params_;
  double min_range_m_, max_range_m_;
};

}  // namespace frontel::camera
