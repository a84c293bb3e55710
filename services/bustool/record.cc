#include "services/bustool/record.h"

#include <lcm/lcm-cpp.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <deque>
#include <cstdio>
#include <cstring>
#include <set>
#include <stdexcept>
#include <vector>

#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/request_ack_t.hpp"

namespace frontel {
int RunRecord(const SystemConfig& system, const std::string& log_file, const std::string& depth) {
  const ChannelNames& ch = system.channels;
  const std::string url = system.EffectiveLcmUrl();
  if (depth == "all") {
    // lcm-logger writes from its own thread: the 30 Hz depth streams need it.
    // The replicas' sync is left out: MAP_DELTA rebuilds every replica.
    FRONTEL_LOG(Info) << "recording every channel but " << ch.map_sync_reply << " and " << ch.map_digest
                      << " with lcm-logger to " << log_file;
    const std::string url_arg = "--lcm-url=" + url;
    const std::string left_out = "--channel=" + ch.map_sync_reply + "|" + ch.map_digest;
    std::vector<const char*> args = {"lcm-logger", "--quiet", "--force", "--invert-channels", left_out.c_str(),
                                     url_arg.c_str(), log_file.c_str(), nullptr};
    execvp(args[0], const_cast<char* const*>(args.data()));
    throw std::runtime_error(std::string("cannot run lcm-logger: ") + std::strerror(errno));
  }
  if (depth != "observes") throw std::invalid_argument("--depth must be observes or all (got '" + depth + "')");

  lcm::LogFile log(log_file, "w");
  if (!log.good()) throw std::runtime_error("cannot write the log " + log_file);
  Bus bus(url);
  // The replicas' sync (MAP_DELTA stays: every replica state, and the map's,
  // can be rebuilt from it).
  const std::set<std::string> left_out = {ch.depth_raw, ch.map_sync_reply, ch.map_digest};
  struct Open {
    int64_t request_id, after_utime;
    int32_t wanted, kept;
  };
  std::deque<Open> open;  // OBSERVEs not yet acknowledged, in the tsdf's order
  int64_t events = 0, frames_kept = 0, frames_left_out = 0, others_left_out = 0;
  bus.SubscribeRaw(".*", [&](const uint8_t* data, size_t size, const MessageInfo& info) {
    if (left_out.count(info.channel)) {
      ++(info.channel == ch.depth_raw ? frames_left_out : others_left_out);
      return;
    }
    if (info.channel == ch.depth_frame) {
      // The frames an OBSERVE counts (at rest, exposed after its after_utime),
      // as many as it wants, for the first OBSERVE still short of them: a
      // replay then fuses exactly these (a spare one would be fused after
      // the extraction, which the live tsdf may or may not have done).
      depth_frame_t frame;
      Open* wanting = nullptr;
      if (!open.empty() && bus.Decode(data, size, info.channel, frame) && frame.arm_at_rest) {
        for (Open& o : open) {
          if (frame.image.sensor_utime > o.after_utime && o.kept < o.wanted) {
            wanting = &o;
            break;
          }
        }
      }
      if (!wanting) {
        ++frames_left_out;
        return;
      }
      ++wanting->kept;
      ++frames_kept;
    } else if (info.channel == ch.observe) {
      observe_t observe;
      if (bus.Decode(data, size, info.channel, observe) &&
          std::none_of(open.begin(), open.end(), [&](const Open& o) { return o.request_id == observe.request_id; })) {
        open.push_back({observe.request_id, observe.after_utime, observe.num_frames, 0});
      }
    } else if (info.channel == ch.tsdf_ack) {
      request_ack_t ack;
      if (bus.Decode(data, size, info.channel, ack) && ack.request_type == request_ack_t::REQUEST_OBSERVE) {
        open.erase(std::remove_if(open.begin(), open.end(),
                                  [&](const Open& o) { return o.request_id == ack.request_id; }),
                   open.end());
      }
    }
    lcm::LogEvent event{};
    event.timestamp = info.recv_utime;
    event.channel = info.channel;
    event.datalen = static_cast<int32_t>(size);
    event.data = const_cast<uint8_t*>(data);
    if (log.writeEvent(&event) != 0) throw std::runtime_error("cannot write to " + log_file);
    ++events;
  });
  // As lcm-logger does: on disk within a fraction of a second.
  bus.AddTimer(0.25, [&] { std::fflush(log.getFilePtr()); });
  FRONTEL_LOG(Info) << "recording to " << log_file << ": every channel but " << ch.depth_raw << ", "
                    << ch.map_sync_reply << " and " << ch.map_digest << ", and only the " << ch.depth_frame
                    << "s each " << ch.observe << " counts";
  while (!StopRequested()) bus.SpinOnce(0.1);
  std::fflush(log.getFilePtr());
  FRONTEL_LOG(Info) << "recorded " << events << " events to " << log_file << " (" << frames_kept
                    << " depth frames of OBSERVEs kept, " << frames_left_out << " other depth frames and "
                    << others_left_out << " sync messages left out)";
  return 0;
}

}  // namespace frontel
