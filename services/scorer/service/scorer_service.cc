#include "services/scorer/service/scorer_service.h"

#include <algorithm>

#include <chrono>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/scorer/level_of_detail.h"

namespace frontel::scorer {
namespace {

constexpr double kPollPeriodS = 0.01;
constexpr double kResyncPeriodS = 0.1;  // a waiting request asks for a newer map this often
constexpr int64_t kMaxPixels = 4096 * 4096;

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

}  // namespace

void ScorerParams::Check() const {
  if (shard_index >= num_shards) {
    throw std::invalid_argument("services.frontel-scorer.shard_index " + std::to_string(shard_index) +
                                " must be below num_shards " + std::to_string(num_shards));
  }
}

ScorerService::ScorerService(Bus& bus, const ChannelNames& channels, const ScorerParams& params,
                             std::string scorer_id, Heartbeat* heartbeat)
    : bus_(bus),
      channels_(channels),
      params_(params),
      scorer_id_(std::move(scorer_id)),
      heartbeat_(heartbeat),
      cache_(static_cast<size_t>(params.reply_cache_size)) {
  params_.Check();
  ChooseBackend();
  sync_ = std::make_unique<map::SyncClientNode>(bus_, channels_, params_.sync, scorer_id_);
  sync_->client().on_block_changed = [this](const map::BlockKey& key) {
    dirty_.insert(key);
    blocks_stale_ = true;
  };
  subscription_ = bus_.Subscribe<score_request_t>(
      channels_.score_request, [this](const score_request_t& m, const MessageInfo&) { OnRequest(m); });
  poll_timer_ = bus_.AddTimer(kPollPeriodS, [this] { Poll(); });
  sync_->RequestUpdate();
  if (heartbeat_ != nullptr) {
    counters_registration_ =
        heartbeat_->AddCounters([this](const Heartbeat::CounterSink& put) { PutCounters(put); });
  }
}

void ScorerService::ChooseBackend() {
  if (params_.backend != "cpu") {
#ifdef FRONTEL_SCORER_WITH_GL
    GlSplatterParams gl_params = params_.gl;
    // auto takes a hardware GPU only; backend gl may run on llvmpipe if allowed.
    if (params_.backend == "auto") gl_params.allow_software = false;
    try {
      auto gl = std::make_shared<GlSplatter>(PaperVirtualCamera(), gl_params);
      if (params_.backend == "gl" || gl->hardware()) {
        backend_ = MakeGlBackend(std::move(gl), GlSplatter::ScoreOptions{params_.culling, params_.roll_sharing});
      } else {
        FRONTEL_LOG(Info) << "backend auto: " << gl->device_description()
                          << " is a software renderer, using cpu";
      }
    } catch (const std::exception& e) {
      if (params_.backend == "gl") throw;
      FRONTEL_LOG(Info) << "backend auto: no hardware GL (" << e.what() << "), using cpu";
    }
#else
    if (params_.backend == "gl") {
      throw std::invalid_argument(
          "services.frontel-scorer.backend gl: this build has no GL (FRONTEL_WITH_GL off)");
    }
    FRONTEL_LOG(Info) << "backend auto: built without GL, using cpu";
#endif
  }
  if (!backend_) {
    backend_ = MakeCpuBackend(params_.threads, CpuSplatter::ScoreOptions{params_.culling, params_.roll_sharing, true, params_.lod_distance_m});
  }
  backend_name_ = backend_->name();
  backend_description_ = backend_->description();
  FRONTEL_LOG(Info) << "backend " << backend_name_ << " (configured " << params_.backend
                    << "): " << backend_description_;
}

ScorerService::~ScorerService() {
  bus_.Unsubscribe(subscription_);
  bus_.CancelTimer(poll_timer_);
  sync_->client().on_block_changed = nullptr;
}

const std::vector<DiskBlock>& ScorerService::Blocks() {
  if (!blocks_stale_) return blocks_;
  const auto& replica = sync_->client().blocks();
  for (const auto& key : dirty_) {
    const auto it = replica.find(key);
    if (it == replica.end() || it->second.empty()) {
      replica_.erase(key);
      continue;
    }
    replica_[key] = SplitIntoCells(DiskBlockOf(key, it->second), params_.cull_cell_m);
    if (params_.lod_distance_m > 0) {
      for (DiskBlock& cell : replica_[key]) BuildLevelOfDetail(&cell, params_.lod_merge_m);
    }
  }
  dirty_.clear();
  blocks_.clear();
  for (const auto& [key, cells] : replica_) blocks_.insert(blocks_.end(), cells.begin(), cells.end());
  blocks_stale_ = false;
  ++blocks_generation_;
  return blocks_;
}

std::string ScorerService::Validate(const score_request_t& r, int max_views) {
  if (r.num_views < 0) return "num_views " + std::to_string(r.num_views) + " is negative";
  if (r.num_views > max_views) {
    return "num_views " + std::to_string(r.num_views) + " exceeds max_views " + std::to_string(max_views);
  }
  try {
    CameraFromLcm(r.intrinsics);
  } catch (const std::exception& e) {
    return std::string("bad intrinsics: ") + e.what();
  }
  if (static_cast<int64_t>(r.intrinsics.width) * r.intrinsics.height > kMaxPixels) {
    return "intrinsics " + std::to_string(r.intrinsics.width) + "x" + std::to_string(r.intrinsics.height) +
           " exceed " + std::to_string(kMaxPixels) + " pixels";
  }
  try {
    ScoringViewsFromLcm(r);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

score_result_t ScorerService::MakeResult(const score_request_t& request, int8_t status,
                                         const std::string& error) const {
  score_result_t result{};
  result.request_id = request.request_id;
  result.scorer_id = scorer_id_;
  result.method = request.method;
  result.backend = backend_name_;
  result.shard_index = params_.shard_index;
  result.num_shards = params_.num_shards;
  result.map_version = sync_->client().synced_version();
  result.status = status;
  result.error = error;
  result.num_views = 0;
  result.num_phases = 0;
  return result;
}

void ScorerService::Publish(const score_result_t& result) {
  score_result_t out = result;
  out.utime = NowUtime();
  bus_.Publish(channels_.score_result, out);
}

void ScorerService::OnRequest(const score_request_t& request) {
  if (request.method == score_request_t::METHOD_RCP || request.method == score_request_t::METHOD_RCV ||
      request.method == score_request_t::METHOD_ORACLE) {
    ++counters_.ignored;  // frontel-tsdf answers RCP/RCV, frontel-eval the oracle
    return;
  }
  ++counters_.requests;
  if (const score_result_t* cached = cache_.Find(request.request_id)) {
    ++counters_.repeats;
    Publish(*cached);
    return;
  }
  for (const auto& p : pending_) {
    if (p.request.request_id == request.request_id) {
      ++counters_.repeats;  // still waiting for its map version: answered once, when it comes
      return;
    }
  }
  std::string why = request.method == score_request_t::METHOD_SRP
                        ? Validate(request, params_.max_views)
                        : "unknown method " + std::to_string(request.method);
  if (!why.empty()) {
    ++counters_.rejected;
    bus_.CountBad(channels_.score_request + ": request " + std::to_string(request.request_id) + ": " + why);
    score_result_t result = MakeResult(request, score_result_t::STATUS_REJECTED, why);
    cache_.Store(request.request_id, result);
    Publish(result);
    return;
  }
  pending_.push_back({request, MonotonicSeconds()});
  Poll();
}

void ScorerService::Poll() {
  if (pending_.empty()) return;
  const map::SyncClient& client = sync_->client();
  const double now = MonotonicSeconds();
  std::vector<Pending> waiting;
  for (auto& p : pending_) {
    if (client.synced_version() >= p.request.min_map_version && !client.syncing()) {
      Answer(p);
    } else if (now - p.arrived_s > params_.max_wait_s) {
      std::ostringstream why;
      why << "map version " << p.request.min_map_version << " not reached within " << params_.max_wait_s
          << " s (replica at " << client.synced_version() << ", server at " << sync_->server_version() << ")";
      ++counters_.failed;
      FRONTEL_LOG(Warn) << "request " << p.request.request_id << ": " << why.str();
      Publish(MakeResult(p.request, score_result_t::STATUS_FAILED,
                         why.str()));  // not cached: a retry may succeed
    } else {
      waiting.push_back(std::move(p));
    }
  }
  pending_ = std::move(waiting);
  if (!pending_.empty() && !client.syncing() && now - last_round_s_ > kResyncPeriodS) {
    last_round_s_ = now;
    sync_->RequestUpdate();
  }
}

void ScorerService::Answer(const Pending& pending) {
  const score_request_t& request = pending.request;
  score_result_t result;
  try {
    const double start_s = MonotonicSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    const std::vector<DiskBlock>& blocks = Blocks();
    const PinholeCamera camera = CameraFromLcm(request.intrinsics);
    const std::vector<View> all = ScoringViewsFromLcm(request);
    std::vector<int32_t> indices = ShardViews(all, params_.shard_index, params_.num_shards);
    std::vector<View> views;
    views.reserve(indices.size());
    for (const int32_t v : indices) views.push_back(all[static_cast<size_t>(v)]);
    const auto t1 = std::chrono::steady_clock::now();
    const float sync_s = static_cast<float>(start_s - pending.arrived_s + Seconds(t0, t1));
    result = MakeResult(request, score_result_t::STATUS_OK, "");
    BackendRun run;
    result.gains = backend_->Score(blocks, views, camera, blocks_generation_, &run);
    result.phase_names = {"sync"};
    result.phase_seconds = {sync_s};
    for (const auto& [name, seconds] : run.phase_s) {
      result.phase_names.push_back(name);
      result.phase_seconds.push_back(static_cast<float>(seconds));
    }
    counters_.blocks_culled += run.blocks_culled;
    counters_.blocks_drawn += run.blocks_drawn;
    result.num_views = static_cast<int32_t>(result.gains.size());
    result.view_indices = std::move(indices);
    result.num_phases = static_cast<int32_t>(result.phase_names.size());
    counters_.views_scored += result.num_views;
    ++counters_.answered;
  } catch (const std::exception& e) {
    ++counters_.failed;
    FRONTEL_LOG(Error) << "request " << request.request_id << ": scoring failed: " << e.what();
    Publish(MakeResult(request, score_result_t::STATUS_FAILED, std::string("scoring failed: ") + e.what()));
    return;
  }
  cache_.Store(request.request_id, result);
  Publish(result);
}

void ScorerService::PutCounters(const Heartbeat::CounterSink& put) const {
  const auto& c = counters_;
  put("requests", c.requests);
  put("answered", c.answered);
  put("failed", c.failed);
  put("rejected", c.rejected);
  put("repeats", c.repeats);
  put("ignored", c.ignored);
  put("pending", static_cast<int64_t>(pending_.size()));
  put("views_scored", c.views_scored);
  put("blocks_culled", c.blocks_culled);
  put("blocks_drawn", c.blocks_drawn);
  const auto& client = sync_->client();
  put("map_version", client.synced_version());
  put("map_digest", map::DigestCounter(client.synced_digest_hash()));
  const auto counts = client.Counts();
  put("surfels", counts.surfels);
  put("frontels", counts.frontels);
  put("sync_resends", client.stats().resends);
  put("sync_rejected", client.stats().rejected);
}

}  // namespace frontel::scorer
