#include "services/bustool/play.h"

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <map>
#include <optional>
#include <regex>
#include <set>
#include <stdexcept>

#include "frontel/bus/lcm_log.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/time.h"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"

namespace frontel {

int RunPlay(const SystemConfig& system, Bus& bus, const std::string& log_file, const std::string& channels,
            double speed, double ack_timeout_s) {
  if (!(speed > 0)) throw std::invalid_argument("--speed must be > 0");
  std::regex pattern;
  try {
    pattern = std::regex(channels);
  } catch (const std::regex_error& e) {
    throw std::invalid_argument("--channels '" + channels + "' is not a regular expression: " + e.what());
  }
  const ChannelNames& ch = system.channels;
  std::string framing;
  const int64_t whole_events = CountWholeLogEvents(log_file, &framing);
  if (!framing.empty()) FRONTEL_LOG(Warn) << framing << "; playing the " << whole_events << " events before it";
  lcm::LogFile log(log_file, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + log_file);
  std::set<int64_t> unacked;
  std::map<int64_t, request_ack_t> replayed;  // the replay's answer per request
  bus.Subscribe<request_ack_t>(ch.tsdf_ack, [&](const request_ack_t& ack, const MessageInfo&) {
    if (unacked.erase(ack.request_id) > 0) replayed[ack.request_id] = ack;
  });
  std::map<int64_t, int8_t> live;  // the run's answers, as the log has them
  int64_t played = 0, requests = 0, acks_missing = 0;
  double held_s = 0;
  double start_s = 0;
  int64_t first_utime = -1;
  int64_t read = 0;
  for (const lcm::LogEvent* e = nullptr; read < whole_events && !StopRequested() && (e = log.readNextEvent()) != nullptr;
       ++read) {
    if (e->channel == ch.tsdf_ack) {
      request_ack_t ack;
      if (bus.Decode(static_cast<const uint8_t*>(e->data), static_cast<size_t>(e->datalen), e->channel, ack) &&
          !live.count(ack.request_id)) {
        live[ack.request_id] = ack.status;
      }
    }
    if (!std::regex_match(e->channel, pattern)) continue;
    if (first_utime < 0) {
      first_utime = e->timestamp;
      start_s = MonotonicSeconds();
    }
    const auto* data = static_cast<const uint8_t*>(e->data);
    const size_t size = static_cast<size_t>(e->datalen);
    std::optional<int64_t> request_id;
    if (e->channel == ch.observe) {
      observe_t m;
      if (bus.Decode(data, size, e->channel, m)) request_id = m.request_id;
    } else if (e->channel == ch.poi_init) {
      poi_init_t m;
      if (bus.Decode(data, size, e->channel, m)) request_id = m.request_id;
    }
    if (request_id) {
      // As the executive did: the next request only after the tsdf answered the last.
      const double wait_start = MonotonicSeconds();
      if (!bus.SpinUntil([&] { return unacked.empty() || StopRequested(); }, ack_timeout_s)) {
        FRONTEL_LOG(Warn) << unacked.size() << " request(s) got no " << ch.tsdf_ack << " within " << ack_timeout_s
                          << " s; playing on";
        acks_missing += static_cast<int64_t>(unacked.size());
        unacked.clear();
      }
      held_s += MonotonicSeconds() - wait_start;
    }
    const double due = start_s + held_s + static_cast<double>(e->timestamp - first_utime) * 1e-6 / speed;
    while (!StopRequested()) {
      const double left = due - MonotonicSeconds();
      if (left <= 0) break;
      bus.SpinOnce(left);
    }
    bus.PublishRaw(e->channel, data, size);
    ++played;
    if (request_id) {
      unacked.insert(*request_id);
      ++requests;
    }
    while (bus.SpinOnce(0.0)) {
    }
  }
  // The last request's answer, so the check that follows sees its delta.
  if (!bus.SpinUntil([&] { return unacked.empty() || StopRequested(); }, ack_timeout_s)) {
    acks_missing += static_cast<int64_t>(unacked.size());
  }
  // A request the run's tsdf answered OK must be answered OK again.
  int64_t worse = 0;
  for (const auto& [id, ack] : replayed) {
    if (ack.status == request_ack_t::STATUS_OK) continue;
    const auto it = live.find(id);
    const bool live_ok = it == live.end() || it->second == request_ack_t::STATUS_OK;
    std::printf("play: request %lld answered %s in the replay (%s in the run): %s\n", static_cast<long long>(id),
                ack.status == request_ack_t::STATUS_FAILED ? "FAILED" : "REJECTED",
                it == live.end() ? "no answer logged" : live_ok ? "OK" : "not OK either", ack.error.c_str());
    if (live_ok) ++worse;
  }
  std::printf("play: %lld events of %s played (%lld POI_INIT/OBSERVE), held %.1f s for acks, %lld acks missing, "
              "%lld answered worse than in the run\n",
              static_cast<long long>(played), log_file.c_str(), static_cast<long long>(requests), held_s,
              static_cast<long long>(acks_missing), static_cast<long long>(worse));
  std::fflush(stdout);
  return acks_missing == 0 && worse == 0 ? 0 : 1;
}

}  // namespace frontel
