#include "services/bustool/replay_check.h"

#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <vector>

#include "frontel/bus/lcm_log.h"
#include "frontel/bus/request.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/request_ack_t.hpp"

namespace frontel {
namespace {

constexpr char kSensor[] = "frontel-sensor";
constexpr char kTsdf[] = "frontel-tsdf";
constexpr char kMap[] = "frontel-map";

std::optional<int64_t> Counter(const heartbeat_t& beat, const std::string& name) {
  for (size_t i = 0; i < beat.counter_names.size() && i < beat.counter_values.size(); ++i) {
    if (beat.counter_names[i] == name) return beat.counter_values[i];
  }
  return std::nullopt;
}

struct Played {
  int64_t frames = 0;
  int64_t observes = 0;  // distinct request ids
};

Played ReadLog(const std::string& path, const std::string& frames_channel, const std::string& observe_channel) {
  const int64_t whole_events = CountWholeLogEvents(path);  // as the player plays them
  lcm::LogFile log(path, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + path);
  Played played;
  std::set<int64_t> observes;
  const lcm::LogEvent* e = nullptr;
  for (int64_t i = 0; i < whole_events && (e = log.readNextEvent()) != nullptr; ++i) {
    if (e->channel == frames_channel) ++played.frames;
    if (e->channel == observe_channel) {
      observe_t observe;
      if (observe.decode(e->data, 0, e->datalen) == e->datalen) observes.insert(observe.request_id);
    }
  }
  played.observes = static_cast<int64_t>(observes.size());
  return played;
}

}  // namespace

int RunReplayCheck(const SystemConfig& system, Bus& bus, const std::string& log_file, const std::string& frames,
                   double timeout_s) {
  const ChannelNames& ch = system.channels;
  const bool raw = frames == "raw";
  const Played played = ReadLog(log_file, raw ? ch.depth_raw : ch.depth_frame, ch.observe);
  const double start_s = MonotonicSeconds();
  const int64_t start_utime = NowUtime();
  std::map<std::string, heartbeat_t> latest;  // by process, heard after the start
  std::map<std::string, int> beats;
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& m, const MessageInfo&) {
    if (m.utime < start_utime) return;
    latest[m.process] = m;
    ++beats[m.process];
  });
  std::optional<map_status_t> status;
  std::set<int64_t> applied;
  bus.Subscribe<map_status_t>(ch.map_status, [&](const map_status_t& m, const MessageInfo&) {
    status = m;
    applied.insert(m.applied_delta_ids.begin(), m.applied_delta_ids.end());
  });
  std::vector<std::string> failures, warnings;
  const auto remaining = [&] { return std::max(0.1, timeout_s - (MonotonicSeconds() - start_s)); };

  // Settled: two tsdf beats in a row with nothing pending and the same frame count.
  int64_t last_received = -1;
  int last_beat = 0;
  int steady = 0;
  bus.SpinUntil(
      [&] {
        const auto it = latest.find(kTsdf);
        if (it == latest.end() || beats[kTsdf] == last_beat) return false;
        last_beat = beats[kTsdf];
        const heartbeat_t& t = it->second;
        const bool idle = Counter(t, "frames_pending").value_or(1) == 0 &&
                          Counter(t, "observes_pending").value_or(1) == 0 &&
                          Counter(t, "deltas_unconfirmed").value_or(1) == 0;
        const int64_t received = Counter(t, "frames_received").value_or(-1);
        steady = idle && received == last_received ? steady + 1 : 0;
        last_received = received;
        return steady >= 1 && latest.count(kMap) > 0 && status.has_value() && (!raw || latest.count(kSensor) > 0);
      },
      remaining());

  if (played.observes == 0) {
    // Nothing in the log asked for an extraction: one now that every frame
    // is fused, as offline fusion does; then fresh counters.
    observe_t extract{};
    extract.utime = NowUtime();
    extract.request_id = NewRequestId();
    extract.num_frames = 0;
    RetryPolicy policy;
    policy.timeout_s = 5.0;
    policy.max_attempts = 5;
    const auto ack = Call<request_ack_t>(bus, ch.observe, extract, ch.tsdf_ack, policy);
    if (!ack.reply) {
      failures.push_back("the extraction at the end (an OBSERVE of 0 frames) got no ack from " +
                         std::string(kTsdf));
    } else if (ack.reply->status != request_ack_t::STATUS_OK) {
      failures.push_back("the extraction at the end failed: " + ack.reply->error);
    } else {
      const int64_t id = ack.reply->delta_id;
      if (!bus.SpinUntil([&] { return applied.count(id) > 0; }, remaining())) {
        failures.push_back("the map never listed the final extraction's delta " + std::to_string(id));
      }
    }
    const int tsdf_beat = beats[kTsdf], map_beat = beats[kMap];
    bus.SpinUntil([&] { return beats[kTsdf] > tsdf_beat && beats[kMap] > map_beat; }, remaining());
  }

  const auto need = [&](const char* process) -> const heartbeat_t* {
    const auto it = latest.find(process);
    if (it == latest.end()) {
      failures.push_back(std::string("no heartbeat from ") + process + " within " + std::to_string(timeout_s) +
                         " s");
      return nullptr;
    }
    return &it->second;
  };
  const auto value = [](const heartbeat_t* beat, const char* name) {
    return beat ? Counter(*beat, name).value_or(-1) : -1;
  };
  const heartbeat_t* sensor = raw ? need(kSensor) : nullptr;
  const heartbeat_t* tsdf = need(kTsdf);
  const heartbeat_t* map = need(kMap);
  int64_t to_tsdf = played.frames;
  if (raw && sensor) {
    const int64_t received = value(sensor, "frames_received");
    if (received != played.frames) {
      warnings.push_back(std::string(kSensor) + " received " + std::to_string(received) + " of the log's " +
                         std::to_string(played.frames) + " " + ch.depth_raw + " frames (lost on the bus)");
    }
    to_tsdf = value(sensor, "frames_published");
    std::printf("replay-check: %s posed %lld of %lld frames (%lld without joint states, %lld moving too fast)\n",
                kSensor, static_cast<long long>(to_tsdf), static_cast<long long>(received),
                static_cast<long long>(value(sensor, "frames_dropped_no_pose")),
                static_cast<long long>(value(sensor, "frames_dropped_moving")));
  }
  if (tsdf) {
    const int64_t received = value(tsdf, "frames_received");
    if (received != to_tsdf) {
      warnings.push_back(std::string(kTsdf) + " received " + std::to_string(received) + " of the " +
                         std::to_string(to_tsdf) + " " + ch.depth_frame + " frames " +
                         (raw ? std::string(kSensor) + " published" : "in the log") +
                         " (lost on the bus, e.g. while it extracted)");
    }
    if (value(tsdf, "frames_dropped_stale") != 0) {
      warnings.push_back(std::string(kTsdf) + " dropped " + std::to_string(value(tsdf, "frames_dropped_stale")) +
                         " frames as stale (fusion fell behind)");
    }
    if (value(tsdf, "frames_fused") <= 0) {
      failures.push_back(std::string(kTsdf) + " fused no frame" +
                         (value(tsdf, "frames_idle_skipped") > 0
                              ? " (every one was at rest with no OBSERVE waiting: a log without OBSERVE replays "
                                "with services.frontel-tsdf.fuse_idle_frames true, or fuse it offline, "
                                "frontel-tsdf fuse LOG)"
                              : ""));
    }
    if (value(tsdf, "deltas_published") <= 0) failures.push_back(std::string(kTsdf) + " published no map delta");
    if (value(tsdf, "deltas_unconfirmed") != 0 || value(tsdf, "deltas_abandoned") > 0) {
      failures.push_back(std::string(kTsdf) + ": " + std::to_string(value(tsdf, "deltas_unconfirmed")) +
                         " map deltas unconfirmed, " + std::to_string(value(tsdf, "deltas_abandoned")) +
                         " abandoned");
    }
    std::printf("replay-check: %s received %lld frames, fused %lld (%lld at rest skipped), %lld stale; "
                "%lld map deltas\n",
                kTsdf, static_cast<long long>(received), static_cast<long long>(value(tsdf, "frames_fused")),
                static_cast<long long>(value(tsdf, "frames_idle_skipped")),
                static_cast<long long>(value(tsdf, "frames_dropped_stale")),
                static_cast<long long>(value(tsdf, "deltas_published")));
  }
  if (map) {
    if (!status || status->num_surfels <= 0) failures.push_back(std::string(kMap) + " holds no surfels");
    std::printf("replay-check: %s version %lld, %lld surfels, %lld frontels, map_digest %lld\n", kMap,
                static_cast<long long>(value(map, "map_version")),
                static_cast<long long>(status ? status->num_surfels : -1),
                static_cast<long long>(status ? status->num_frontels : -1),
                static_cast<long long>(value(map, "map_digest")));
  }
  std::printf("replay-check: the log played %lld %s frames and %lld OBSERVEs\n",
              static_cast<long long>(played.frames), (raw ? ch.depth_raw : ch.depth_frame).c_str(),
              static_cast<long long>(played.observes));
  for (const std::string& w : warnings) {
    std::printf("replay-check: WARNING: %s: the map may differ from the run's; replay slower "
                "(FRONTEL_REPLAY_SPEED) for every frame\n", w.c_str());
  }
  for (const std::string& f : failures) std::printf("replay-check: FAILED: %s\n", f.c_str());
  std::printf("replay-check: %s\n", !failures.empty() ? "the replay did not reproduce the log"
                                     : warnings.empty() ? "ok: every frame played was fused or skipped as the run's tsdf would"
                                                        : "ok, with frames lost (above)");
  std::fflush(stdout);
  return failures.empty() ? 0 : 1;
}

}  // namespace frontel
