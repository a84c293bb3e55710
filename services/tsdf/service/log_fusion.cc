#include "services/tsdf/service/log_fusion.h"

#include <lcm/lcm-cpp.hpp>

#include <deque>
#include <fstream>
#include <limits>
#include <stdexcept>

#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/lcm_log.h"
#include "frontel/bus/map_codec.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/log.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/posing/joint_state_buffer.h"
#include "services/tsdf/service/tsdf_service.h"

namespace frontel::tsdf {
namespace {

// The request id of the extraction at the end (no live request uses it:
// ids are random 63-bit numbers).
constexpr int64_t kFinalExtractionId = 1;

struct Pending {
  depth_image_t image;
  double arrived_s;
};

/// Counts the events of each channel among the first `events` (a first pass, to pick the frames).
std::map<std::string, int64_t> CountChannels(const std::string& path, int64_t events) {
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + path);
  std::map<std::string, int64_t> counts;
  const lcm::LogEvent* e = nullptr;
  for (int64_t i = 0; i < events && (e = log.readNextEvent()) != nullptr; ++i) ++counts[e->channel];
  return counts;
}

}  // namespace

bool IsLcmLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char sync[4] = {0, 0, 0, 0};
  if (!in.read(reinterpret_cast<char*>(sync), 4)) return false;
  return sync[0] == 0xED && sync[1] == 0xA1 && sync[2] == 0xDA && sync[3] == 0x01;
}

LogFusionResult FuseLog(const std::string& path, const LogFusionOptions& options) {
  const ChannelNames& ch = options.channels;
  // LCM's reader allocates what each header claims: only whole events are read.
  std::string framing;
  const int64_t whole_events = CountWholeLogEvents(path, &framing);
  if (!framing.empty()) FRONTEL_LOG(Warn) << framing << "; reading the " << whole_events << " events before it";
  const std::map<std::string, int64_t> counts = CountChannels(path, whole_events);
  const auto count = [&](const std::string& channel) {
    const auto it = counts.find(channel);
    return it == counts.end() ? int64_t{0} : it->second;
  };
  LogFusionOptions::Source source = options.source;
  if (source == LogFusionOptions::Source::kAuto) {
    source = count(ch.depth_frame) > 0 ? LogFusionOptions::Source::kPosed : LogFusionOptions::Source::kRaw;
  }
  const bool raw = source == LogFusionOptions::Source::kRaw;
  LogFusionResult result;
  result.log_problem = framing;
  result.frames_channel = raw ? ch.depth_raw : ch.depth_frame;
  result.frames_in_log = count(result.frames_channel);
  if (result.frames_in_log == 0) {
    throw std::invalid_argument(path + ": no " + result.frames_channel + " messages in the log" +
                                (raw && count(ch.depth_frame) > 0 ? " (it has " + ch.depth_frame + ")" : "") +
                                (!raw && count(ch.depth_raw) > 0 ? " (it has " + ch.depth_raw + ")" : ""));
  }
  if (raw && !options.robot) throw std::invalid_argument("fusing DEPTH_RAW needs the robot model");
  if (raw && count(ch.joint_state) == 0) {
    throw std::invalid_argument(path + ": " + ch.depth_raw + " but no " + ch.joint_state +
                                " to pose the frames with");
  }

  // The tsdf's own service on an in-process bus: nothing reaches a network.
  Bus bus("memq://");
  Heartbeat heartbeat(bus, ch.heartbeat, "frontel-tsdf fuse", 1.0);
  TsdfParams params = options.tsdf;
  params.checkpoint.dir.clear();
  params.delta_max_resends = 0;  // the store below applies every delta at once
  // No OBSERVE to wait for: every frame counts, as every frame of a dataset folder does.
  if (count(ch.observe) == 0 && !params.fuse_idle_frames) {
    params.fuse_idle_frames = true;
    result.idle_frames_fused = true;
  }
  params.delta_block_size_m = options.block_size_m;
  TsdfService service(bus, ch, params, heartbeat);
  double now_s = 0;  // the log's clock
  service.set_clock([&now_s] { return now_s; });
  result.map = std::make_unique<map::MapStore>(options.block_size_m);
  // The service publishes a delta's chunks in order, one delta at a time.
  std::vector<map_delta_t> chunks;
  bus.Subscribe<map_delta_t>(ch.map_delta, [&](const map_delta_t& chunk, const MessageInfo&) {
    if (!chunks.empty() && chunks.front().delta_id != chunk.delta_id) chunks.clear();
    chunks.push_back(chunk);
    if (static_cast<int32_t>(chunks.size()) < chunk.num_chunks) return;
    result.map->Apply(map::DecodeDelta(chunks));
    chunks.clear();
    ++result.deltas;
  });
  bus.Subscribe<request_ack_t>(ch.tsdf_ack, [&](const request_ack_t& ack, const MessageInfo&) {
    if (ack.request_id == kFinalExtractionId) return;
    if (ack.status == request_ack_t::STATUS_OK) ++result.acks_ok;
    if (ack.status == request_ack_t::STATUS_FAILED) ++result.acks_failed;
    if (ack.status == request_ack_t::STATUS_REJECTED) ++result.acks_rejected;
  });
  // Delivers what is queued, then fuses until nothing is left to do.
  const auto settle = [&] {
    do {
      while (bus.SpinOnce(0.0)) {
      }
    } while (service.Pump());
    while (bus.SpinOnce(0.0)) {
    }
  };
  const auto to_tsdf = [&](const std::string& channel, const void* data, size_t size) {
    bus.PublishRaw(channel, data, size);
    settle();
  };

  // frontel-sensor's posing (SensorService): frames wait for their joint
  // states by arrival, here the log's time.
  std::unique_ptr<sensor::JointStateBuffer> joints;
  std::unique_ptr<sensor::FramePoser> poser;
  sensor::BaseStateBuffer base(options.sensor.joint_state_history_s);  // BASE_STATE of a mobile base
  if (raw) {
    joints = std::make_unique<sensor::JointStateBuffer>(options.robot->joint_names(),
                                                        options.sensor.joint_state_history_s);
    poser = std::make_unique<sensor::FramePoser>(*options.robot, options.X_FC, options.sensor);
  }
  std::deque<Pending> pending;
  int64_t now_utime = 0;
  const auto frames_done = [&] { return options.max_frames >= 0 && result.frames_to_tsdf >= options.max_frames; };
  const auto drain = [&](bool end_of_log) {
    while (!pending.empty() && !frames_done()) {
      const double waited = end_of_log ? std::numeric_limits<double>::infinity() : now_s - pending.front().arrived_s;
      const sensor::PoseResult pose = poser->Pose(pending.front().image.sensor_utime, *joints, base, waited, now_utime);
      if (!pose.pose && pose.dropped.empty()) return;  // its joint state may still come
      const Pending next = std::move(pending.front());
      pending.pop_front();
      if (!pose.pose) {
        (pose.dropped.rfind("arm moving", 0) == 0 ? result.raw_dropped_moving : result.raw_dropped_no_pose)++;
        continue;
      }
      depth_frame_t frame{};
      frame.utime = now_utime;
      frame.frame_id = pose.pose->frame_id;
      frame.X_WC = PoseToLcm(pose.pose->X_WC);
      frame.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
      frame.arm_at_rest = pose.pose->arm_at_rest;
      frame.image = next.image;
      if (poser->filters()) {
        try {
          const cv::Mat depth = poser->Filter(DecodeDepth(next.image), next.image.depth_unit_m);
          frame.image = EncodeDepth(depth, CameraFromLcm(next.image.intrinsics), next.image.encoding,
                                    next.image.depth_unit_m);
        } catch (const std::invalid_argument& e) {
          ++result.messages_bad;
          FRONTEL_LOG(Warn) << ch.depth_raw << " " << next.image.sequence << ": " << e.what();
          continue;
        }
        frame.image.utime = next.image.utime;
        frame.image.sensor_utime = next.image.sensor_utime;
        frame.image.camera_id = next.image.camera_id;
        frame.image.sequence = next.image.sequence;
      }
      std::vector<uint8_t> bytes(static_cast<size_t>(frame.getEncodedSize()));
      frame.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
      ++result.frames_to_tsdf;
      to_tsdf(ch.depth_frame, bytes.data(), bytes.size());
    }
  };

  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + path);
  for (const lcm::LogEvent* e = nullptr;
       result.events < whole_events && !frames_done() && (e = log.readNextEvent()) != nullptr;) {
    ++result.events;
    now_utime = e->timestamp;
    now_s = static_cast<double>(e->timestamp) * 1e-6;
    const auto* data = static_cast<const uint8_t*>(e->data);
    const size_t size = static_cast<size_t>(e->datalen);
    if (e->channel == ch.poi_init || e->channel == ch.observe) {
      ++(e->channel == ch.poi_init ? result.poi_inits : result.observes);
      to_tsdf(e->channel, data, size);
    } else if (!raw && e->channel == ch.depth_frame) {
      ++result.frames_to_tsdf;
      to_tsdf(e->channel, data, size);
    } else if (raw && e->channel == ch.joint_state) {
      joint_state_t msg;
      if (!bus.Decode(data, size, e->channel, msg)) continue;
      try {
        joints->Add(JointStatesFromLcm(msg));
      } catch (const std::invalid_argument& error) {
        bus.CountBad(e->channel + ": " + error.what());
        continue;
      }
      drain(false);
    } else if (raw && e->channel == ch.base_state) {
      base_state_t msg;
      if (!bus.Decode(data, size, e->channel, msg)) continue;
      try {
        base.Add(msg.utime, msg.since_utime, PoseFromLcm(msg.X_WB));
      } catch (const std::invalid_argument& error) {
        bus.CountBad(e->channel + ": " + error.what());
        continue;
      }
      drain(false);
    } else if (raw && e->channel == ch.depth_raw) {
      Pending frame{{}, now_s};
      if (!bus.Decode(data, size, e->channel, frame.image)) continue;
      try {
        ValidateDepthImage(frame.image);
      } catch (const std::invalid_argument& error) {
        bus.CountBad(e->channel + ": " + error.what());
        continue;
      }
      pending.push_back(std::move(frame));
      while (static_cast<int>(pending.size()) > options.sensor.max_pending_frames) {
        pending.pop_front();
        ++result.raw_dropped_overflow;
      }
      drain(false);
    } else if (raw) {
      drain(false);  // the sensor's drain timer: frames whose joint state never came go
    }
    settle();  // an OBSERVE short of frames times out on the log's clock
  }
  if (raw) drain(true);
  // A log without OBSERVEs is extracted once at the end, like a dataset.
  if (options.extract_at_end || result.observes == 0) {
    observe_t final{};
    final.utime = now_utime;
    final.request_id = kFinalExtractionId;
    final.num_frames = 0;
    std::vector<uint8_t> bytes(static_cast<size_t>(final.getEncodedSize()));
    final.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    to_tsdf(ch.observe, bytes.data(), bytes.size());
    result.extracted_at_end = true;
  }
  result.frames_fused = service.frames_fused();
  result.frames_idle_skipped = service.frames_idle_skipped();
  result.frames_bad = service.frames_bad();
  result.messages_bad += bus.counters().bad;
  result.surfels = service.fusion().store().Surfels();
  result.frontels = service.fusion().store().Frontels();
  result.voxel_m = service.fusion().volume().voxel_m();
  return result;
}

}  // namespace frontel::tsdf
