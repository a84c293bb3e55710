#pragma once
// What bench_map and bench_scale share for their syncs over udpm://: a map
// server in a child process, fed the deltas frontel-tsdf would send, serving
// as frontel-map until SIGTERM; and the wait for it to announce them.

#include <sys/types.h>
#include <unistd.h>

#include <csignal>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/log.h"
#include "frontel/common/system_config.h"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/map_status_t.hpp"

namespace frontel::bench {

/// Forks a process that applies `deltas` (as MAP_DELTA chunks of `layout`,
/// at most max_chunk_bytes each) to a MapService and then serves it on the
/// system's bus until SIGTERM. Returns the child's pid: the caller sends
/// SIGTERM and waits for it.
inline pid_t ForkMapServer(const SystemConfig& system, const map::MapParams& params,
                           const std::vector<map::MapDelta>& deltas, double block_size_m, int8_t layout,
                           size_t max_chunk_bytes, const char* process_name) {
  const pid_t server = fork();
  if (server != 0) return server;
  log::SetProcessName(process_name);
  map::MapService service(params);
  for (const map::MapDelta& d : deltas) {
    for (const auto& chunk : map::EncodeDelta(d, block_size_m, layout, max_chunk_bytes, 0)) {
      service.OnDeltaChunk(chunk, 0);
    }
  }
  Bus bus(system.EffectiveLcmUrl());
  map::MapServerNode node(bus, system, service, "frontel-map");
  static volatile std::sig_atomic_t stop = 0;
  std::signal(SIGTERM, [](int) { stop = 1; });
  node.Run([] { return stop != 0; });
  _exit(0);
}

/// Spins `bus` until a MAP_STATUS announces `version`; false after timeout_s.
inline bool WaitForMapVersion(Bus& bus, const SystemConfig& system, int64_t version, double timeout_s) {
  int64_t server_version = -1;
  const Bus::SubscriptionId id = bus.Subscribe<map_status_t>(
      system.channels.map_status, [&](const map_status_t& s, const MessageInfo&) { server_version = s.map_version; });
  const bool up = bus.SpinUntil([&] { return server_version == version; }, timeout_s);
  bus.Unsubscribe(id);
  return up;
}

}  // namespace frontel::bench
