#pragma once
// A Kinect v1 through libfreenect (Debian libfreenect0.5). Depth is taken
// in FREENECT_DEPTH_11BIT and converted to millimetres here with the
// device's zero-plane constants (frontel/common/kinect_depth.h), or, on a
// real device, in FREENECT_DEPTH_REGISTERED (millimetres, registered to the
// RGB camera by the library). The same binary runs against Debian's fakenect
// (LD_LIBRARY_PATH=/usr/lib/<arch>/fakenect, FAKENECT_PATH=recording): only
// functions fakenect also provides are linked; the device's constants
// (freenect_copy_registration, which fakenect 0.5.3 lacks) are looked up at
// run time.

#include <memory>
#include <string>

#include "frontel/camera/depth_device.h"
#include "frontel/common/config.h"
#include "frontel/common/kinect_depth.h"

namespace frontel::camera {

struct FreenectParams {
  int index = 0;                     ///< which Kinect when no serial is given
  std::string serial = "";           ///< camera serial ("" = by index)
  std::string depth_mode = "raw11";  ///< raw11 (converted here) or registered (library mm, real devices only)
  /// Where the raw -> mm constants come from: device (the firmware's, error
  /// when the library cannot tell), config (`kinect` below), auto (device
  /// when the library offers them, else config: fakenect).
  std::string constants = "auto";
  KinectDepthConstants kinect;
  double clock_hz = 60e6;  ///< the frame timestamp's tick rate (PS1080: 60 MHz, 32 bits)

  template <class V>
  void Visit(V& v) {
    v("index", index, "Kinect index when no serial is given", config::InRange<int>(0, 64));
    v("serial", serial, "camera serial (\"\" = by index)");
    v("depth_mode", depth_mode, "raw11 (11-bit converted with the constants) or registered (library mm)",
      config::OneOf({"raw11", "registered"}));
    v("constants", constants, "raw->mm constants: auto, device or config",
      config::OneOf({"auto", "device", "config"}));
    v("kinect", kinect, "raw->mm constants used when taken from config");
    v("clock_hz", clock_hz, "device timestamp tick rate, Hz", config::Positive<double>());
  }
};

class FreenectDevice : public DepthDevice {
 public:
  /// Opens the device; throws NoDeviceError when libfreenect finds none or
  /// not the one asked for, std::runtime_error for other failures.
  FreenectDevice(const FreenectParams& params, double min_range_m, double max_range_m);
  ~FreenectDevice() override;

  std::string Describe() const override;
  PinholeCamera DeviceIntrinsics() const override;
  std::optional<DeviceFrame> Next(double timeout_s) override;

  /// The constants in use and where they came from ("device" or "config").
  const KinectDepthConstants& constants() const { return constants_; }
  const std::string& constants_source() const { return constants_source_; }

 private:
  struct Lib;
  std::unique_ptr<Lib> lib_;
  FreenectParams params_;
  KinectDepthConstants constants_;
  std::string constants_source_;
  std::unique_ptr<KinectDepthTable> table_;
  double min_range_m_, max_range_m_;
};

}  // namespace frontel::camera
