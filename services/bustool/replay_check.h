#pragma once
// `frontel-bustool replay-check LOG --frames raw|posed`: the end of a replay
// (config/procman/replay.cfg): did the map get the frames that were played?
//
// Reads the log (a file, not the bus) for what was played: its DEPTH_RAW
// (raw) or DEPTH_FRAME (posed) frames and its OBSERVEs. A log without an
// OBSERVE gets one extraction now (an OBSERVE of 0 frames, as `frontel-tsdf
// fuse` extracts at the end of such a log), acknowledged and applied by the
// map. Then it waits until frontel-tsdf's heartbeat shows nothing pending
// and fails (exit 1), naming each shortfall, unless the tsdf fused frames
// and every map delta it published was confirmed by a map that holds
// surfels. Frames played that did not reach the sensor (raw) or the tsdf,
// or that the tsdf dropped as stale, are warnings: frames at rest lost
// while the tsdf extracts (its socket overflows) change nothing, others do.
// (That every POI_INIT and OBSERVE was answered as in the run is the
// player's exit status, play.h.) Prints the map's version, counts and
// `map_digest`.

#include <string>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"

namespace frontel {

/// frames: "raw" (DEPTH_RAW through frontel-sensor) or "posed" (DEPTH_FRAME
/// straight to frontel-tsdf). Returns the exit status (0 ok, 1 a shortfall).
int RunReplayCheck(const SystemConfig& system, Bus& bus, const std::string& log_file, const std::string& frames,
                   double timeout_s);

}  // namespace frontel
