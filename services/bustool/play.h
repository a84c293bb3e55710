#pragma once
// `frontel-bustool play LOG --channels REGEX [--speed S]`: the player of
// config/procman/replay.cfg. Publishes the log's events on the channels
// REGEX matches (whole names), at the log's pace times S, like
// lcm-logplayer, with one difference: a POI_INIT or OBSERVE is held until
// frontel-tsdf has acknowledged every earlier one (the clock waits with
// it), as the executive waited in the run. Faster than the tsdf, a replay
// would otherwise hand it a POI_INIT, or an OBSERVE that re-centres the
// volume, before the previous OBSERVE's frames are fused: another map. An
// ack that does not come within the timeout is reported and the player
// goes on. Exit 1 when an ack never came, or when the replay answered a
// request FAILED or REJECTED that the run (the log's TSDF_ACK) answered OK
// (an OBSERVE that timed out short of frames: frames lost, play slower).

#include <string>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"

namespace frontel {

/// speed > 0: the log's pace times speed; returns the exit status (1 when an ack never came).
int RunPlay(const SystemConfig& system, Bus& bus, const std::string& log_file, const std::string& channels,
            double speed, double ack_timeout_s);

}  // namespace frontel
