#include "frontel/camera/freenect_device.h"

#include <dlfcn.h>
#include <libfreenect.h>
#include <libfreenect_registration.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "frontel/camera/clock_sync.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"

namespace frontel::camera {

struct FreenectDevice::Lib {
  freenect_context* ctx = nullptr;
  freenect_device* dev = nullptr;
  bool depth_started = false;
  bool have_frame = false;
  uint32_t timestamp = 0;
  int64_t arrival_utime = 0;
  cv::Mat buffer;  ///< CV_16UC1 640 x 480: the last delivered frame
  DeviceClock clock{32, 60e6};

  static void OnDepth(freenect_device* dev, void* depth, uint32_t timestamp) {
    auto* self = static_cast<Lib*>(freenect_get_user(dev));
    if (self == nullptr || depth == nullptr) return;
    // fakenect frees the buffer after the callback: copy now.
    std::memcpy(self->buffer.data, depth, self->buffer.total() * sizeof(uint16_t));
    self->timestamp = timestamp;
    self->arrival_utime = NowUtime();
    self->have_frame = true;
  }

  ~Lib() {
    if (dev != nullptr) {
      if (depth_started) freenect_stop_depth(dev);
      freenect_close_device(dev);
    }
    if (ctx != nullptr) freenect_shutdown(ctx);
  }
};

namespace {

// freenect_copy_registration / freenect_destroy_registration, when the
// loaded libfreenect has them (the real one; fakenect 0.5.3 does not).
using CopyRegistration = freenect_registration (*)(freenect_device*);
using DestroyRegistration = int (*)(freenect_registration*);

bool DeviceConstants(freenect_device* dev, KinectDepthConstants* out) {
  auto copy = reinterpret_cast<CopyRegistration>(dlsym(RTLD_DEFAULT, "freenect_copy_registration"));
  auto destroy = reinterpret_cast<DestroyRegistration>(dlsym(RTLD_DEFAULT, "freenect_destroy_registration"));
  if (copy == nullptr || destroy == nullptr) return false;
  freenect_registration reg = copy(dev);
  KinectDepthConstants k;
  k.reference_distance = reg.zero_plane_info.reference_distance;
  k.reference_pixel_size = reg.zero_plane_info.reference_pixel_size;
  k.dcmos_emitter_dist = reg.zero_plane_info.dcmos_emitter_dist;
  k.const_shift = reg.const_shift;
  destroy(&reg);
  try {
    k.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(std::string("libfreenect: the device's registration data is unusable: ") +
                             e.what());
  }
  *out = k;
  return true;
}

}  // namespace

FreenectDevice::FreenectDevice(const FreenectParams& params, double min_range_m, double max_range_m)
    : lib_(std::make_unique<Lib>()), params_(params), min_range_m_(min_range_m), max_range_m_(max_range_m) {
  lib_->clock = DeviceClock(32, params.clock_hz);
  lib_->buffer = cv::Mat(kKinectHeight, kKinectWidth, CV_16UC1, cv::Scalar(0));
  if (freenect_init(&lib_->ctx, nullptr) < 0 || lib_->ctx == nullptr) {
    lib_->ctx = nullptr;
    throw NoDeviceError("libfreenect: freenect_init failed (no USB access?)");
  }
  if (dlsym(RTLD_DEFAULT, "freenect_copy_registration") == nullptr) {
    // fakenect: it would exit() from freenect_process_events without a
    // readable recording; say so here instead.
    const char* path = std::getenv("FAKENECT_PATH");
    if (path == nullptr || *path == '\0') {
      throw NoDeviceError(
          "libfreenect is fakenect (LD_LIBRARY_PATH) but FAKENECT_PATH is not set: "
          "set it to a recording folder (frontel-sim record-fakenect DIR)");
    }
    if (!std::ifstream(std::string(path) + "/INDEX.txt")) {
      throw NoDeviceError(std::string("fakenect: FAKENECT_PATH=") + path + " has no readable INDEX.txt");
    }
  }
  freenect_set_log_level(lib_->ctx, FREENECT_LOG_WARNING);
  freenect_select_subdevices(lib_->ctx, FREENECT_DEVICE_CAMERA);
  const int count = freenect_num_devices(lib_->ctx);
  if (count <= 0) {
    throw NoDeviceError("libfreenect found no Kinect (freenect_num_devices = " + std::to_string(count) +
                        "): is it plugged in, on its own power supply, and readable by this user (udev rules "
                        "of libfreenect0.5)?");
  }
  if (!params.serial.empty()) {
    if (freenect_open_device_by_camera_serial(lib_->ctx, &lib_->dev, params.serial.c_str()) < 0) {
      lib_->dev = nullptr;
      throw NoDeviceError("libfreenect: no Kinect with serial '" + params.serial + "' among " +
                          std::to_string(count) + " found");
    }
  } else {
    if (params.index >= count) {
      throw NoDeviceError("libfreenect: Kinect index " + std::to_string(params.index) + " asked for, " +
                          std::to_string(count) + " found");
    }
    if (freenect_open_device(lib_->ctx, &lib_->dev, params.index) < 0) {
      lib_->dev = nullptr;
      throw NoDeviceError("libfreenect: cannot open Kinect " + std::to_string(params.index) +
                          " (in use by another program, or no permission)");
    }
  }
  freenect_set_user(lib_->dev, lib_.get());

  const bool registered = params.depth_mode == "registered";
  if (!registered) {
    if (params.constants == "config") {
      constants_ = params.kinect;
      constants_source_ = "config";
    } else if (DeviceConstants(lib_->dev, &constants_)) {
      constants_source_ = "device";
    } else if (params.constants == "auto") {
      constants_ = params.kinect;
      constants_source_ = "config (this libfreenect cannot read the device's: fakenect?)";
    } else {
      throw std::runtime_error(
          "libfreenect: constants: device, but this libfreenect has no freenect_copy_registration "
          "(fakenect?): "
          "use constants: auto or config");
    }
    constants_.Validate();
    table_ = std::make_unique<KinectDepthTable>(constants_, min_range_m * 1000.0, max_range_m * 1000.0);
  }
  const freenect_frame_mode mode = freenect_find_depth_mode(
      FREENECT_RESOLUTION_MEDIUM, registered ? FREENECT_DEPTH_REGISTERED : FREENECT_DEPTH_11BIT);
  if (!mode.is_valid || freenect_set_depth_mode(lib_->dev, mode) < 0) {
    throw std::runtime_error("libfreenect: the device refused depth mode " + params.depth_mode +
                             " at 640x480");
  }
  freenect_set_depth_callback(lib_->dev, &Lib::OnDepth);
  if (freenect_start_depth(lib_->dev) < 0)
    throw std::runtime_error("libfreenect: freenect_start_depth failed");
  lib_->depth_started = true;
}

FreenectDevice::~FreenectDevice() = default;

std::string FreenectDevice::Describe() const {
  std::ostringstream s;
  s << "libfreenect Kinect ";
  if (params_.serial.empty()) {
    s << "index " << params_.index;
  } else {
    s << "serial " << params_.serial;
  }
  s << ", 640x480 " << params_.depth_mode;
  if (table_) {
    s << ", raw->mm constants from " << constants_source_ << " (ZPD " << constants_.reference_distance
      << ", ZPPS " << constants_.reference_pixel_size << " mm, emitter " << constants_.dcmos_emitter_dist
      << " cm, shift " << constants_.const_shift << ")";
  }
  return s.str();
}

PinholeCamera FreenectDevice::DeviceIntrinsics() const {
  PinholeCamera c;
  c.width = kKinectWidth;
  c.height = kKinectHeight;
  c.fx = c.fy = constants_.FocalLengthPx(kKinectWidth);
  // libfreenect's freenect_camera_to_world: the optical axis through pixel (320, 240).
  c.cx = kKinectWidth / 2.0;
  c.cy = kKinectHeight / 2.0;
  c.min_range_m = min_range_m_;
  c.max_range_m = max_range_m_;
  return c;
}

std::optional<DeviceFrame> FreenectDevice::Next(double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  lib_->have_frame = false;
  while (!lib_->have_frame) {
    const double left =
        std::max(0.0, std::chrono::duration<double>(deadline - std::chrono::steady_clock::now()).count());
    timeval tv{};
    tv.tv_sec = static_cast<time_t>(left);
    tv.tv_usec = static_cast<suseconds_t>((left - static_cast<double>(tv.tv_sec)) * 1e6);
    const int rc = freenect_process_events_timeout(lib_->ctx, &tv);
    if (rc < 0) {
      throw DeviceLostError("libfreenect: freenect_process_events failed (" + std::to_string(rc) +
                            "): the Kinect is gone (unplugged, USB error) or the fakenect recording ended");
    }
    if (left <= 0) break;
  }
  if (!lib_->have_frame) return std::nullopt;
  DeviceFrame frame;
  frame.arrival_utime = lib_->arrival_utime;
  frame.device_time_us = lib_->clock.Microseconds(lib_->timestamp);
  frame.depth_unit_m = 0.001;
  if (table_) {
    frame.depth = cv::Mat(kKinectHeight, kKinectWidth, CV_16UC1);
    table_->Convert(lib_->buffer.ptr<uint16_t>(), lib_->buffer.total(), frame.depth.ptr<uint16_t>());
  } else {
    // Registered millimetres: only the range limits are applied here.
    frame.depth = lib_->buffer.clone();
    const auto lo = static_cast<uint16_t>(min_range_m_ * 1000.0),
               hi = static_cast<uint16_t>(max_range_m_ * 1000.0);
    frame.depth.forEach<uint16_t>([&](uint16_t& d, const int*) {
      if (d < lo || d > hi) d = 0;
    });
  }
  return frame;
}

}  // namespace frontel::camera
