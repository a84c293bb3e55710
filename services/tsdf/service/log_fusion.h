#pragma once
// Offline fusion of an LCM log (`frontel-tsdf fuse RUN.lcmlog`): the log's
// depth frames, POI_INITs and OBSERVEs, every one in log order, through the
// tsdf's own service (TsdfService on an in-process memq:// bus: nothing goes
// on a network), and its MAP_DELTAs applied to a map store as frontel-map
// applies them. So the map comes out as the live tsdf and map server would
// have made it from the same frames, deterministically:
//
//  - frames come from DEPTH_FRAME (posed, what the live tsdf got) or from
//    DEPTH_RAW + JOINT_STATE, posed here with frontel-sensor's own code
//    (FramePoser, JointStateBuffer) exactly as the live sensor poses them,
//    waiting for a frame's later joint state in log time;
//  - each event is handled before the next one is read and every frame is
//    fused before the next event (no frame is dropped as stale: fusion is
//    never behind here), and an OBSERVE's timeout runs on the log's clock;
//  - a log without OBSERVE (a sensor recording) is fused like a dataset
//    folder: frames at rest count whatever fuse_idle_frames says, and one
//    extraction at the end (an OBSERVE of 0 frames, no re-centring).
//
// The live tsdf differs where timing decides: it drops frames it cannot
// fuse in time (max_pending_frames) and, with fuse_idle_frames false, skips
// frames at rest that arrive before the OBSERVE waiting for them; here a
// frame at rest is skipped exactly when the log has it before that OBSERVE.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "frontel/common/system_config.h"
#include "frontel/map_model/map_store.h"
#include "frontel/robot/robot_model.h"
#include "frontel/posing/frame_poser.h"
#include "frontel/tsdf/extraction.h"
#include "frontel/tsdf/tsdf_params.h"

namespace frontel::tsdf {

struct LogFusionOptions {
  /// Which frames to fuse: kAuto takes DEPTH_FRAME when the log has any,
  /// else DEPTH_RAW (a log with both would otherwise fuse each frame twice).
  enum class Source { kAuto, kPosed, kRaw };
  Source source = Source::kAuto;
  TsdfParams tsdf;  ///< checkpoints are off whatever checkpoint.dir says
  double block_size_m = 0.25;  ///< the map's blocks (as services.frontel-map.block_size_m: the digest depends on it)
  ChannelNames channels;
  /// Raw frames: the sensor's params, the arm and its hand-eye transform X_FC.
  sensor::SensorParams sensor;
  std::shared_ptr<const robot::RobotModel> robot;  ///< needed for DEPTH_RAW only
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();
  /// Stop after this many frames went to the tsdf (-1: all).
  int64_t max_frames = -1;
  /// Extract once more after the last event even when the log has OBSERVEs.
  bool extract_at_end = false;
};

struct LogFusionResult {
  std::string frames_channel;  ///< the channel the frames came from
  int64_t events = 0;          ///< events read from the log
  int64_t frames_in_log = 0;   ///< on frames_channel
  int64_t frames_to_tsdf = 0;  ///< posed frames handed to the tsdf
  int64_t frames_fused = 0, frames_idle_skipped = 0, frames_bad = 0;
  int64_t raw_dropped_no_pose = 0, raw_dropped_moving = 0, raw_dropped_overflow = 0;
  int64_t poi_inits = 0, observes = 0;  ///< requests in the log (retries included)
  int64_t acks_ok = 0, acks_failed = 0, acks_rejected = 0;  ///< the tsdf's answers
  int64_t deltas = 0;    ///< MAP_DELTAs applied to `map`
  int64_t messages_bad = 0;  ///< events or frames refused (bad bytes, bad frames), counted and skipped
  bool extracted_at_end = false;
  std::string log_problem;  ///< what ended the log early (a truncated or lying event), "" if none
  bool idle_frames_fused = false;  ///< no OBSERVE in the log: fuse_idle_frames was turned on
  std::unique_ptr<map::MapStore> map;  ///< what frontel-map would hold
  std::vector<map::Element> surfels, frontels;  ///< the tsdf's Σ/Φ at the end
  double voxel_m = 0;
};

/// Fuses the log at `path`, up to its first event that is not whole
/// (CountWholeLogEvents: truncated, or a header that claims more than the
/// file holds; named in log_problem). Throws std::runtime_error when the log
/// cannot be read, std::invalid_argument for options that cannot work (DEPTH_RAW
/// without a robot, no frames on the chosen channel).
LogFusionResult FuseLog(const std::string& path, const LogFusionOptions& options);

/// Whether `path` is an LCM log (its first event's sync word), not a folder.
bool IsLcmLog(const std::string& path);

}  // namespace frontel::tsdf
