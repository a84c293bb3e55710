// bench_scale: how frontel's costs grow with the map (./frontel bench scale --out FILE; issue 20 items 2, 4).
//
// Maps of 1, 3 and 10 M elements (--sizes, in millions) from a generator: a
// building of 4 x 4 m rooms (floor, two walls with a door, a table, a box on
// it) at one element per cm², 20 % of them frontels, grown room by room
// outward from the first, so a bigger map is more building, not a denser
// one. Per size, in one run:
//   - the map server in a child process, fed the map as MAP_DELTA chunks; its
//     own resident memory (server_rss_mb: private pages, not those shared
//     with this process after the fork) and bytes per element in both layouts;
//   - snapshot write and read (common's WriteSnapshot / ReadSnapshot);
//   - a new replica's full sync over udpm:// in a private network namespace
//     (compact16), then again with `--loss` % of the datagrams dropped by
//     nftables on loopback input (sync_lossy_s);
//   - the scorer replica's rebuild: map blocks to culling cells (DiskBlocksOf);
//   - SRP (cpu splatter, roll sharing and culling as frontel-scorer runs it)
//     on the 960 views of the default view sphere around the first room's box.
// Then, on the largest map, SCORE_REQUESTs of 1, 4 and 12 POIs (--pois) split
// over 1, 2 and 4 shards (--shards) by viewpoint (ShardViews, as the scorer
// shards do): each shard's work timed alone with every thread, and the merge
// of the shards' answers. On 2 cores no shard speed-up can show; predicted_s
// (the slowest shard plus the merge) is what hosts running one shard each
// would take.
// JSON: records[] {elements, blocks, rooms, bytes_per_element_full,
// bytes_per_element_compact, server_rss_mb, snapshot_write_s, snapshot_read_s,
// snapshot_mb, sync_s, sync_mb, sync_mb_per_s, sync_resends, sync_repairs,
// sync_lossy_s, sync_lossy_mb_per_s, sync_lossy_resends, sync_lossy_repairs,
// replica_rebuild_s, srp_960_views_s, srp_blocks_drawn,
// srp_960_views_cpu_s, srp_blocks_culled}, srp_growth_first_to_last (wall),
// srp_cpu_growth_first_to_last (process CPU time; SRP: the fastest of --repeat runs), multi_poi[] {pois, shards,
// views, shard_s[], max_shard_s, sum_shard_s, merge_s, predicted_s}, loss_percent,
// threads, transport, machine.

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/log.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/common/view_sampling.h"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/map/sync_client.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/map_disks.h"
#include "frontel/scorer/score_backend.h"
#include "test/bench/isolated_bench.h"
#include "test/bench/map_server_fork.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;
using map::Element;
using map::MapDelta;

constexpr double kBlockSizeM = 0.25;   // frontel-map's block_size_m
constexpr double kCullCellM = 0.125;   // frontel-scorer's cull_cell_m
constexpr float kSpacingM = 0.01f;     // one element per cm²
constexpr float kRadiusM = 0.0071f;    // disks cover their cm² (half the diagonal)
constexpr double kRoomM = 4.0, kWallM = 2.6, kDoorM = 1.0;
constexpr double kTableZ = 0.75, kBoxM = 0.2;
constexpr int kElementsPerDelta = 10000;
constexpr double kVolumeEdgeM = 512 * 0.0029;  // the paper's volume, what SRP counts in

// The rooms in the order the building grows: by distance from room (0, 0).
std::vector<Eigen::Vector2i> RoomOrder(int n) {
  std::vector<Eigen::Vector2i> rooms;
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n)))) + 1;
  for (int x = 0; x < side; ++x)
    for (int y = 0; y < side; ++y) rooms.emplace_back(x, y);
  std::stable_sort(rooms.begin(), rooms.end(), [](const Eigen::Vector2i& a, const Eigen::Vector2i& b) {
    return a.squaredNorm() < b.squaredNorm();
  });
  rooms.resize(static_cast<size_t>(n));
  return rooms;
}

Eigen::Vector3d BoxCentre(const Eigen::Vector2i& room) {
  return {room.x() * kRoomM + kRoomM / 2, room.y() * kRoomM + kRoomM / 2, kTableZ + kBoxM / 2};
}

// Samples the rectangle origin + [0, a] u + [0, b] v at kSpacingM (normal n).
void Plane(const Eigen::Vector3d& origin, const Eigen::Vector3d& u, double a, const Eigen::Vector3d& v, double b,
           const Eigen::Vector3d& n, std::vector<Element>* out) {
  const int nu = std::max(1, static_cast<int>(a / kSpacingM)), nv = std::max(1, static_cast<int>(b / kSpacingM));
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      Element e;
      e.position_W = (origin + (i + 0.5) * kSpacingM * u + (j + 0.5) * kSpacingM * v).cast<float>();
      e.normal_W = n.cast<float>();
      e.radius_m = kRadiusM;
      out->push_back(e);
    }
  }
}

// One room's surfaces.
std::vector<Element> Room(const Eigen::Vector2i& room) {
  const Eigen::Vector3d o(room.x() * kRoomM, room.y() * kRoomM, 0), X = Eigen::Vector3d::UnitX(),
      Y = Eigen::Vector3d::UnitY(), Z = Eigen::Vector3d::UnitZ();
  std::vector<Element> e;
  Plane(o, X, kRoomM, Y, kRoomM, Z, &e);                                              // floor
  Plane(o + Y * 0.01, Y, kRoomM - 0.01, Z, kWallM, X, &e);                            // wall x = x0
  Plane(o + X * 0.01, X, (kRoomM - kDoorM) / 2, Z, kWallM, Y, &e);                    // wall y = y0, door in it
  Plane(o + X * ((kRoomM + kDoorM) / 2), X, (kRoomM - kDoorM) / 2, Z, kWallM, Y, &e);
  const Eigen::Vector3d table = o + Eigen::Vector3d(kRoomM / 2 - 0.6, kRoomM / 2 - 0.4, kTableZ);
  Plane(table, X, 1.2, Y, 0.8, Z, &e);                                                // table top
  const Eigen::Vector3d box = BoxCentre(room) - Eigen::Vector3d(kBoxM / 2, kBoxM / 2, kBoxM / 2);
  Plane(box + Z * kBoxM, X, kBoxM, Y, kBoxM, Z, &e);                                  // box: top and sides
  Plane(box, X, kBoxM, Z, kBoxM, -Y, &e);
  Plane(box + Y * kBoxM, X, kBoxM, Z, kBoxM, Y, &e);
  Plane(box, Y, kBoxM, Z, kBoxM, -X, &e);
  Plane(box + X * kBoxM, Y, kBoxM, Z, kBoxM, X, &e);
  return e;
}

struct Building {
  std::vector<MapDelta> deltas;
  std::vector<Eigen::Vector2i> rooms;  // rooms begun (the last may be partial)
};

Building MakeBuilding(int64_t elements) {
  Building b;
  const size_t per_room = Room({0, 0}).size();
  const int rooms = static_cast<int>((elements + static_cast<int64_t>(per_room) - 1) / static_cast<int64_t>(per_room));
  b.rooms = RoomOrder(rooms);
  int64_t made = 0, index = 0;
  MapDelta d;
  auto flush = [&] {
    d.source = "bench";
    d.delta_id = static_cast<int64_t>(b.deltas.size()) + 1;
    b.deltas.push_back(std::move(d));
    d = MapDelta{};
  };
  for (const auto& room : b.rooms) {
    for (const Element& e : Room(room)) {
      if (made == elements) break;
      (index++ % 5 == 0 ? d.frontels : d.surfels).push_back(e);
      if (static_cast<int>(d.surfels.size() + d.frontels.size()) == kElementsPerDelta) flush();
      ++made;
    }
  }
  if (!d.surfels.empty() || !d.frontels.empty()) flush();
  return b;
}

// The process's own resident memory: private pages (smaps_rollup). After a
// fork the parent's pages the child only reads stay shared and are not its.
int64_t PrivateResidentBytes(pid_t pid) {
  std::ifstream rollup("/proc/" + std::to_string(pid) + "/smaps_rollup");
  int64_t kb = 0;
  bool found = false;
  for (std::string line; std::getline(rollup, line);) {
    if (line.rfind("Private_Clean:", 0) == 0 || line.rfind("Private_Dirty:", 0) == 0) {
      kb += std::stoll(line.substr(line.find(':') + 1));
      found = true;
    }
  }
  return found ? kb * 1024 : -1;
}

// nftables on loopback input, as scripts/bench_chaos.sh drops (the sender's
// sendto never fails; the datagram just does not arrive).
constexpr char kNftTable[] = "frontel_bench_scale";
bool Loss(double percent) {
  std::system((std::string("nft delete table inet ") + kNftTable + " 2> /dev/null").c_str());
  if (percent <= 0) return true;
  std::ostringstream rules;
  rules << "nft -f - <<'NFT'\ntable inet " << kNftTable << " {\n  chain in {\n"
        << "    type filter hook input priority 0; policy accept;\n"
        << "    iif \"lo\" meta l4proto udp numgen random mod 100 < " << static_cast<int>(percent) << " drop\n"
        << "  }\n}\nNFT\n";
  return std::system(rules.str().c_str()) == 0;
}

struct Sync {
  double seconds = 0;
  bool ok = false;
  map::SyncClientStats stats;  // bytes received, resends and repair rounds (what loss cost)
  double rebuild_s = 0;
  std::vector<scorer::DiskBlock> blocks;
};

Sync SyncReplica(Bus& bus, const SystemConfig& system, int64_t version, int64_t elements, bool rebuild) {
  map::SyncClientParams params;
  params.layout = "compact16";
  params.request_timeout_s = 1.0;
  map::SyncClientNode client(bus, system.channels, params, "bench-scale");
  Stopwatch watch;
  Sync s;
  s.ok = client.SyncUntil(version, 600.0);
  s.seconds = watch.ElapsedSeconds();
  s.stats = client.client().stats();
  const map::MapCounts c = client.client().Counts();
  s.ok = s.ok && c.surfels + c.frontels == elements;
  if (s.ok && rebuild) {
    watch.Restart();
    s.blocks = scorer::DiskBlocksOf(client.client().blocks(), kCullCellM);
    s.rebuild_s = watch.ElapsedSeconds();
  }
  return s;
}

std::vector<scorer::View> ViewsAround(const std::vector<Eigen::Vector3d>& pois) {
  std::vector<scorer::View> views;
  for (size_t p = 0; p < pois.size(); ++p) {
    for (const auto& c : SampleViewSphere(pois[p], static_cast<int>(p), ViewSphereParams())) {
      views.push_back({c.X_WC, pois[p], kVolumeEdgeM});
    }
  }
  return views;
}

struct Record {
  int64_t elements = 0, blocks = 0;
  int rooms = 0;
  double bytes_full = 0, bytes_compact = 0, rss_mb = 0;
  double snapshot_write_s = 0, snapshot_read_s = 0, snapshot_mb = 0;
  Sync sync, lossy;
  double srp_s = 0, srp_cpu_s = 0;
  scorer::CpuSplatter::CullStats srp_stats;
};

struct MultiPoi {
  int pois = 0, shards = 0;
  size_t views = 0;
  std::vector<double> shard_s;
  double merge_s = 0;
};

std::vector<double> ParseList(const std::string& text) {
  std::vector<double> out;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) out.push_back(std::stod(item));
  if (out.empty()) throw std::invalid_argument("empty list '" + text + "'");
  return out;
}

int Main(int argc, char** argv) {
  std::string out;
  std::vector<double> sizes{1, 3, 10}, pois_list{1, 4, 12}, shards_list{1, 2, 4};
  double loss = 10;
  int repeat = 3;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a.rfind("--benchmark_out=", 0) == 0) {
      out = a.substr(16);
    } else if (a.rfind("--benchmark_out_format=", 0) == 0) {
    } else if (a == "--sizes") {
      sizes = ParseList(value());
    } else if (a == "--pois") {
      pois_list = ParseList(value());
    } else if (a == "--shards") {
      shards_list = ParseList(value());
    } else if (a == "--loss") {
      loss = std::stod(value());
    } else if (a == "--repeat") {
      repeat = std::stoi(value());
    } else {
      std::fprintf(stderr,
                   "usage: bench_scale [--benchmark_out=FILE] [--sizes M,M,..] (millions of elements)\n"
                   "                   [--pois N,..] [--shards N,..] [--loss PERCENT] [--repeat N]\n");
      return 2;
    }
  }
  for (double s : sizes) {
    if (!(s > 0 && s <= 50)) throw std::invalid_argument("--sizes: each in (0, 50] million elements");
  }
  for (double p : pois_list) {
    if (!(p >= 1 && p <= 64)) throw std::invalid_argument("--pois: each in [1, 64]");
  }
  for (double s : shards_list) {
    if (!(s >= 1 && s <= 64)) throw std::invalid_argument("--shards: each in [1, 64]");
  }
  if (!(loss >= 0 && loss < 100)) throw std::invalid_argument("--loss: a percentage in [0, 100)");
  if (!(repeat >= 1 && repeat <= 100)) throw std::invalid_argument("--repeat: in [1, 100]");

  const std::string repo = bench::FindRepository();
  bench::EnterIsolatedNetwork(repo, argc, argv, "bench_scale");
  log::SetProcessName("bench_scale");
  const SystemConfig system = SystemConfig::LoadFile(repo + "/config/system.yaml");
  map::MapParams params = system.ServiceParams<map::MapParams>("frontel-map");
  params.snapshot_dir = "";
  params.block_size_m = kBlockSizeM;
  const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const scorer::CpuSplatter splatter(scorer::PaperVirtualCamera(), threads);
  scorer::CpuSplatter::ScoreOptions options;
  options.roll_sharing = true;  // as frontel-scorer scores (config/system.yaml)
  const fs::path scratch = fs::temp_directory_path() / ("bench_scale_" + std::to_string(getpid()));
  fs::create_directories(scratch);

  std::vector<Record> records;
  std::vector<scorer::DiskBlock> last_blocks;
  std::vector<Eigen::Vector2i> last_rooms;
  for (double size : sizes) {
    Record r;
    r.elements = static_cast<int64_t>(std::llround(size * 1e6));
    std::fprintf(stderr, "bench_scale: %lld elements\n", static_cast<long long>(r.elements));
    const Building building = MakeBuilding(r.elements);
    r.rooms = static_cast<int>(building.rooms.size());
    map::MapStore store(kBlockSizeM);
    for (const MapDelta& d : building.deltas) store.Apply(d);
    r.blocks = store.Counts().blocks;
    int64_t full = 0, compact = 0;
    for (const auto& [key, block] : store.blocks()) {
      full += map::EncodeBlock(key, block, map_block_t::LAYOUT_FLOAT32).data_size;
      compact += map::EncodeBlock(key, block, map_block_t::LAYOUT_COMPACT16).data_size;
    }
    r.bytes_full = static_cast<double>(full) / r.elements;
    r.bytes_compact = static_cast<double>(compact) / r.elements;

    const std::string snapshot = (scratch / "map.snapshot").string();
    Stopwatch watch;
    map::WriteSnapshot(store, snapshot);
    r.snapshot_write_s = watch.ElapsedSeconds();
    r.snapshot_mb = static_cast<double>(fs::file_size(snapshot)) / 1e6;
    watch.Restart();
    const map::MapStore read = map::ReadSnapshot(snapshot);
    r.snapshot_read_s = watch.ElapsedSeconds();
    if (map::DigestHash(read.blocks()) != map::DigestHash(store.blocks())) throw std::runtime_error("the snapshot read back differs");
    fs::remove(snapshot);

    // The server in a child process, fed what frontel-tsdf would send.
    const pid_t server = bench::ForkMapServer(system, params, building.deltas, kBlockSizeM,
                                              map_block_t::LAYOUT_COMPACT16, 1 << 18, "bench_scale-server");
    Bus bus(system.EffectiveLcmUrl());
    const int64_t version = static_cast<int64_t>(building.deltas.size());
    const bool up = bench::WaitForMapVersion(bus, system, version, 600.0);
    if (up) {
      r.rss_mb = static_cast<double>(PrivateResidentBytes(server)) / 1e6;
      std::fprintf(stderr, "bench_scale: syncing a new replica\n");
      r.sync = SyncReplica(bus, system, version, r.elements, /*rebuild=*/true);
      if (Loss(loss)) {
        std::fprintf(stderr, "bench_scale: syncing with %.0f %% loss\n", loss);
        r.lossy = SyncReplica(bus, system, version, r.elements, /*rebuild=*/false);
        Loss(0);
      }
    }
    kill(server, SIGTERM);
    waitpid(server, nullptr, 0);
    if (!up || !r.sync.ok || (loss > 0 && !r.lossy.ok)) {
      std::fprintf(stderr, "bench_scale: sync failed at %lld elements (server up %d, sync %d, lossy %d)\n",
                   static_cast<long long>(r.elements), up, r.sync.ok, r.lossy.ok);
      Loss(0);
      return 1;
    }

    // SRP on what the replica holds, the 960 views around the first box.
    // The fastest of `repeat` runs, wall and process CPU time (the machine is shared).
    std::fprintf(stderr, "bench_scale: SRP, 960 views\n");
    const std::vector<scorer::View> views = ViewsAround({BoxCentre(building.rooms.front())});
    for (int run = 0; run < repeat; ++run) {
      scorer::CpuSplatter::CullStats stats;
      const double cpu0 = ProcessCpuSeconds();
      watch.Restart();
      splatter.Score(r.sync.blocks, views, options, &stats);
      const double wall = watch.ElapsedSeconds(), cpu = ProcessCpuSeconds() - cpu0;
      if (run == 0 || wall < r.srp_s) r.srp_s = wall;
      if (run == 0 || cpu < r.srp_cpu_s) r.srp_cpu_s = cpu;
      r.srp_stats = stats;
    }
    last_blocks = std::move(r.sync.blocks);
    last_rooms = building.rooms;
    r.sync.blocks.clear();
    records.push_back(std::move(r));
  }
  fs::remove_all(scratch);

  // Several POIs (one per room, the boxes), their views split over shards.
  std::vector<MultiPoi> multi;
  std::vector<int> pois_done;
  for (double p : pois_list) {
    // A map of fewer rooms has fewer boxes: each count once.
    const int pois = std::min(static_cast<int>(p), static_cast<int>(last_rooms.size()));
    if (std::find(pois_done.begin(), pois_done.end(), pois) != pois_done.end()) continue;
    pois_done.push_back(pois);
    std::vector<Eigen::Vector3d> centres;
    for (int i = 0; i < pois; ++i) centres.push_back(BoxCentre(last_rooms[static_cast<size_t>(i)]));
    const std::vector<scorer::View> views = ViewsAround(centres);
    for (double s : shards_list) {
      MultiPoi m;
      m.pois = pois;
      m.shards = static_cast<int>(s);
      m.views = views.size();
      std::fprintf(stderr, "bench_scale: %d POIs, %d shards\n", m.pois, m.shards);
      std::vector<std::vector<int32_t>> indices;
      std::vector<std::vector<float>> answers;
      for (int shard = 0; shard < m.shards; ++shard) {
        indices.push_back(scorer::ShardViews(views, shard, m.shards));
        std::vector<scorer::View> mine;
        for (int32_t v : indices.back()) mine.push_back(views[static_cast<size_t>(v)]);
        Stopwatch watch;
        answers.push_back(splatter.Score(last_blocks, mine, options));
        m.shard_s.push_back(watch.ElapsedSeconds());
      }
      // The executive's merge: every shard's gains into the request's order.
      Stopwatch watch;
      std::vector<float> gains(views.size(), -1.0f);
      for (size_t shard = 0; shard < answers.size(); ++shard) {
        for (size_t i = 0; i < answers[shard].size(); ++i) {
          gains[static_cast<size_t>(indices[shard][i])] = answers[shard][i];
        }
      }
      m.merge_s = watch.ElapsedSeconds();
      if (std::count(gains.begin(), gains.end(), -1.0f) != 0) throw std::runtime_error("a view no shard scored");
      multi.push_back(std::move(m));
    }
  }

  std::ostringstream json;
  json.precision(6);
  json << "{\n  \"records\": [\n";
  for (size_t i = 0; i < records.size(); ++i) {
    const Record& r = records[i];
    json << "    {\"elements\": " << r.elements << ", \"blocks\": " << r.blocks << ", \"rooms\": " << r.rooms
         << ", \"bytes_per_element_full\": " << r.bytes_full << ", \"bytes_per_element_compact\": " << r.bytes_compact
         << ", \"server_rss_mb\": " << r.rss_mb << ", \"snapshot_write_s\": " << r.snapshot_write_s
         << ", \"snapshot_read_s\": " << r.snapshot_read_s << ", \"snapshot_mb\": " << r.snapshot_mb
         << ", \"sync_s\": " << r.sync.seconds << ", \"sync_mb\": " << r.sync.stats.bytes_received / 1e6
         << ", \"sync_mb_per_s\": " << r.sync.stats.bytes_received / 1e6 / r.sync.seconds
         << ", \"sync_resends\": " << r.sync.stats.resends << ", \"sync_repairs\": " << r.sync.stats.repairs;
    if (loss > 0) {
      json << ", \"sync_lossy_s\": " << r.lossy.seconds
           << ", \"sync_lossy_mb_per_s\": " << r.lossy.stats.bytes_received / 1e6 / r.lossy.seconds
           << ", \"sync_lossy_resends\": " << r.lossy.stats.resends
           << ", \"sync_lossy_repairs\": " << r.lossy.stats.repairs;
    } else {
      json << ", \"sync_lossy_s\": null, \"sync_lossy_mb_per_s\": null";
    }
    json << ", \"replica_rebuild_s\": " << r.sync.rebuild_s << ", \"srp_960_views_s\": " << r.srp_s
         << ", \"srp_960_views_cpu_s\": " << r.srp_cpu_s
         << ", \"srp_blocks_drawn\": " << r.srp_stats.blocks_drawn
         << ", \"srp_blocks_culled\": " << r.srp_stats.blocks_culled << "}" << (i + 1 < records.size() ? "," : "")
         << "\n";
  }
  json << "  ],\n  \"srp_growth_first_to_last\": " << records.back().srp_s / records.front().srp_s << ",\n"
       << "  \"srp_cpu_growth_first_to_last\": " << records.back().srp_cpu_s / records.front().srp_cpu_s << ",\n"
       << "  \"srp_repeat\": " << repeat << ",\n";
  json << "  \"multi_poi\": [\n";
  for (size_t i = 0; i < multi.size(); ++i) {
    const MultiPoi& m = multi[i];
    double max_s = 0, sum_s = 0;
    json << "    {\"pois\": " << m.pois << ", \"shards\": " << m.shards << ", \"views\": " << m.views
         << ", \"shard_s\": [";
    for (size_t s = 0; s < m.shard_s.size(); ++s) {
      json << (s ? ", " : "") << m.shard_s[s];
      max_s = std::max(max_s, m.shard_s[s]);
      sum_s += m.shard_s[s];
    }
    json << "], \"max_shard_s\": " << max_s << ", \"sum_shard_s\": " << sum_s << ", \"merge_s\": " << m.merge_s
         << ", \"predicted_s\": " << max_s + m.merge_s << "}" << (i + 1 < multi.size() ? "," : "") << "\n";
  }
  json << "  ],\n"
       << "  \"multi_poi_map_elements\": " << records.back().elements << ",\n"
       << "  \"loss_percent\": " << loss << ",\n"
       << "  \"threads\": " << threads << ",\n"
       << "  \"generator\": \"rooms of 4 x 4 m (floor, two walls with a door, a 1.2 x 0.8 m table, a 0.2 m box on "
          "it), one element per cm^2, 20 % frontels, grown outward room by room; POIs: the boxes\",\n"
       << "  \"transport\": \"udpm loopback in a private network namespace, server and replica in two processes; "
          "loss by nftables numgen on loopback input\",\n"
       << "  \"shards_note\": \"each shard's views scored alone with every thread, one after another: "
          "predicted_s = slowest shard + merge is the time with one host per shard\",\n"
       << "  \"machine\": \"" << bench::Machine() << "\"\n"
       << "}\n";
  return bench::WriteJson(json.str(), out, "bench_scale");
}

}  // namespace
}  // namespace frontel

int main(int argc, char** argv) {
  try {
    return frontel::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_scale: %s\n", e.what());
    return 2;
  }
}
