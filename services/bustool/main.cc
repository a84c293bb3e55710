// frontel-bustool: checks an LCM bus the way frontel uses it.
//
//   frontel-bustool echo    [--for S]                 answer probes, publish a heartbeat
//   frontel-bustool ping    [--count N] [--size B]    round trips with timeout and retry
//                           [--large B]               one chunked payload of B bytes
//   frontel-bustool monitor [--for S] [--json FILE]   print the heartbeats on the bus
//                           (--json: every instance ever heard, its pid, first
//                           and last heartbeat and last counters, and the pids
//                           each deputy reported per command; rewritten each second)
//   frontel-bustool url                               print the LCM URL in effect
//   frontel-bustool arm-check [--amplitude RAD] [--duration S] [--min-rate HZ]
//                           [--max-age-ms MS] [--tolerance RAD] [--stop-latency S]
//                           exercise the running arm driver against
//                           docs/arm-driver.md: small motions inside the URDF
//                           limits, refused trajectories, a stop; a pass/fail
//                           table, exit 0 when every check passed
//   frontel-bustool record LOG [--depth observes|all]
//                           an LCM log of the bus: every channel but the depth
//                           images (save the DEPTH_FRAMEs of OBSERVEs) and the
//                           replicas' sync (observes, the demo's default), or
//                           everything but the sync (all: lcm-logger) (record.h)
//   frontel-bustool play LOG --channels REGEX [--speed S]
//                           play the log's channels at its pace, each POI_INIT
//                           and OBSERVE held until the tsdf acked the last
//                           (play.h)
//   frontel-bustool replay-check LOG --frames raw|posed [--for S]
//                           after a replay (config/procman/replay.cfg): the
//                           frames the log played reached the tsdf, were fused
//                           and their deltas are in the map (replay_check.h)
//
// Common options: --config FILE (system.yaml), --timeout S, --attempts N.
// Exit status 0 when every probe was answered, 1 when some were lost, 2 on bad
// usage or configuration.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <numeric>
#include <random>

#include "arm_check.h"
#include "frontel/bus/bus.h"
#include "frontel/bus/chunking.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/request.h"
#include "frontel/bus_probe_t.hpp"
#include "frontel/common/cli.h"
#include "frontel/common/hash.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/heartbeat_t.hpp"
#include "procman_lcm/deputy_info_t.hpp"
#include "services/bustool/play.h"
#include "services/bustool/record.h"
#include "services/bustool/replay_check.h"

namespace frontel {
namespace {

constexpr char kProcess[] = "frontel-bustool";
constexpr char kUsage[] =
    "usage: frontel-bustool echo    [--for S]               answer probes, publish a heartbeat\n"
    "       frontel-bustool ping    [--count N] [--size B]  round trips with timeout and retry\n"
    "                               [--large B]             one chunked payload of B bytes\n"
    "       frontel-bustool monitor [--for S] [--json FILE] print the heartbeats on the bus\n"
    "                               (--json: every instance heard and its last counters)\n"
    "       frontel-bustool url                             print the LCM URL in effect\n"
    "       frontel-bustool arm-check [--amplitude RAD] [--duration S] [--min-rate HZ]\n"
    "                               [--max-age-ms MS] [--tolerance RAD] [--stop-latency S]\n"
    "                               check the running arm driver (docs/arm-driver.md)\n"
    "       frontel-bustool record LOG [--depth observes|all]\n"
    "                           record the bus to LOG until stopped: every channel but the depth\n"
    "                           images and MAP_SYNC_REPLY/MAP_DIGEST, and DEPTH_FRAME while an OBSERVE\n"
    "                           waits (observes, default); all: everything but the sync, through lcm-logger\n"
    "       frontel-bustool play LOG --channels REGEX [--speed S] [--ack-timeout S]\n"
    "                           play the events of the channels REGEX matches at the log's pace\n"
    "                           times S (default 1), each POI_INIT/OBSERVE held until frontel-tsdf\n"
    "                           acknowledged the earlier ones (default 60 s, then on; exit 1)\n"
    "       frontel-bustool replay-check LOG --frames raw|posed [--for S]\n"
    "                           after a replay: every frame LOG played reached frontel-tsdf and\n"
    "                           was fused, its deltas are in the map (exit 1 naming what is short;\n"
    "                           a log without OBSERVE is extracted once first); waits up to S s (60)\n"
    "common options: --config FILE (system.yaml), --timeout S, --attempts N\n";

ReassemblerLimits LimitsFrom(const BusParams& bus) {
  return {bus.chunk_timeout_s, bus.max_payload_bytes, bus.max_pending_chunk_bytes};
}

bus_probe_t MakeProbe(const std::string& sender, size_t size, std::mt19937& random) {
  bus_probe_t probe{};
  probe.utime = NowUtime();
  probe.request_id = NewRequestId();
  probe.sender = sender;
  probe.kind = bus_probe_t::KIND_REQUEST;
  probe.request_utime = probe.utime;
  probe.data.resize(size);
  for (auto& b : probe.data) b = static_cast<uint8_t>(random());
  probe.data_size = static_cast<int32_t>(size);
  probe.data_checksum = static_cast<int64_t>(Fnv1a64(probe.data.data(), probe.data.size()));
  return probe;
}

int RunEcho(const SystemConfig& system, Bus& bus, double duration_s) {
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  const std::string me = heartbeat.instance();
  ReplyCache<bus_probe_t> replies;
  int64_t answered = 0, repeated = 0;

  auto answer = [&](const bus_probe_t& request) {
    if (request.kind != bus_probe_t::KIND_REQUEST) return;
    if (const bus_probe_t* cached = replies.Find(request.request_id)) {
      ++repeated;  // a retry: same answer, no new work
      bus.Publish(system.channels.bus_probe_reply, *cached);
      return;
    }
    bus_probe_t reply{};
    reply.utime = NowUtime();
    reply.request_id = request.request_id;
    reply.sender = me;
    reply.kind = bus_probe_t::KIND_REPLY;
    reply.request_utime = request.request_utime;
    reply.data_checksum = static_cast<int64_t>(Fnv1a64(request.data.data(), request.data.size()));
    reply.data_size = 0;
    replies.Store(request.request_id, reply);
    bus.Publish(system.channels.bus_probe_reply, reply);
    ++answered;
  };
  const Heartbeat::CounterRegistration counters = heartbeat.AddCounters([&](const Heartbeat::CounterSink& put) {
    put("probes_answered", answered);
    put("probes_repeated", repeated);
  });
  bus.Subscribe<bus_probe_t>(system.channels.bus_probe,
                             [&](const bus_probe_t& m, const MessageInfo&) { answer(m); });
  ChunkedSubscriber<bus_probe_t> large(bus, system.channels.bus_probe_large, LimitsFrom(system.bus),
                                       [&](const bus_probe_t& m, const std::string&) { answer(m); });

  heartbeat.SetState(heartbeat_t::STATE_READY);
  FRONTEL_LOG(Info) << "echo ready on " << bus.url() << " as " << me;
  const double end = duration_s > 0 ? MonotonicSeconds() + duration_s : 1e300;
  while (!StopRequested() && MonotonicSeconds() < end) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  std::printf("echo: answered %lld probes, %lld repeated requests\n", static_cast<long long>(answered),
              static_cast<long long>(repeated));
  return 0;
}

int RunPing(const SystemConfig& system, Bus& bus, long count, long size, long large,
            const RetryPolicy& retry) {
  const std::string me = DefaultInstanceId(kProcess);
  std::mt19937 random(12345);
  std::vector<double> rtts_ms;
  long lost = 0, retried = 0, corrupt = 0;

  auto check = [&](const bus_probe_t& request, const CallResult<bus_probe_t>& result) {
    if (result.attempts > 1) ++retried;
    if (!result.reply) {
      ++lost;
      return;
    }
    if (result.reply->data_checksum != request.data_checksum) ++corrupt;
    rtts_ms.push_back((NowUtime() - result.reply->request_utime) / 1000.0);
  };

  for (long i = 0; i < count && !StopRequested(); ++i) {
    const bus_probe_t request = MakeProbe(me, static_cast<size_t>(size), random);
    check(request,
          Call<bus_probe_t>(bus, system.channels.bus_probe, request, system.channels.bus_probe_reply, retry));
  }
  if (large > 0 && !StopRequested()) {
    const bus_probe_t request = MakeProbe(me, static_cast<size_t>(large), random);
    ChunkedPublisher publisher(bus, me, system.bus.chunk_size_bytes);
    CallResult<bus_probe_t> result;
    auto subscription = bus.Subscribe<bus_probe_t>(
        system.channels.bus_probe_reply, [&](const bus_probe_t& reply, const MessageInfo&) {
          if (reply.request_id == request.request_id && !result.reply) result.reply = reply;
        });
    int chunks = 0;
    while (!result.reply && result.attempts < retry.max_attempts) {
      ++result.attempts;
      chunks = publisher.Publish(system.channels.bus_probe_large, request);
      bus.SpinUntil([&] { return result.reply.has_value(); }, retry.timeout_s);
    }
    bus.Unsubscribe(subscription);
    check(request, result);
    std::printf("ping: large payload of %ld bytes in %d chunks: %s\n", large, chunks,
                !result.reply                                          ? "LOST"
                : result.reply->data_checksum == request.data_checksum ? "checksum ok"
                                                                       : "CHECKSUM MISMATCH");
  }

  const long sent = count + (large > 0 ? 1 : 0);
  std::printf("ping: %ld sent, %ld answered, %ld lost, %ld needed a retry, %ld corrupt\n", sent, sent - lost,
              lost, retried, corrupt);
  if (!rtts_ms.empty()) {
    std::sort(rtts_ms.begin(), rtts_ms.end());
    const double mean = std::accumulate(rtts_ms.begin(), rtts_ms.end(), 0.0) / rtts_ms.size();
    std::printf("ping: round trip ms min %.3f median %.3f mean %.3f max %.3f\n", rtts_ms.front(),
                rtts_ms[rtts_ms.size() / 2], mean, rtts_ms.back());
  }
  const auto& c = bus.counters();
  std::printf("ping: bus received %lld, published %lld, bad %lld, dropped %lld\n",
              static_cast<long long>(c.received), static_cast<long long>(c.published),
              static_cast<long long>(c.bad), static_cast<long long>(c.dropped));
  return (lost == 0 && corrupt == 0) ? 0 : 1;
}

const char* StateName(int8_t state) {
  switch (state) {
    case heartbeat_t::STATE_STARTING:
      return "starting";
    case heartbeat_t::STATE_READY:
      return "ready";
    case heartbeat_t::STATE_BUSY:
      return "busy";
    case heartbeat_t::STATE_DEGRADED:
      return "degraded";
    case heartbeat_t::STATE_STOPPING:
      return "stopping";
    default:
      return "invalid";
  }
}

/// A JSON string literal (quotes, backslashes and control bytes escaped).
std::string JsonString(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

/// Every instance heard, as JSON: {"utime", "instances": [{process,
/// instance, host, pid, state, first_utime, last_utime, heartbeats, msgs_bad,
/// msgs_dropped, handler_errors, last_error, counters: {name: value}}],
/// "commands": {"deputy/command": [pids in the order PM_INFO showed them]}},
/// written to a temporary file and renamed so a reader never sees half of it.
void WriteMonitorJson(const std::string& file, const std::map<std::string, heartbeat_t>& latest,
                      const std::map<std::string, std::pair<int64_t, int64_t>>& seen,
                      const std::map<std::string, std::vector<int32_t>>& command_pids) {
  std::string out = "{\"utime\": " + std::to_string(NowUtime()) + ", \"instances\": [";
  bool first = true;
  for (const auto& [instance, m] : latest) {
    const auto& [first_utime, heartbeats] = seen.at(instance);
    out += first ? "\n" : ",\n";
    first = false;
    out += "  {\"process\": " + JsonString(m.process) + ", \"instance\": " + JsonString(m.instance) +
           ", \"host\": " + JsonString(m.host) + ", \"pid\": " + std::to_string(m.pid) +
           ", \"state\": " + JsonString(StateName(m.state)) + ", \"first_utime\": " + std::to_string(first_utime) +
           ", \"last_utime\": " + std::to_string(m.utime) + ", \"heartbeats\": " + std::to_string(heartbeats) +
           ", \"msgs_bad\": " + std::to_string(m.msgs_bad) + ", \"msgs_dropped\": " + std::to_string(m.msgs_dropped) +
           ", \"handler_errors\": " + std::to_string(m.handler_errors) +
           ", \"last_error\": " + JsonString(m.last_error) + ", \"counters\": {";
    for (size_t i = 0; i < m.counter_names.size() && i < m.counter_values.size(); ++i) {
      out += (i ? ", " : "") + JsonString(m.counter_names[i]) + ": " + std::to_string(m.counter_values[i]);
    }
    out += "}}";
  }
  out += "\n], \"commands\": {";
  first = true;
  for (const auto& [id, pids] : command_pids) {
    out += (first ? "\n  " : ",\n  ") + JsonString(id) + ": [";
    first = false;
    for (size_t i = 0; i < pids.size(); ++i) out += (i ? ", " : "") + std::to_string(pids[i]);
    out += "]";
  }
  out += "\n}}\n";
  const std::string tmp = file + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << out;
    if (!f) throw std::runtime_error("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, file);
}

int RunMonitor(const SystemConfig& system, Bus& bus, double duration_s, const std::string& json_file) {
  std::map<std::string, heartbeat_t> latest;
  std::map<std::string, std::pair<int64_t, int64_t>> seen;  // instance -> first utime, heartbeats heard
  bus.Subscribe<heartbeat_t>(system.channels.heartbeat, [&](const heartbeat_t& m, const MessageInfo&) {
    auto [it, added] = seen.try_emplace(m.instance, m.utime, 0);
    ++it->second.second;
    latest[m.instance] = m;
  });
  std::map<std::string, std::vector<int32_t>> command_pids;  // deputy/command -> pids, first seen first
  if (!json_file.empty()) {
    bus.Subscribe<procman_lcm::deputy_info_t>(
        system.channels.pm_info, [&](const procman_lcm::deputy_info_t& info, const MessageInfo&) {
          for (const auto& c : info.cmds) {
            auto& pids = command_pids[info.deputy_id + "/" + c.cmd.command_id];
            if (c.pid != 0 && std::find(pids.begin(), pids.end(), c.pid) == pids.end()) pids.push_back(c.pid);
          }
        });
  }
  bus.AddTimer(
      1.0,
      [&] {
        if (!json_file.empty()) WriteMonitorJson(json_file, latest, seen, command_pids);
        std::printf("--- %zu processes on %s\n", latest.size(), bus.url().c_str());
        for (const auto& [instance, m] : latest) {
          const double age_s = (NowUtime() - m.utime) / 1e6;
          std::printf("%-40s %-9s age %5.1fs rx %lld tx %lld bad %lld dropped %lld errors %lld%s%s\n",
                      instance.c_str(), StateName(m.state), age_s, static_cast<long long>(m.msgs_received),
                      static_cast<long long>(m.msgs_published), static_cast<long long>(m.msgs_bad),
                      static_cast<long long>(m.msgs_dropped), static_cast<long long>(m.handler_errors),
                      m.last_error.empty() ? "" : "  last error: ", m.last_error.c_str());
        }
        std::fflush(stdout);
      },
      1.0);
  const double end = duration_s > 0 ? MonotonicSeconds() + duration_s : 1e300;
  while (!StopRequested() && MonotonicSeconds() < end) bus.SpinOnce(0.1);
  if (!json_file.empty()) WriteMonitorJson(json_file, latest, seen, command_pids);
  return 0;
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  if (argc < 2) throw UsageError("no command given");
  const std::string mode = argv[1];
  if (mode != "echo" && mode != "ping" && mode != "monitor" && mode != "url" && mode != "arm-check" &&
      mode != "replay-check" && mode != "record" && mode != "play")
    throw UsageError("unknown command '" + mode + "'");
  CommandLine args(argc, argv, 2, {});
  if (mode == "record") {
    const std::string log_file = args.Positional(1, 1, "one LCM log to write")[0];
    std::string depth = args.String("depth", "observes");
    const std::string config_file = args.String("config", "");
    args.Finish();
    if (depth.empty()) depth = "observes";  // a process set's unset ${FRONTEL_RECORD}
    if (depth != "observes" && depth != "all") throw UsageError("--depth must be observes or all");
    const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(config_file));
    InstallStopSignals();
    return RunRecord(system, log_file, depth);
  }
  if (mode == "play") {
    const std::string log_file = args.Positional(1, 1, "one LCM log")[0];
    const std::string channels = args.String("channels", "");
    const std::string speed_text = args.String("speed", "");
    const double ack_timeout_s = args.Double("ack-timeout", 60.0);
    const std::string config_file = args.String("config", "");
    args.Finish();
    if (channels.empty()) throw UsageError("play needs --channels REGEX");
    double speed = 1.0;  // also for a process set's empty ${FRONTEL_REPLAY_SPEED}
    if (!speed_text.empty()) {
      size_t used = 0;
      try {
        speed = std::stod(speed_text, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != speed_text.size() || !(speed > 0) || !std::isfinite(speed))
        throw UsageError("--speed must be a number > 0 (got '" + speed_text + "')");
    }
    if (!(ack_timeout_s > 0)) throw UsageError("--ack-timeout must be > 0");
    if (!std::filesystem::is_regular_file(log_file)) throw UsageError("no log file " + log_file);
    const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(config_file));
    InstallStopSignals();
    Bus bus(system.EffectiveLcmUrl());
    return RunPlay(system, bus, log_file, channels, speed, ack_timeout_s);
  }
  if (mode == "replay-check") {
    const std::string log_file = args.Positional(1, 1, "one LCM log")[0];
    const std::string frames = args.String("frames", "");
    const double wait_s = args.Double("for", 60.0);
    const std::string config_file = args.String("config", "");
    args.Finish();
    if (frames != "raw" && frames != "posed") throw UsageError("replay-check needs --frames raw or --frames posed");
    if (!(wait_s > 0)) throw UsageError("--for must be > 0");
    if (!std::filesystem::is_regular_file(log_file)) throw UsageError("no log file " + log_file);
    const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(config_file));
    InstallStopSignals();
    Bus bus(system.EffectiveLcmUrl());
    return RunReplayCheck(system, bus, log_file, frames, wait_s);
  }
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  if (mode == "arm-check") {
    bustool::ArmCheckOptions options;
    options.amplitude_rad = args.Double("amplitude", options.amplitude_rad);
    options.duration_s = args.Double("duration", options.duration_s);
    options.min_joint_state_hz = args.Double("min-rate", options.min_joint_state_hz);
    options.max_joint_state_age_s = args.Double("max-age-ms", options.max_joint_state_age_s * 1e3) / 1e3;
    options.position_tolerance_rad = args.Double("tolerance", options.position_tolerance_rad);
    options.stop_latency_s = args.Double("stop-latency", options.stop_latency_s);
    args.Finish();
    if (!(options.amplitude_rad > 0 && options.amplitude_rad <= 0.2))
      throw UsageError("--amplitude must be in (0, 0.2] rad: arm-check moves the arm only a little");
    if (!(options.duration_s >= 0.5 && options.duration_s <= 30))
      throw UsageError("--duration must be in [0.5, 30] s");
    if (!(options.min_joint_state_hz > 0 && options.max_joint_state_age_s > 0 &&
          options.position_tolerance_rad > 0 && options.stop_latency_s > 0))
      throw UsageError("--min-rate, --max-age-ms, --tolerance and --stop-latency must be > 0");
    InstallStopSignals();
    Bus bus(system.EffectiveLcmUrl());
    return bustool::RunArmCheck(system, bus, options);
  }
  const double duration_s = args.Double("for", 0);
  const long count = args.Int("count", 10);
  const long size = args.Int("size", 64);
  const long large = args.Int("large", 0);
  const std::string json_file = args.String("json", "");
  RetryPolicy retry;
  retry.timeout_s = args.Double("timeout", retry.timeout_s);
  retry.max_attempts = static_cast<int>(args.Int("attempts", retry.max_attempts));
  args.Finish();
  if (count < 0 || size < 0 || large < 0 || duration_s < 0)
    throw UsageError("counts, sizes and durations must be >= 0");
  if (!(retry.timeout_s > 0) || retry.max_attempts < 1)
    throw UsageError("--timeout must be > 0 and --attempts >= 1");
  if (size > system.bus.chunk_size_bytes) {
    throw UsageError("--size over the chunk limit (" + std::to_string(system.bus.chunk_size_bytes) +
                     " bytes): use --large for chunked payloads");
  }
  if (mode == "url") {
    std::printf("%s\n", system.EffectiveLcmUrl().c_str());
    return 0;
  }
  InstallStopSignals();
  FRONTEL_LOG(Info) << "config " << system.source();
  if (mode == "echo" || mode == "monitor") FRONTEL_LOG(Info) << "in effect:\n" << system.ToString();
  Bus bus(system.EffectiveLcmUrl());
  if (mode == "echo") return RunEcho(system, bus, duration_s);
  if (mode == "ping") return RunPing(system, bus, count, size, large, retry);
  return RunMonitor(system, bus, duration_s, json_file);
}

}  // namespace
}  // namespace frontel

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::kProcess, frontel::kUsage, argc, argv,
                          [&] { return frontel::Main(argc, argv); });
}
