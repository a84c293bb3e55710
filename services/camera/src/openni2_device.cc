#include "frontel/camera/openni2_device.h"

#include <OpenNI.h>

#include <cmath>
#include <mutex>
#include <sstream>

#include "frontel/common/time.h"

namespace frontel::camera {
namespace {

bool EndsWith(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

std::string OniError() {
  std::string e = openni::OpenNI::getExtendedError();
  while (!e.empty() && (e.back() == '\n' || e.back() == ' ' || e.back() == '\t')) e.pop_back();
  while (!e.empty() && (e.front() == '\t' || e.front() == ' ')) e.erase(e.begin());
  return e.empty() ? "no detail" : e;
}

const char* FormatName(int format) {
  switch (format) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM:
      return "1mm";
    case openni::PIXEL_FORMAT_DEPTH_100_UM:
      return "100um";
    case openni::PIXEL_FORMAT_SHIFT_9_2:
      return "shift_9_2";
    case openni::PIXEL_FORMAT_SHIFT_9_3:
      return "shift_9_3";
    default:
      return "non-depth";
  }
}

}  // namespace

double OpenNi2DepthUnitMetres(int pixel_format) {
  switch (pixel_format) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM:
      return 0.001;
    case openni::PIXEL_FORMAT_DEPTH_100_UM:
      return 0.0001;
    default:
      throw std::invalid_argument("OpenNI2 pixel format " + std::to_string(pixel_format) + " (" +
                                  FormatName(pixel_format) + ") is not a metric depth format (1mm or 100um)");
  }
}

double FocalLengthFromFov(int width, double hfov_rad) {
  if (!(width > 0 && std::isfinite(hfov_rad) && hfov_rad > 0 && hfov_rad < M_PI)) {
    throw std::invalid_argument("horizontal field of view " + std::to_string(hfov_rad) +
                                " rad is not in (0, pi)");
  }
  return width / 2.0 / std::tan(hfov_rad / 2.0);
}

struct OpenNi2Device::Lib {
  openni::Device device;
  openni::VideoStream stream;
  bool initialised = false;
  int pixel_format = 0;
  double unit_m = 0.001;
  int width = 0, height = 0;
  float hfov = 0, vfov = 0;
  bool file = false;
  std::string uri;

  ~Lib() {
    if (stream.isValid()) {
      stream.stop();
      stream.destroy();
    }
    if (device.isValid()) device.close();
    if (initialised) openni::OpenNI::shutdown();
  }
};

OpenNi2Device::OpenNi2Device(const OpenNi2Params& params, double min_range_m, double max_range_m)
    : lib_(std::make_unique<Lib>()), params_(params), min_range_m_(min_range_m), max_range_m_(max_range_m) {
  if (openni::OpenNI::initialize() != openni::STATUS_OK) {
    throw NoDeviceError("OpenNI2: initialize failed: " + OniError());
  }
  lib_->initialised = true;
  lib_->file = EndsWith(params.uri, ".oni");
  if (!lib_->file) {
    openni::Array<openni::DeviceInfo> devices;
    openni::OpenNI::enumerateDevices(&devices);
    std::ostringstream found;
    for (int i = 0; i < devices.getSize(); ++i) {
      found << (i ? ", " : "") << devices[i].getVendor() << " " << devices[i].getName() << " ("
            << devices[i].getUri() << ")";
    }
    if (devices.getSize() == 0) {
      throw NoDeviceError(
          "OpenNI2 found no device (drivers in /usr/lib/<arch>/OpenNI2/Drivers: PS1080 for Kinect v1/Xtion, "
          "or the vendor's for Astra; check USB and udev rules), and no .oni file was given");
    }
    if (!params.uri.empty()) {
      bool present = false;
      for (int i = 0; i < devices.getSize(); ++i) present |= params.uri == devices[i].getUri();
      if (!present)
        throw NoDeviceError("OpenNI2: no device with URI '" + params.uri + "'; found " + found.str());
    }
  }
  const char* uri = params.uri.empty() ? openni::ANY_DEVICE : params.uri.c_str();
  if (lib_->device.open(uri) != openni::STATUS_OK) {
    throw NoDeviceError("OpenNI2: cannot open " +
                        (lib_->file ? ".oni file '" + params.uri + "'"
                                    : std::string("device ") + (params.uri.empty() ? "(any)" : params.uri)) +
                        ": " + OniError());
  }
  lib_->uri = lib_->device.getDeviceInfo().getUri();
  if (!lib_->device.hasSensor(openni::SENSOR_DEPTH)) {
    throw std::runtime_error("OpenNI2: " + lib_->uri + " has no depth sensor");
  }
  if (lib_->file) {
    if (openni::PlaybackControl* playback = lib_->device.getPlaybackControl()) {
      playback->setSpeed(params.oni_realtime ? 1.0f : -1.0f);
      playback->setRepeatEnabled(false);
    }
  }
  if (lib_->stream.create(lib_->device, openni::SENSOR_DEPTH) != openni::STATUS_OK) {
    throw std::runtime_error("OpenNI2: cannot create the depth stream of " + lib_->uri + ": " + OniError());
  }
  if (!lib_->file) {
    // Pick the asked-for mode among those the sensor lists.
    const auto& modes = lib_->device.getSensorInfo(openni::SENSOR_DEPTH)->getSupportedVideoModes();
    std::ostringstream offered;
    int chosen = -1;
    for (int i = 0; i < modes.getSize(); ++i) {
      const auto& m = modes[i];
      offered << (i ? ", " : "") << m.getResolutionX() << "x" << m.getResolutionY() << "@" << m.getFps()
              << " " << FormatName(m.getPixelFormat());
      const bool unit_ok = params.pixel_format == "auto"
                               ? (m.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_1_MM ||
                                  m.getPixelFormat() == openni::PIXEL_FORMAT_DEPTH_100_UM)
                               : params.pixel_format == FormatName(m.getPixelFormat());
      if (chosen < 0 && unit_ok && m.getResolutionX() == params.width &&
          m.getResolutionY() == params.height && m.getFps() == params.fps) {
        chosen = i;
      }
    }
    if (chosen < 0) {
      throw std::runtime_error("OpenNI2: " + lib_->uri + " offers no depth mode " +
                               std::to_string(params.width) + "x" + std::to_string(params.height) + "@" +
                               std::to_string(params.fps) + " " + params.pixel_format + "; it offers " +
                               offered.str());
    }
    if (lib_->stream.setVideoMode(modes[chosen]) != openni::STATUS_OK) {
      throw std::runtime_error("OpenNI2: " + lib_->uri + " refused its own depth mode: " + OniError());
    }
  }
  const openni::VideoMode mode = lib_->stream.getVideoMode();
  lib_->pixel_format = mode.getPixelFormat();
  lib_->unit_m = OpenNi2DepthUnitMetres(lib_->pixel_format);
  lib_->width = mode.getResolutionX();
  lib_->height = mode.getResolutionY();
  lib_->hfov = lib_->stream.getHorizontalFieldOfView();
  lib_->vfov = lib_->stream.getVerticalFieldOfView();
  if (lib_->stream.start() != openni::STATUS_OK) {
    throw std::runtime_error("OpenNI2: cannot start the depth stream of " + lib_->uri + ": " + OniError());
  }
}

OpenNi2Device::~OpenNi2Device() = default;

std::string OpenNi2Device::Describe() const {
  std::ostringstream s;
  s << "OpenNI2 " << (lib_->file ? "file " : "device ") << lib_->uri << ", " << lib_->width << "x"
    << lib_->height << " " << FormatName(lib_->pixel_format) << ", HFOV " << lib_->hfov << " rad";
  return s.str();
}

PinholeCamera OpenNi2Device::DeviceIntrinsics() const {
  PinholeCamera c;
  c.width = lib_->width;
  c.height = lib_->height;
  c.fx = FocalLengthFromFov(lib_->width, lib_->hfov);
  c.fy = FocalLengthFromFov(lib_->height, lib_->vfov);
  c.cx = (lib_->width - 1) / 2.0;
  c.cy = (lib_->height - 1) / 2.0;
  c.min_range_m = min_range_m_;
  c.max_range_m = max_range_m_;
  return c;
}

std::optional<DeviceFrame> OpenNi2Device::Next(double timeout_s) {
  openni::VideoStream* streams[] = {&lib_->stream};
  int ready = -1;
  const int timeout_ms = static_cast<int>(std::max(0.0, timeout_s) * 1000.0);
  const openni::Status rc = openni::OpenNI::waitForAnyStream(streams, 1, &ready, timeout_ms);
  // A silent stream (a finished .oni file among them) is the service's
  // watchdog's to judge (frame_timeout_s).
  if (rc == openni::STATUS_TIME_OUT) return std::nullopt;
  if (rc != openni::STATUS_OK)
    throw DeviceLostError("OpenNI2: waiting for a depth frame failed: " + OniError());
  openni::VideoFrameRef ref;
  if (lib_->stream.readFrame(&ref) != openni::STATUS_OK || !ref.isValid()) {
    throw DeviceLostError("OpenNI2: reading a depth frame failed: " + OniError());
  }
  const int w = ref.getWidth(), h = ref.getHeight();
  if (w != lib_->width || h != lib_->height || ref.getDataSize() < w * h * 2 ||
      ref.getStrideInBytes() < w * 2) {
    throw DeviceLostError("OpenNI2: a " + std::to_string(w) + "x" + std::to_string(h) +
                          " frame does not match the stream's mode");
  }
  DeviceFrame frame;
  frame.arrival_utime = NowUtime();
  frame.device_time_us = ref.getTimestamp();
  frame.depth_unit_m = OpenNi2DepthUnitMetres(ref.getVideoMode().getPixelFormat());
  const cv::Mat view(h, w, CV_16UC1, const_cast<void*>(ref.getData()),
                     static_cast<size_t>(ref.getStrideInBytes()));
  frame.depth = view.clone();
  const double lo = min_range_m_ / frame.depth_unit_m, hi = max_range_m_ / frame.depth_unit_m;
  frame.depth.forEach<uint16_t>([&](uint16_t& d, const int*) {
    if (d < lo || d > hi) d = 0;
  });
  return frame;
}

}  // namespace frontel::camera
