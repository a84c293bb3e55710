#pragma once
// frontel-scorer on the bus (DESIGN.md §1-2): keeps a replica of Σ/Φ through
// the map sync client and answers SCORE_REQUEST (SRP) for its shard of the
// views with SCORE_RESULT. RCP/RCV requests are frontel-tsdf's and ignored.
//
// A request waits (without blocking the bus) until the replica holds a map
// version >= min_map_version and no sync round is running; past
// max_wait_s it is answered STATUS_FAILED with the reason. A malformed
// request is answered STATUS_REJECTED with the reason; a repeated
// request_id is answered from the ReplyCache without scoring again.

#include <cstdint>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/request.h"
#include "frontel/common/config_checks.h"
#include "frontel/common/system_config.h"
#include "frontel/map/map_node.h"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/scorer/block_cull.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/gl_splatter.h"
#include "frontel/scorer/map_disks.h"
#include "frontel/scorer/score_backend.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// services.frontel-scorer.report_renders: `frontel-scorer report-renders`
/// (render_follower.h), not the scoring service.
struct RenderFollowerParams {
  int map_width = 480;  ///< map_<i>.png, pixels
  int map_height = 360;
  int threads = 1;      ///< cpu splatter threads (0: one per hardware thread); few, as the scoring runs beside

  template <class V>
  void Visit(V& v) {
    v("map_width", map_width, "map picture width, pixels", config::InRange<int>(16, 4096));
    v("map_height", map_height, "map picture height, pixels", config::InRange<int>(16, 4096));
    v("threads", threads, "cpu splatter threads, 0: one per hardware thread", config::InRange<int>(0, 1024));
  }
};

/// services.frontel-scorer in config/system.yaml.
struct ScorerParams {
  int shard_index = 0;  ///< this scorer answers views with index mod num_shards == shard_index
  int num_shards = 1;
  std::string backend = "cpu";  ///< renderer: cpu, gl, or auto (gl on a hardware GPU, else cpu)
  int threads = 0;              ///< cpu splatter threads, 0: one per hardware thread
  GlSplatterParams gl;          ///< the gl backend
  bool culling = true;          ///< skip blocks a view cannot see or count (BlockCuller), occlusion culling
  double cull_cell_m = 0.125;   ///< map blocks split into cells this size for culling, m (0: whole blocks)
  bool roll_sharing = true;     ///< cpu: render the rolls of one viewpoint once (README: ~1% of per roll)
  double lod_distance_m = 0;    ///< cpu: cells deeper than this drawn from merged disks (an approximation; 0: off)
  double lod_merge_m = 0.006;   ///< cpu, with lod_distance_m: disks merged per cube of this edge, m
  double max_wait_s = 5.0;      ///< wait this long for min_map_version before STATUS_FAILED, s
  int max_views = 100000;       ///< larger requests are rejected
  int reply_cache_size = 64;    ///< answers kept for repeated request ids
  map::SyncClientParams sync;
  RenderFollowerParams report_renders;  ///< frontel-scorer report-renders only

  template <class V>
  void Visit(V& v) {
    v("shard_index", shard_index, "this scorer answers the views with index mod num_shards == shard_index",
      config::InRange<int>(0, 1023));
    v("num_shards", num_shards, "scorers sharing each request", config::InRange<int>(1, 1024));
    v("backend", backend, "renderer backend: cpu, gl, or auto (gl when EGL gives a hardware GPU, else cpu)",
      config::OneOf({"cpu", "gl", "auto"}));
    v("threads", threads, "cpu splatter threads, 0: one per hardware thread", config::InRange<int>(0, 1024));
    v("gl", gl, "gl backend (backend gl or auto)");
    v("culling", culling,
      "skip map blocks outside a view's frustum, range and counted region, and (cpu) hidden ones");
    v("cull_cell_m", cull_cell_m, "map blocks are split into cells of this edge for culling, m (0: whole blocks)",
      config::InRange<double>(0, 100));
    v("roll_sharing", roll_sharing,
      "cpu: render views sharing centre and optical axis (the rolls of a viewpoint) once");
    v("lod_distance_m", lod_distance_m,
      "cpu: cells wholly deeper than this are drawn from merged disks (level of detail, an approximation: "
      "README), m; 0: off",
      config::InRange<double>(0, 1000));
    v("lod_merge_m", lod_merge_m, "cpu, with lod_distance_m: the disks of a cell merged per cube of this edge, m",
      config::InRange<double>(1e-4, 1));
    v("max_wait_s", max_wait_s, "wait this long for the request's map version, s",
      config::Positive<double>());
    v("max_views", max_views, "most views a request may carry", config::InRange<int>(1, 10000000));
    v("reply_cache_size", reply_cache_size, "answers kept for repeated request ids",
      config::InRange<int>(1, 100000));
    v("sync", sync, "map replica sync client");
    v("report_renders", report_renders, "frontel-scorer report-renders: the map and o_ij pictures of a task");
  }

  /// Throws std::invalid_argument when shard_index >= num_shards.
  void Check() const;
};

struct ScorerCounters {
  int64_t requests = 0;  ///< SRP requests received (repeats included)
  int64_t answered = 0;  ///< STATUS_OK results published
  int64_t failed = 0;    ///< STATUS_FAILED (map version never came)
  int64_t rejected = 0;  ///< STATUS_REJECTED (malformed)
  int64_t repeats = 0;   ///< answered from the reply cache
  int64_t ignored = 0;   ///< RCP/RCV (frontel-tsdf's)
  int64_t views_scored = 0;
  int64_t blocks_culled = 0;
  int64_t blocks_drawn = 0;
};

class ScorerService {
 public:
  /// scorer_id: the instance named in SCORE_RESULT and used as the sync client id.
  ScorerService(Bus& bus, const ChannelNames& channels, const ScorerParams& params, std::string scorer_id,
                Heartbeat* heartbeat = nullptr);
  ~ScorerService();
  ScorerService(const ScorerService&) = delete;
  ScorerService& operator=(const ScorerService&) = delete;

  const ScorerCounters& counters() const { return counters_; }
  map::SyncClientNode& sync() { return *sync_; }
  size_t pending() const { return pending_.size(); }
  const std::string& scorer_id() const { return scorer_id_; }
  /// The backend in use, "gl" or "cpu" (auto resolved at construction), as in SCORE_RESULT.backend.
  const std::string& backend() const { return backend_name_; }
  /// The renderer behind it: the GL device description, or "cpu splatter, N threads".
  const std::string& backend_description() const { return backend_description_; }

  /// The replica as disk blocks (refreshed from the changed blocks), in block key order.
  const std::vector<DiskBlock>& Blocks();

  /// "" if the request can be scored, else why not (sizes, NaN, intrinsics).
  static std::string Validate(const score_request_t& request, int max_views);

 private:
  struct Pending {
    score_request_t request;
    double arrived_s = 0;
  };
  void OnRequest(const score_request_t& request);
  void Poll();
  void Answer(const Pending& pending);
  score_result_t MakeResult(const score_request_t& request, int8_t status, const std::string& error) const;
  void Publish(const score_result_t& result);
  /// The heartbeat's counters (read at every beat: an idle replica's version shows too).
  void PutCounters(const Heartbeat::CounterSink& put) const;
  void ChooseBackend();

  Bus& bus_;
  ChannelNames channels_;
  ScorerParams params_;
  std::string scorer_id_;
  Heartbeat* heartbeat_;
  std::unique_ptr<map::SyncClientNode> sync_;
  std::map<map::BlockKey, std::vector<DiskBlock>> replica_;  ///< per map block, its culling cells
  std::set<map::BlockKey> dirty_;
  std::vector<DiskBlock> blocks_;
  bool blocks_stale_ = true;
  int64_t blocks_generation_ = 0;  ///< bumped whenever blocks_ is rebuilt (the gl backend's upload key)
  std::string backend_name_, backend_description_;
  std::unique_ptr<ScoreBackend> backend_;  // cpu or gl (ChooseBackend)
  std::vector<Pending> pending_;
  double last_round_s_ = 0;
  ReplyCache<score_result_t> cache_;
  ScorerCounters counters_;
  Bus::SubscriptionId subscription_;
  Bus::TimerId poll_timer_;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the fields above
};

}  // namespace frontel::scorer
