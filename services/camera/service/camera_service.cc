#include "services/camera/service/camera_service.h"

#include <cmath>

#include "frontel/bus/depth_image.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/depth_image_t.hpp"

namespace frontel::camera {

CameraService::CameraService(Bus& bus, const ChannelNames& channels, const CameraParams& params,
                             Heartbeat& heartbeat, Opener open)
    : bus_(bus),
      channels_(channels),
      params_(params),
      heartbeat_(heartbeat),
      open_(std::move(open)),
      clock_(params.clock) {
  params_.Validate();
  counters_registration_ = heartbeat_.AddCounters([this](const Heartbeat::CounterSink& put) {
    put("frames", frames_);
    put("frames_skipped", skipped_);
    put("bad_frames", bad_frames_);
    put("device_opens", opens_);
    put("device_lost", lost_);
    put("reconnects", reconnects_);
    put("open_failures", open_failures_);
    put("clock_offset_us", static_cast<int64_t>(std::llround(clock_.offset_us())));
    put("clock_drift_ppb", static_cast<int64_t>(std::llround(clock_.drift_ppm() * 1000.0)));
    put("clock_resets", clock_.resets());
    put("clock_samples", clock_.samples());
  });
}

void CameraService::TryOpen(double now_s) {
  if (now_s < next_open_s_) return;
  next_open_s_ = now_s + params_.reconnect_period_s;
  try {
    device_ = open_();
    camera_ = PublishedIntrinsics(params_, device_->DeviceIntrinsics());
  } catch (const std::exception& e) {
    device_.reset();
    ++open_failures_;
    const std::string why = std::string("cannot open the depth camera: ") + e.what();
    // Logged and put in last_error once per distinct reason, not every
    // reconnect_period_s; open_failures counts every attempt.
    if (why != last_open_error_) bus_.CountHandlerError(why);
    last_open_error_ = why;
    heartbeat_.SetState(heartbeat_t::STATE_DEGRADED);
    return;
  }
  last_open_error_.clear();
  ++opens_;
  if (ever_opened_) ++reconnects_;
  ever_opened_ = true;
  last_frame_s_ = now_s;
  FRONTEL_LOG(Info) << "opened " << device_->Describe() << "; publishing " << camera_.width << "x"
                    << camera_.height << " fx " << camera_.fx << " fy " << camera_.fy << " cx " << camera_.cx
                    << " cy " << camera_.cy << " as '" << params_.camera_id << "' on " << channels_.depth_raw;
}

void CameraService::Lose(const std::string& why, double now_s) {
  ++lost_;
  device_.reset();
  next_open_s_ = now_s + params_.reconnect_period_s;
  bus_.CountHandlerError(why);
  heartbeat_.SetState(heartbeat_t::STATE_DEGRADED);
}

void CameraService::Step(double wait_s) {
  double now_s = MonotonicSeconds();
  if (!device_) {
    TryOpen(now_s);
    if (!device_) return;
  }
  std::optional<DeviceFrame> frame;
  try {
    frame = device_->Next(wait_s);
  } catch (const std::exception& e) {
    Lose(e.what(), MonotonicSeconds());
    return;
  }
  now_s = MonotonicSeconds();
  if (!frame) {
    if (now_s - last_frame_s_ > params_.frame_timeout_s) {
      Lose("no depth frame for " + std::to_string(params_.frame_timeout_s) + " s from " + device_->Describe(),
           now_s);
    }
    return;
  }
  last_frame_s_ = now_s;
  const int64_t exposure = clock_.Map(frame->device_time_us, frame->arrival_utime);
  if (params_.max_rate_hz > 0 && now_s - last_published_s_ < 1.0 / params_.max_rate_hz - 1e-3) {
    ++skipped_;
    return;
  }
  try {
    depth_image_t image = EncodeDepth(
        frame->depth, camera_,
        params_.encoding == "png" ? depth_image_t::ENCODING_PNG16 : depth_image_t::ENCODING_RAW_U16,
        static_cast<float>(frame->depth_unit_m));
    image.utime = NowUtime();
    image.sensor_utime = exposure;
    image.camera_id = params_.camera_id;
    image.sequence = ++frames_;
    bus_.Publish(channels_.depth_raw, image);
    last_published_s_ = now_s;
  } catch (const std::exception& e) {
    ++bad_frames_;
    bus_.CountHandlerError(std::string("frame not published: ") + e.what());
    return;
  }
  if (heartbeat_.state() != heartbeat_t::STATE_READY) heartbeat_.SetState(heartbeat_t::STATE_READY);
}

}  // namespace frontel::camera
