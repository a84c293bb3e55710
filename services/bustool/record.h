#pragma once
// `frontel-bustool record LOG [--depth observes|all]`: what the demo records
// (config/procman/nbv.cfg), an LCM log as lcm-logger writes it.
//
// observes (the default): the task and its commands, JOINT_STATE, the
// status channels, and of the depth images only the DEPTH_FRAMEs each
// OBSERVE counts (at rest, exposed after its after_utime, the first
// num_frames of them): the posed frames each view was fused from (the live
// tsdf, behind at 512^3, may have dropped one of them as stale and counted
// a later one), what a replay (replay.cfg, script
// replay-posed), `frontel-tsdf fuse LOG` and `frontel-eval offline` need.
// Left out: DEPTH_RAW, the other DEPTH_FRAMEs (the 30 Hz streams, about 18
// MB/s each at 640x480; the frames taken while the arm moves too, so a
// replay of this log fuses the OBSERVEs' frames only), MAP_SYNC_REPLY and
// MAP_DIGEST (the replicas' sync). MAP_DELTA stays: the deltas carry only
// what changed, and the map and every replica can be rebuilt from them.
//
// all: every channel but MAP_SYNC_REPLY and MAP_DIGEST (DEPTH_RAW and
// JOINT_STATE too, so the sensor can pose the frames again): lcm-logger
// itself (exec'd, --invert-channels), which writes from its own thread.

#include <string>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"

namespace frontel {

/// depth: "observes" or "all". Runs until a stop signal; returns the exit status.
int RunRecord(const SystemConfig& system, const std::string& log_file, const std::string& depth);

}  // namespace frontel
