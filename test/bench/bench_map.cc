// bench_map: frontel-map figures (./frontel bench map --out FILE).
//
// A plain program, not Google Benchmark: the sync must run over udpm:// in a
// private network namespace (DESIGN.md §8), so when it is not already inside
// one it re-executes itself through scripts/isolated.sh. It accepts the
// --benchmark_out=FILE (and ignores --benchmark_out_format) that `frontel
// bench` passes, and writes one JSON object:
//   elements, blocks, bytes_per_element_full, bytes_per_element_compact,
//   apply_ms_per_delta (10k elements), apply_clear_and_add_ms,
//   sync_s, sync_mb_per_s (compact16, the default wire layout; MB = 1e6 bytes
//   of block data), sync_float32_s, sync_float32_mb_per_s, machine.
// Options: --elements N (default 1000000), --rate MB/S (server pacing).

#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <thread>

#include "frontel/bus/bus.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/log.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/map/sync_client.h"
#include "frontel/map/sync_server.h"
#include "test/bench/isolated_bench.h"
#include "test/bench/map_server_fork.h"

namespace frontel::map {
namespace {

constexpr int kElementsPerDelta = 10000;
constexpr double kBlockSizeM = 0.25;
constexpr float kRadius = 0.0050229f;

// Elements on 8 horizontal planes through a 2.5 m cube: about one surface
// layer per block, like an extraction of a scene.
std::vector<MapDelta> MakeDeltas(int64_t elements) {
  std::mt19937 random(2018);
  std::uniform_real_distribution<float> u(0.0f, 2.5f);
  std::normal_distribution<float> tilt(0.0f, 0.2f);
  std::vector<MapDelta> deltas;
  for (int64_t done = 0; done < elements;) {
    MapDelta d;
    d.source = "bench";
    d.delta_id = static_cast<int64_t>(deltas.size()) + 1;
    const int64_t n = std::min<int64_t>(kElementsPerDelta, elements - done);
    for (int64_t i = 0; i < n; ++i) {
      Element e;
      e.position_W = {u(random), u(random), 0.1f + 0.3125f * static_cast<float>(random() % 8) + 0.01f * tilt(random)};
      e.normal_W = Eigen::Vector3f(tilt(random), tilt(random), 1.0f).normalized();
      e.radius_m = kRadius;
      (i % 5 == 0 ? d.frontels : d.surfels).push_back(e);
    }
    done += n;
    deltas.push_back(std::move(d));
  }
  return deltas;
}

struct SyncFigures {
  double seconds = 0;
  int64_t data_bytes = 0;
  int64_t requests = 0;
  int64_t repairs = 0;
  int64_t resends = 0;
  bool ok = false;
};

SyncFigures SyncOnce(Bus& bus, const SystemConfig& system, int64_t version, const std::string& layout, int64_t elements) {
  SyncClientParams params;
  params.layout = layout;
  params.request_timeout_s = 1.0;
  SyncClientNode client(bus, system.channels, params, "bench-" + layout);
  Stopwatch watch;
  SyncFigures f;
  f.ok = client.SyncUntil(version, 300.0);
  f.seconds = watch.ElapsedSeconds();
  f.data_bytes = client.client().stats().bytes_received;
  f.requests = client.client().stats().requests_sent;
  f.repairs = client.client().stats().repairs;
  f.resends = client.client().stats().resends;
  const MapCounts c = client.client().Counts();
  if (c.surfels + c.frontels != elements) f.ok = false;
  return f;
}

int Main(int argc, char** argv) {
  std::string out;
  int64_t elements = 1000000;
  double rate = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--benchmark_out=", 0) == 0) {
      out = a.substr(16);
    } else if (a.rfind("--benchmark_out_format=", 0) == 0) {
    } else if (a == "--elements" && i + 1 < argc) {
      elements = std::stoll(argv[++i]);
    } else if (a == "--rate" && i + 1 < argc) {
      rate = std::stod(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: bench_map [--benchmark_out=FILE] [--elements N] [--rate MB/S]\n");
      return 2;
    }
  }
  const std::string repo = bench::FindRepository();
  bench::EnterIsolatedNetwork(repo, argc, argv, "bench_map");
  log::SetProcessName("bench_map");
  const SystemConfig system = SystemConfig::LoadFile(repo + "/config/system.yaml");
  MapParams params = system.ServiceParams<MapParams>("frontel-map");
  params.snapshot_dir = "";
  params.block_size_m = kBlockSizeM;
  if (rate > 0) params.send_rate_mb_s = rate;

  std::fprintf(stderr, "bench_map: building %lld elements\n", static_cast<long long>(elements));
  const std::vector<MapDelta> deltas = MakeDeltas(elements);

  // Apply cost, in-process.
  MapStore store(kBlockSizeM);
  Stopwatch apply_watch;
  for (const MapDelta& d : deltas) store.Apply(d);
  const double apply_ms = apply_watch.ElapsedSeconds() * 1e3 / static_cast<double>(deltas.size());
  MapStore cleared = store;
  MapDelta extraction = MakeDeltas(kElementsPerDelta).front();
  extraction.delta_id = 1 << 30;
  extraction.clear_regions.push_back(ClearRegion::Box({0.5, 0.5, 0.0}, {1.25, 1.25, 2.5}));
  Stopwatch clear_watch;
  cleared.Apply(extraction);
  const double clear_ms = clear_watch.ElapsedSeconds() * 1e3;

  int64_t full_bytes = 0, compact_bytes = 0;
  for (const auto& [key, block] : store.blocks()) {
    full_bytes += EncodeBlock(key, block, map_block_t::LAYOUT_FLOAT32).data_size;
    compact_bytes += EncodeBlock(key, block, map_block_t::LAYOUT_COMPACT16).data_size;
  }
  const int64_t num_blocks = store.Counts().blocks;

  // Serving and decoding a full sync in-process: the CPU side of the sync.
  auto serve_ms = [&](int8_t layout, double* decode_ms) {
    map_sync_request_t request{};
    request.request_id = 1;
    request.client_id = "bench";
    request.mode = map_sync_request_t::MODE_SINCE;
    request.layout = layout;
    SyncServeOptions options;
    options.max_message_bytes = static_cast<size_t>(params.max_message_bytes);
    Stopwatch watch;
    const SyncResponse response = ServeSync(store, request, options, 0);
    const double ms = watch.ElapsedSeconds() * 1e3;
    SyncClient client("bench", SyncClientParams{});
    client.RequestUpdate(0);
    watch.Restart();
    for (const auto& r : response.replies) client.OnReply(r, 0);
    *decode_ms = watch.ElapsedSeconds() * 1e3;
    return ms;
  };
  double decode_compact_ms = 0, decode_full_ms = 0;
  const double serve_compact_ms = serve_ms(map_block_t::LAYOUT_COMPACT16, &decode_compact_ms);
  const double serve_full_ms = serve_ms(map_block_t::LAYOUT_FLOAT32, &decode_full_ms);

  // The server in a child process, the client here, over udpm://.
  const pid_t server =
      bench::ForkMapServer(system, params, deltas, kBlockSizeM, map_block_t::LAYOUT_FLOAT32, 1 << 20, "bench_map-server");
  Bus bus(system.EffectiveLcmUrl());
  const int64_t version = static_cast<int64_t>(deltas.size());
  const bool up = bench::WaitForMapVersion(bus, system, version, 120.0);
  SyncFigures compact, full;
  if (up) {
    std::fprintf(stderr, "bench_map: syncing compact16\n");
    compact = SyncOnce(bus, system, version, "compact16", elements);
    std::fprintf(stderr, "bench_map: syncing float32\n");
    full = SyncOnce(bus, system, version, "float32", elements);
  }
  kill(server, SIGTERM);
  waitpid(server, nullptr, 0);
  if (!up || !compact.ok || !full.ok) {
    std::fprintf(stderr, "bench_map: sync failed (server up %d, compact %d, float32 %d)\n", up, compact.ok, full.ok);
    return 1;
  }

  std::ostringstream json;
  json.precision(6);
  json << "{\n"
       << "  \"elements\": " << elements << ",\n"
       << "  \"blocks\": " << num_blocks << ",\n"
       << "  \"block_size_m\": " << kBlockSizeM << ",\n"
       << "  \"bytes_per_element_full\": " << static_cast<double>(full_bytes) / elements << ",\n"
       << "  \"bytes_per_element_compact\": " << static_cast<double>(compact_bytes) / elements << ",\n"
       << "  \"apply_ms_per_delta\": " << apply_ms << ",\n"
       << "  \"apply_delta_elements\": " << kElementsPerDelta << ",\n"
       << "  \"apply_clear_and_add_ms\": " << clear_ms << ",\n"
       << "  \"serve_compact_ms\": " << serve_compact_ms << ",\n"
       << "  \"decode_compact_ms\": " << decode_compact_ms << ",\n"
       << "  \"serve_float32_ms\": " << serve_full_ms << ",\n"
       << "  \"decode_float32_ms\": " << decode_full_ms << ",\n"
       << "  \"sync_layout\": \"compact16\",\n"
       << "  \"sync_s\": " << compact.seconds << ",\n"
       << "  \"sync_mb\": " << compact.data_bytes / 1e6 << ",\n"
       << "  \"sync_mb_per_s\": " << compact.data_bytes / 1e6 / compact.seconds << ",\n"
       << "  \"sync_requests\": " << compact.requests << ",\n"
       << "  \"sync_repairs\": " << compact.repairs << ",\n"
       << "  \"sync_resends\": " << compact.resends << ",\n"
       << "  \"sync_float32_s\": " << full.seconds << ",\n"
       << "  \"sync_float32_mb\": " << full.data_bytes / 1e6 << ",\n"
       << "  \"sync_float32_mb_per_s\": " << full.data_bytes / 1e6 / full.seconds << ",\n"
       << "  \"sync_float32_requests\": " << full.requests << ",\n"
       << "  \"sync_float32_repairs\": " << full.repairs << ",\n"
       << "  \"send_rate_mb_s\": " << params.send_rate_mb_s << ",\n"
       << "  \"max_message_bytes\": " << params.max_message_bytes << ",\n"
       << "  \"transport\": \"udpm loopback in a private network namespace, server and client in two processes\",\n"
       << "  \"machine\": \"" << bench::Machine() << "\"\n"
       << "}\n";
  return bench::WriteJson(json.str(), out, "bench_map");
}

}  // namespace
}  // namespace frontel::map

int main(int argc, char** argv) {
  try {
    return frontel::map::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_map: %s\n", e.what());
    return 2;
  }
}
