#include "frontel/bus/map_codec.h"
#include "services/tsdf/service/tsdf_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <iomanip>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "frontel/map_model/map_store.h"
#include "frontel/tsdf/collision_map.h"
#include "frontel/tsdf/ray_cast.h"
#include "frontel/tsdf/map_delta.h"

namespace frontel::tsdf {
namespace {

double Seconds(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

std::string CheckPoi(const poi_t& poi, size_t i, const VolumeParams& volume) {
  const std::string where = "poi " + std::to_string(i) + " (" + poi.name + ")";
  try {
    TsdfFusion::CheckPosition(volume, Eigen::Vector3d(poi.center_W[0], poi.center_W[1], poi.center_W[2]), "centre");
  } catch (const std::invalid_argument& e) {
    return where + ": " + e.what();
  }
  if (!std::isfinite(poi.radius_m) || poi.radius_m <= 0 || poi.radius_m > 100) {
    return where + ": radius must be in (0, 100] m";
  }
  return "";
}

double CheckedBlockSize(double block_m) {
  // The element map needs at least 1 mm (keys within 1e4 m fit in int32).
  if (!(block_m >= 1e-3) || !std::isfinite(block_m)) {
    throw std::invalid_argument("TsdfService: delta_block_size_m must be at least 1 mm");
  }
  return block_m;
}

/// "[x y z]" to 9 digits.
std::string Point(const Eigen::Vector3d& p) {
  std::ostringstream out;
  out.precision(9);
  out << "[" << p.x() << " " << p.y() << " " << p.z() << "]";
  return out.str();
}

}  // namespace

TsdfService::TsdfService(Bus& bus, const ChannelNames& channels, const TsdfParams& params, Heartbeat& heartbeat)
    : bus_(bus),
      channels_(channels),
      params_(params),
      layout_(params.delta_layout == "float32" ? map_block_t::LAYOUT_FLOAT32 : map_block_t::LAYOUT_COMPACT16),
      heartbeat_(heartbeat),
      fusion_(params.volume, params.initial_center_W, CheckedBlockSize(params.delta_block_size_m)),
      next_delta_id_(std::max<int64_t>(NowUtime(), 1)) {
  params_.ray_cast.Validate();
  subscriptions_.push_back(bus_.Subscribe<depth_frame_t>(
      channels_.depth_frame, [this](const depth_frame_t& m, const MessageInfo&) { OnDepthFrame(m); }));
  subscriptions_.push_back(bus_.Subscribe<poi_init_t>(
      channels_.poi_init, [this](const poi_init_t& m, const MessageInfo&) { OnPoiInit(m); }));
  subscriptions_.push_back(bus_.Subscribe<observe_t>(
      channels_.observe, [this](const observe_t& m, const MessageInfo&) { OnObserve(m); }));
  subscriptions_.push_back(bus_.Subscribe<score_request_t>(
      channels_.score_request, [this](const score_request_t& m, const MessageInfo&) { OnScoreRequest(m); }));
  subscriptions_.push_back(bus_.Subscribe<map_status_t>(
      channels_.map_status, [this](const map_status_t& m, const MessageInfo&) { OnMapStatus(m); }));
  resend_timer_ = bus_.AddTimer(std::min(0.25, params_.delta_resend_period_s), [this] { Resend(); });
  counters_registration_ =
      heartbeat_.AddCounters([this](const Heartbeat::CounterSink& put) { PutCounters(put); });
  if (!params_.checkpoint.dir.empty()) {
    checkpointer_ = std::make_unique<TsdfCheckpointer>(params_.checkpoint);
    RestoreCheckpoint();
  }
  // What was sent before a restart is what the restored store holds.
  ResetTracker();
  // Where the volume stands (restored or initial) and the grid it moves on.
  PublishStatus(false);
  status_timer_ = bus_.AddTimer(
      params_.status_period_s, [this] { PublishStatus(false); }, params_.status_period_s);
}

TsdfService::~TsdfService() {
  for (auto id : subscriptions_) bus_.Unsubscribe(id);
  bus_.CancelTimer(resend_timer_);
  bus_.CancelTimer(status_timer_);
}

double TsdfService::Now() const { return now_s_ ? now_s_() : MonotonicSeconds(); }

void TsdfService::PublishStatus(bool only_if_moved) {
  const Eigen::Vector3i& origin = fusion_.volume().origin_k();
  if (only_if_moved && origin == announced_origin_k_) return;
  const VolumeGrid grid = fusion_.grid();
  tsdf_status_t status{};
  status.utime = NowUtime();
  status.tsdf_id = heartbeat_.instance();
  status.resolution = grid.voxels;
  status.voxel_m = grid.voxel_m;
  status.snap_voxels = grid.snap_voxels;
  const Eigen::Vector3d center = grid.CenterOf(origin);
  for (int i = 0; i < 3; ++i) {
    status.origin_k[i] = origin[i];
    status.center_W[i] = center[i];
  }
  status.moves = fusion_.stats().shifts;
  bus_.Publish(channels_.tsdf_status, status);
  announced_origin_k_ = origin;
}

void TsdfService::OnDepthFrame(const depth_frame_t& frame) {
  ++received_;
  try {
    ValidateDepthFrame(frame);
    TsdfFusion::CheckPosition(params_.volume,
                              Eigen::Vector3d(frame.X_WC.position[0], frame.X_WC.position[1], frame.X_WC.position[2]),
                              "camera position X_WC");
  } catch (const std::invalid_argument& e) {
    ++bad_frames_;
    bus_.CountBad(channels_.depth_frame + ": frame " + std::to_string(frame.frame_id) + ": " + e.what());
    return;
  }
  ++Tally(frame.arm_at_rest).received;
  if (!params_.fuse_idle_frames && frame.arm_at_rest && observes_.empty()) {
    ++idle_skipped_;
    ++Tally(true).skipped;
    return;
  }
  frames_.push_back(frame);
  while (static_cast<int>(frames_.size()) > params_.max_pending_frames) {
    ++Tally(frames_.front().arm_at_rest).dropped;
    frames_.pop_front();
    ++dropped_stale_;
    bus_.CountDropped(1, channels_.depth_frame + ": stale frame dropped (fusion is behind)");
  }
}

void TsdfService::Fuse(const depth_frame_t& frame) {
  const double wall0 = MonotonicSeconds();
  const double cpu0 = ProcessCpuSeconds();
  PinholeCamera camera = CameraFromLcm(frame.image.intrinsics);
  camera.min_range_m = std::max(camera.min_range_m, params_.min_depth_m);
  camera.max_range_m = std::min(camera.max_range_m, params_.max_depth_m);
  if (!(camera.max_range_m > camera.min_range_m)) {
    throw std::invalid_argument("frame " + std::to_string(frame.frame_id) +
                                ": no depth range left between the camera's and the params'");
  }
  const cv::Mat depth = DepthToMetres(DecodeDepth(frame.image), frame.image.depth_unit_m);
  std::vector<ElementDelta> shift_deltas;
  changed_since_checkpoint_ = true;
  const int shifts_before = fusion_.stats().shifts;
  const double shift_ms_before = fusion_.stats().total_shift_ms;
  fusion_.Integrate(depth, camera, PoseFromLcm(frame.X_WC), &shift_deltas);
  ++fused_;
  FrameTally& tally = Tally(frame.arm_at_rest);
  ++tally.fused;
  tally.fuse_wall_s += MonotonicSeconds() - wall0;
  tally.fuse_cpu_s += ProcessCpuSeconds() - cpu0;
  tally.shifts += fusion_.stats().shifts - shifts_before;
  tally.shift_wall_s += 1e-3 * (fusion_.stats().total_shift_ms - shift_ms_before);
  // KinFu LS: the extraction before a shift goes out at once.
  if (fusion_.stats().shifts != shifts_before) {
    shifts_reported_ += fusion_.stats().shifts - shifts_before;
    const FusionStats& s = fusion_.stats();
    FRONTEL_LOG(Info) << "frame " << frame.frame_id << ": volume shifted in " << std::fixed << std::setprecision(1)
                      << s.last_extraction_ms + s.last_shift_ms << " ms (CPU "
                      << s.last_extraction_cpu_ms + s.last_shift_cpu_ms << "): extraction " << s.last_extraction_ms
                      << ", out " << s.last_shift_out_ms << ", move " << s.last_shift_move_ms << ", in "
                      << s.last_shift_in_ms << "; point cloud " << fusion_.cloud_size() << " voxels";
    const double publish0 = MonotonicSeconds();
    if (!shift_deltas.empty()) PublishDelta(shift_deltas);
    PublishStatus(true);
    FRONTEL_LOG(Info) << "frame " << frame.frame_id << ": the shift's delta published in " << std::fixed
                      << std::setprecision(1) << 1e3 * (MonotonicSeconds() - publish0) << " ms";
  }
  if (!observes_.empty()) {
    ActiveObserve& active = observes_.front();
    const bool counts = frame.arm_at_rest && (active.request.after_utime == 0 ||
                                              frame.image.sensor_utime > active.request.after_utime);
    if (counts) ++active.frames;
  }
}

bool TsdfService::Pump() {
  bool worked = false;
  if (!frames_.empty()) {
    const depth_frame_t frame = std::move(frames_.front());
    frames_.pop_front();
    worked = true;
    try {
      // At rest with no OBSERVE waiting any more (it took its frames while
      // this one queued, e.g. behind a shift): the same view again, skipped
      // as it would have been on arrival.
      if (!params_.fuse_idle_frames && frame.arm_at_rest && observes_.empty()) {
        ++idle_skipped_;
        ++Tally(true).skipped;
      } else {
        Fuse(frame);
      }
    } catch (const std::exception& e) {
      ++fuse_errors_;
      bus_.CountBad(channels_.depth_frame + ": " + e.what());
    }
  }
  if (!observes_.empty()) {
    const ActiveObserve& active = observes_.front();
    if (active.frames >= active.request.num_frames) {
      FinishObserve(false);
      worked = true;
    } else if (Now() - active.started_s > params_.observe_timeout_s) {
      FinishObserve(true);
      worked = true;
    }
  }
  if (checkpointer_ && changed_since_checkpoint_ && observes_.empty() &&
      MonotonicSeconds() - last_checkpoint_s_ >= params_.checkpoint.period_s) {
    Checkpoint("periodic");
  }
  return worked;
}

void TsdfService::Run(const std::function<bool()>& stop) {
  while (!stop()) {
    bus_.SpinOnce(frames_.empty() && observes_.empty() ? 0.1 : 0.0);
    // Take everything that waits (stale frames fall out of the bounded queue), then fuse one.
    for (int i = 0; i < 10000 && bus_.SpinOnce(0.0); ++i) {
    }
    // BUSY while an OBSERVE runs (not per frame: a state change publishes a heartbeat).
    heartbeat_.SetState(observes_.empty() ? heartbeat_t::STATE_READY : heartbeat_t::STATE_BUSY);
    Pump();
  }
  // Incremental even where a full one is due: a stop has the deputy's
  // stop_time_allowed (config/procman: 30 s for the tsdf), and a full one at
  // 512³ took 6.5 s of the old 7 s beside the demo; after the next start,
  // its first checkpoint writes the full one that is due.
  if (checkpointer_ && changed_since_checkpoint_) Checkpoint("stop", /*defer_full=*/true);
}

request_ack_t TsdfService::MakeAck(int64_t request_id, int8_t type) const {
  request_ack_t ack{};
  ack.utime = NowUtime();
  ack.request_id = request_id;
  ack.request_type = type;
  ack.responder = heartbeat_.instance();
  ack.status = request_ack_t::STATUS_OK;
  return ack;
}

void TsdfService::Ack(const request_ack_t& ack, bool durable) {
  StoreAck(ack, durable);
  SendAck(ack);
}

void TsdfService::StoreAck(const request_ack_t& ack, bool durable) {
  acks_.Store(ack.request_id, ack);
  // The state the ack reports, and the ack itself (a retry after a restart
  // is answered from the cache), reach the disk before the ack goes out.
  if (durable && checkpointer_)
    Checkpoint(ack.request_type == request_ack_t::REQUEST_POI_INIT ? "POI_INIT" : "OBSERVE");
}

void TsdfService::SendAck(const request_ack_t& ack) {
  bus_.Publish(channels_.tsdf_ack, ack);
  ++acks_sent_;
  if (ack.status == request_ack_t::STATUS_REJECTED) ++requests_rejected_;
}

void TsdfService::OnPoiInit(const poi_init_t& request) {
  if (const request_ack_t* cached = acks_.Find(request.request_id)) {
    request_ack_t again = *cached;
    again.utime = NowUtime();
    bus_.Publish(channels_.tsdf_ack, again);
    ++acks_repeated_;
    return;
  }
  request_ack_t ack = MakeAck(request.request_id, request_ack_t::REQUEST_POI_INIT);
  std::string error = request.num_pois < 1 ? "no POIs" : "";
  for (size_t i = 0; error.empty() && i < request.pois.size(); ++i) {
    error = CheckPoi(request.pois[i], i, params_.volume);
  }
  if (!error.empty()) {
    ack.status = request_ack_t::STATUS_REJECTED;
    ack.error = "POI_INIT " + std::to_string(request.request_id) + ": " + error;
    FRONTEL_LOG(Warn) << ack.error;
    Ack(ack);
    return;
  }
  std::vector<Poi> pois;
  for (const poi_t& p : request.pois) pois.push_back(PoiFromLcm(p));
  changed_since_checkpoint_ = true;
  const std::vector<ElementDelta> deltas = fusion_.InitPois(pois);
  pois_ = pois;
  ack.delta_id = PublishDelta(deltas);
  ack.unknown_voxels_in_pois = fusion_.UnknownInPois(pois_);
  FRONTEL_LOG(Info) << "POI_INIT " << request.request_id << ": " << pois.size() << " POIs cleared, delta "
                    << ack.delta_id << ", " << ack.unknown_voxels_in_pois << " unknown voxels in the POIs";
  Ack(ack, /*durable=*/true);
}

void TsdfService::OnObserve(const observe_t& request) {
  if (const request_ack_t* cached = acks_.Find(request.request_id)) {
    if (last_collision_map_ && last_collision_map_->observe_request_id == request.request_id) {
      last_collision_map_->utime = NowUtime();
      bus_.Publish(channels_.collision_map, *last_collision_map_);
      ++collision_maps_repeated_;
    }
    request_ack_t again = *cached;
    again.utime = NowUtime();
    bus_.Publish(channels_.tsdf_ack, again);
    ++acks_repeated_;
    return;
  }
  for (const ActiveObserve& a : observes_) {
    if (a.request.request_id == request.request_id) return;  // a retry of one in progress: its ack will come
  }
  if (request.num_frames < 0 || request.num_frames > 100000) {
    request_ack_t ack = MakeAck(request.request_id, request_ack_t::REQUEST_OBSERVE);
    ack.status = request_ack_t::STATUS_REJECTED;
    ack.error = "OBSERVE " + std::to_string(request.request_id) + ": num_frames " +
                std::to_string(request.num_frames) + " not in [0, 100000]";
    FRONTEL_LOG(Warn) << ack.error;
    Ack(ack);
    return;
  }
  const Eigen::Vector3d center(request.volume_center_W[0], request.volume_center_W[1], request.volume_center_W[2]);
  if (request.recenter) {
    try {
      TsdfFusion::CheckPosition(params_.volume, center, "volume_center_W");
      // The volume the view was scored in is the one this grid gives there
      // (TSDF_STATUS announces it): another centre is a prediction gone wrong.
      const VolumeGrid grid = fusion_.grid();
      if (!grid.IsSnappedCenter(center)) {
        throw std::invalid_argument("volume_center_W " + Point(center) +
                                    " is not a centre of this volume's grid (" + grid.ToString() + ", as " +
                                    channels_.tsdf_status + " announces): centred there the volume is at " +
                                    Point(grid.SnappedCenter(center)));
      }
    } catch (const std::invalid_argument& e) {
      request_ack_t ack = MakeAck(request.request_id, request_ack_t::REQUEST_OBSERVE);
      ack.status = request_ack_t::STATUS_REJECTED;
      ack.error = "OBSERVE " + std::to_string(request.request_id) + ": " + e.what();
      FRONTEL_LOG(Warn) << ack.error;
      Ack(ack);
      return;
    }
  }
  if (observes_.size() >= 16) {
    bus_.CountDropped(1, channels_.observe + ": more than 16 OBSERVE requests waiting");
    return;
  }
  if (request.recenter) {
    // The volume the view was scored with (the executive's prediction), so
    // what the view sees is what its gain counted.
    const Eigen::Vector3d now = fusion_.volume().Center_W();
    if (fusion_.OriginFor(center) != fusion_.volume().origin_k()) {  // compared as the grid snaps them
      changed_since_checkpoint_ = true;
      const std::vector<ElementDelta> deltas = fusion_.ShiftTo(center);
      ++shifts_reported_;
      if (!deltas.empty()) PublishDelta(deltas);
      FRONTEL_LOG(Info) << "OBSERVE " << request.request_id << ": volume re-centred from [" << now.transpose()
                        << "] to [" << fusion_.volume().Center_W().transpose() << "]";
      PublishStatus(true);
    }
  }
  observes_.push_back({request, 0, Now()});
}

namespace {

std::string Describe(const TsdfService::FrameTally& t) {
  std::ostringstream out;
  out << t.received << " received, " << t.fused << " fused, " << t.dropped << " dropped";
  if (t.skipped > 0) out << ", " << t.skipped << " skipped";
  if (t.fused > 0) {
    out << ", " << std::fixed << std::setprecision(1) << 1e3 * t.fuse_wall_s / t.fused << " ms per frame fused (CPU "
        << 1e3 * t.fuse_cpu_s / t.fused << ")";
  }
  if (t.shifts > 0) out << ", " << t.shifts << " shifts in " << 1e3 * t.shift_wall_s << " ms";
  return out.str();
}

}  // namespace

void TsdfService::FinishObserve(bool timed_out) {
  const ActiveObserve active = observes_.front();
  observes_.pop_front();
  last_cycle_ = std::exchange(cycle_, FrameCycle{});
  FRONTEL_LOG(Info) << "OBSERVE " << active.request.request_id << ": frames since the last OBSERVE: moving "
                    << Describe(last_cycle_.moving) << "; at rest " << Describe(last_cycle_.at_rest);
  request_ack_t ack = MakeAck(active.request.request_id, request_ack_t::REQUEST_OBSERVE);
  ack.frames_integrated = active.frames;
  if (timed_out) {
    ack.status = request_ack_t::STATUS_FAILED;
    ack.error = "OBSERVE " + std::to_string(active.request.request_id) + ": only " +
                std::to_string(active.frames) + " of " + std::to_string(active.request.num_frames) +
                " frames at rest after " + std::to_string(params_.observe_timeout_s) + " s";
    ack.unknown_voxels_in_pois = fusion_.UnknownInPois(pois_);
    FRONTEL_LOG(Warn) << ack.error;
    Ack(ack, /*durable=*/true);
    // Only the next OBSERVE's clock starts now.
    if (!observes_.empty()) observes_.front().started_s = Now();
    return;
  }
  // Each phase timed: the executive waits for all of them (and the checkpoint, logged by Checkpoint).
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  changed_since_checkpoint_ = true;
  const ElementDelta delta = fusion_.Observe();
  const auto t1 = Clock::now();
  ack.delta_id = PublishDelta({delta});
  const auto t2 = Clock::now();
  ack.unknown_voxels_in_pois = fusion_.UnknownInPois(pois_);
  const auto t3 = Clock::now();
  // The collision map is built on a thread of its own while the checkpoint
  // is written (both only read the fusion): the ack waits for the longer of
  // the two, not their sum. The map still goes out before the ack.
  const int64_t request_id = active.request.request_id;
  std::future<collision_map_t> building = std::async(std::launch::async, [this, request_id] {
    CollisionMapStats stats;
    const auto tree = BuildCollisionMap(fusion_, params_.collision, &stats);
    const std::string data = SerializeCollisionMap(*tree);
    collision_map_t map{};
    map.observe_request_id = request_id;
    map.resolution_m = params_.collision.cell_m;
    for (int i = 0; i < 3; ++i) {
      map.bounds_min_W[i] = params_.collision.workspace_min_W[i];
      map.bounds_max_W[i] = params_.collision.workspace_max_W[i];
    }
    map.data.assign(data.begin(), data.end());
    map.data_size = static_cast<int32_t>(map.data.size());
    return map;
  });
  StoreAck(ack, /*durable=*/true);  // the ack as it stands, while the map is built
  const auto t4 = Clock::now();
  try {
    collision_map_t map = building.get();
    map.utime = NowUtime();
    bus_.Publish(channels_.collision_map, map);
    last_collision_map_ = std::move(map);
  } catch (const std::exception& e) {
    ack.status = request_ack_t::STATUS_FAILED;
    ack.error = std::string("collision map: ") + e.what();
    FRONTEL_LOG(Error) << "OBSERVE " << request_id << ": " << ack.error;
    StoreAck(ack, /*durable=*/true);
  }
  const auto t5 = Clock::now();
  FRONTEL_LOG(Info) << "OBSERVE " << request_id << ": " << active.frames << " frames, " << delta.surfels.size()
                    << " surfels and " << delta.frontels.size() << " frontels in " << Seconds(t0, t1) * 1e3
                    << " ms, delta " << ack.delta_id << " published in " << Seconds(t1, t2) * 1e3 << " ms, "
                    << ack.unknown_voxels_in_pois << " unknown voxels in the POIs (" << Seconds(t2, t3) * 1e3
                    << " ms), checkpoint and collision map (built beside it) in " << Seconds(t3, t4) * 1e3
                    << " + " << Seconds(t4, t5) * 1e3 << " ms";
  SendAck(ack);
  if (!observes_.empty()) observes_.front().started_s = Now();
}

int64_t TsdfService::PublishDelta(const std::vector<ElementDelta>& deltas) {
  if (!tracker_) {
    return PublishMapDelta(ToMapDelta(deltas, fusion_.volume().voxel_m(), heartbeat_.instance(), next_delta_id_++));
  }
  // The fusion applied the same deltas to its element map: the tracker reads what changed there.
  map::MapDelta changes;
  changes.source = heartbeat_.instance();
  changes.delta_id = next_delta_id_++;
  changes.edits = tracker_->TakeChanges();
  return PublishMapDelta(std::move(changes));
}

void TsdfService::ResetTracker() {
  if (!params_.delta_changes_only) return;
  tracker_.reset();  // the old one turns the map's journal off when it goes
  tracker_ = std::make_unique<map::ChangeTracker>(fusion_.mutable_store(), layout_);
}

int64_t TsdfService::PublishMapDelta(map::MapDelta out) {
  if (tracker_ && !needs_full_.empty()) {
    // Blocks the map could not apply an edit to, or whose delta was given up: whole now.
    std::vector<map::BlockKey> keys(needs_full_.begin(), needs_full_.end());
    std::erase_if(out.edits, [&](const map::BlockEdit& e) { return needs_full_.count(e.key) > 0; });
    for (map::BlockEdit& edit : tracker_->FullEdits(keys)) out.edits.push_back(std::move(edit));
    for (const map::BlockKey& key : keys) repaired_in_[key] = out.delta_id;
    blocks_repaired_ += static_cast<int64_t>(keys.size());
    needs_full_.clear();
  }
  std::vector<map::BlockKey> edited;
  for (const map::BlockEdit& e : out.edits) edited.push_back(e.key);
  std::vector<map_delta_t> chunks = map::EncodeDelta(
      out, params_.delta_block_size_m, layout_, static_cast<size_t>(params_.max_delta_message_bytes), NowUtime());
  for (const auto& chunk : chunks) bus_.Publish(channels_.map_delta, chunk);
  ++deltas_published_;
  if (params_.max_unconfirmed_deltas > 0 && params_.delta_max_resends != 0) {
    // The first re-send waits for twice the last confirmation took (a map
    // writing its snapshot confirms late), at least the period.
    const double now = MonotonicSeconds();
    const double wait_s = std::clamp(2 * confirm_latency_s_, params_.delta_resend_period_s,
                                     8 * params_.delta_resend_period_s);
    const size_t n = chunks.size();
    unconfirmed_.push_back(
        {out.delta_id, std::move(chunks), 0, now + wait_s, std::move(edited), now, std::vector<double>(n, now)});
    while (static_cast<int>(unconfirmed_.size()) > params_.max_unconfirmed_deltas) {
      FRONTEL_LOG(Warn) << "MAP_DELTA " << unconfirmed_.front().delta_id << ": more than "
                        << params_.max_unconfirmed_deltas << " deltas unconfirmed; giving up the oldest";
      needs_full_.insert(unconfirmed_.front().edited.begin(), unconfirmed_.front().edited.end());
      unconfirmed_.pop_front();
      ++deltas_abandoned_;
    }
  }
  return out.delta_id;
}

void TsdfService::OnMapStatus(const map_status_t& status) {
  for (int64_t id : status.applied_delta_ids) {
    const auto it = std::find_if(unconfirmed_.begin(), unconfirmed_.end(),
                                 [id](const Unconfirmed& u) { return u.delta_id == id; });
    if (it != unconfirmed_.end()) {
      if (it->resends == 0) confirm_latency_s_ = MonotonicSeconds() - it->published_s;
      unconfirmed_.erase(it);
      ++deltas_confirmed_;
    }
  }
  ResendMissingChunks(status);
  if (!tracker_) return;
  // Edits the map could not apply (a delta before them was lost): those blocks whole,
  // unless a repair was sent after the delta that went stale.
  const size_t n = std::min(status.stale_delta_ids.size(), status.stale_keys.size());
  for (size_t i = 0; i < n; ++i) {
    if (status.stale_keys[i].size() != 3) continue;
    const map::BlockKey key{status.stale_keys[i][0], status.stale_keys[i][1], status.stale_keys[i][2]};
    const auto repaired = repaired_in_.find(key);
    if (repaired != repaired_in_.end() && repaired->second > status.stale_delta_ids[i]) continue;
    needs_full_.insert(key);
  }
  if (!needs_full_.empty()) {
    map::MapDelta repair;
    repair.source = heartbeat_.instance();
    repair.delta_id = next_delta_id_++;
    FRONTEL_LOG(Info) << "MAP_DELTA " << repair.delta_id << ": " << needs_full_.size()
                      << " blocks whole again (the map could not apply their edits)";
    PublishMapDelta(std::move(repair));
  }
}

namespace {
// A chunk the map names missing goes again only if its last send is older than
// this: the NACK may have been written before that send arrived.
constexpr double kNackResendMinIntervalS = 0.1;
}  // namespace

void TsdfService::ResendMissingChunks(const map_status_t& status) {
  const size_t n = std::min({status.partial_sources.size(), status.partial_delta_ids.size(),
                             status.partial_num_missing.size()});
  size_t at = 0;  // into missing_chunks
  const double now = MonotonicSeconds();
  for (size_t i = 0; i < n; ++i) {
    const int32_t count = status.partial_num_missing[i];
    if (count < 0 || status.missing_chunks.size() - at < static_cast<size_t>(count)) {
      bus_.CountBad(channels_.map_status + ": partial_num_missing disagrees with missing_chunks");
      return;
    }
    const size_t first = at;
    at += static_cast<size_t>(count);
    const int64_t id = status.partial_delta_ids[i];
    // Our delta: its id and its chunks' source (a delta restored from a checkpoint keeps the old instance's).
    const auto it = std::find_if(unconfirmed_.begin(), unconfirmed_.end(), [&](const Unconfirmed& u) {
      return u.delta_id == id && !u.chunks.empty() && u.chunks.front().source == status.partial_sources[i];
    });
    if (it == unconfirmed_.end() || it->chunk_sent_s.size() != it->chunks.size()) continue;
    for (size_t j = first; j < at; ++j) {
      const int32_t index = status.missing_chunks[j];
      if (index < 0 || static_cast<size_t>(index) >= it->chunks.size()) continue;
      if (now - it->chunk_sent_s[static_cast<size_t>(index)] < kNackResendMinIntervalS) continue;
      map_delta_t& chunk = it->chunks[static_cast<size_t>(index)];
      chunk.utime = NowUtime();
      bus_.Publish(channels_.map_delta, chunk);
      it->chunk_sent_s[static_cast<size_t>(index)] = now;
      ++delta_chunks_nacked_;
    }
    // The map holds the rest: no whole re-send while its statuses keep naming what it lacks
    // (a status lost is repeated a period later; a map that dropped the delta lists it no more).
    it->next_s = std::max(it->next_s, now + params_.delta_resend_period_s);
  }
}

void TsdfService::Resend() {
  const double now = MonotonicSeconds();
  for (auto it = unconfirmed_.begin(); it != unconfirmed_.end();) {
    if (it->next_s > now) {
      ++it;
      continue;
    }
    if (params_.delta_max_resends > 0 && it->resends >= params_.delta_max_resends) {
      FRONTEL_LOG(Warn) << "MAP_DELTA " << it->delta_id << ": no MAP_STATUS lists it after " << it->resends
                        << " re-sends; giving up";
      ++deltas_abandoned_;
      it = unconfirmed_.erase(it);
      continue;
    }
    for (size_t i = 0; i < it->chunks.size(); ++i) {
      it->chunks[i].utime = NowUtime();
      bus_.Publish(channels_.map_delta, it->chunks[i]);
      it->chunk_sent_s[i] = now;
    }
    ++it->resends;
    ++deltas_resent_;
    // Backing off (1, 2, 4, then 8 periods): a map busy writing its snapshot
    // confirms late, and each early re-send is the whole delta again.
    it->next_s = now + params_.delta_resend_period_s * static_cast<double>(1 << std::min(it->resends, 3));
    ++it;
  }
}

void TsdfService::OnScoreRequest(const score_request_t& request) {
  if (request.method != score_request_t::METHOD_RCP && request.method != score_request_t::METHOD_RCV) return;
  if (const score_result_t* cached = scores_.Find(request.request_id)) {
    bus_.Publish(channels_.score_result, *cached);
    return;
  }
  score_result_t result{};
  result.request_id = request.request_id;
  result.scorer_id = heartbeat_.instance();
  result.method = request.method;
  result.backend = "raycast";
  result.shard_index = 0;
  result.num_shards = 1;
  result.map_version = 0;
  result.status = score_result_t::STATUS_OK;
  double shift_s = 0, raycast_s = 0, score_s = 0;
  try {
    const auto ts = std::chrono::steady_clock::now();
    if (request.num_views < 0 || request.num_views > 100000) {
      throw std::invalid_argument("num_views " + std::to_string(request.num_views) + " not in [0, 100000]");
    }
    const PinholeCamera camera = CameraFromLcm(request.intrinsics);
    if (int64_t{camera.width} * camera.height > params_.ray_cast.max_image_pixels) {
      throw std::invalid_argument("image " + std::to_string(camera.width) + "x" + std::to_string(camera.height) +
                                  " is over ray_cast.max_image_pixels (" +
                                  std::to_string(params_.ray_cast.max_image_pixels) + ")");
    }
    // The predicted volume's edge is the grid's, less at most its prediction
    // margin a face (VolumeGrid::PredictedEdge: the executive's SRP volume
    // leaves out the frontels on the faces; the ray caster never enters the
    // unfused padding anyway). Float rounding aside, another size is not
    // this volume. Centres need no check: ScoreViews snaps them on the grid.
    const VolumeGrid grid = fusion_.grid();
    const double size_tolerance_m = 1e-3 * grid.voxel_m;
    const std::vector<ScoringView> views = ScoringViewsFromLcm(request);
    for (size_t i = 0; i < views.size(); ++i) {
      try {
        TsdfFusion::CheckPosition(params_.volume, views[i].X_WC.translation(), "camera position");
        TsdfFusion::CheckPosition(params_.volume, views[i].volume_center_W, "volume centre");
        const double size = views[i].volume_size_m;
        if (!(size >= grid.PredictedEdge() - size_tolerance_m && size <= grid.Edge() + size_tolerance_m)) {
          std::ostringstream out;
          out << "volume size " << size << " m is not this volume's: " << grid.PredictedEdge() << " m ("
              << VolumeGrid::kPredictionMarginVoxels << " voxels off each face) to " << grid.Edge() << " m ("
              << grid.ToString() << ")";
          throw std::invalid_argument(out.str());
        }
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("view " + std::to_string(i) + ": " + e.what());
      }
    }
    // Per distinct centre, the volume as a shift there would leave it
    // (simulated: the live volume does not move), then the rays.
    RayCastTimings timings;
    const std::vector<RayCastScore> scores =
        ScoreViews(fusion_, camera, views, params_.ray_cast, &timings,
                   request.method == score_request_t::METHOD_RCP ? RayCastMeasure::kRcp : RayCastMeasure::kRcv);
    shift_s = Seconds(ts, std::chrono::steady_clock::now()) - timings.raycast_s;
    raycast_s = timings.raycast_s;
    const auto tg = std::chrono::steady_clock::now();
    for (int i = 0; i < request.num_views; ++i) {
      result.view_indices.push_back(i);
      result.gains.push_back(request.method == score_request_t::METHOD_RCP
                                 ? static_cast<float>(scores[i].rcp_gain_m2)
                                 : static_cast<float>(scores[i].rcv_gain_voxels));
    }
    score_s = Seconds(tg, std::chrono::steady_clock::now());
  } catch (const std::invalid_argument& e) {
    result.status = score_result_t::STATUS_REJECTED;
    result.error = "SCORE_REQUEST " + std::to_string(request.request_id) + ": " + e.what();
    result.view_indices.clear();
    result.gains.clear();
    ++requests_rejected_;
    FRONTEL_LOG(Warn) << result.error;
  }
  result.num_views = static_cast<int32_t>(result.gains.size());
  result.phase_names = {"shift", "raycast", "score"};
  result.phase_seconds = {static_cast<float>(shift_s), static_cast<float>(raycast_s),
                          static_cast<float>(score_s)};
  result.num_phases = 3;
  result.utime = NowUtime();
  scores_.Store(request.request_id, result);
  bus_.Publish(channels_.score_result, result);
  ++scores_answered_;
}

void TsdfService::PutCounters(const Heartbeat::CounterSink& put) const {
  put("frames_received", received_);
  put("frames_fused", fused_);
  put("frames_dropped_stale", dropped_stale_);
  put("frames_idle_skipped", idle_skipped_);
  put("frames_bad", bad_frames_);
  put("frames_fuse_errors", fuse_errors_);
  put("frames_pending", static_cast<int64_t>(frames_.size()));
  put("observes_pending", static_cast<int64_t>(observes_.size()));
  put("shifts", fusion_.stats().shifts);
  put("shift_extractions", shifts_reported_);
  put("deltas_published", deltas_published_);
  put("deltas_resent", deltas_resent_);
  put("delta_chunks_nacked", delta_chunks_nacked_);
  put("deltas_confirmed", deltas_confirmed_);
  put("deltas_abandoned", deltas_abandoned_);
  put("deltas_unconfirmed", static_cast<int64_t>(unconfirmed_.size()));
  if (tracker_) {
    const map::ChangeStats& c = tracker_->stats();
    put("delta_blocks_unchanged", c.blocks_unchanged);
    put("delta_blocks_diff", c.blocks_diff);
    put("delta_blocks_full", c.blocks_full);
    put("delta_elements_sent", c.elements_sent);
    put("delta_blocks_repaired", blocks_repaired_);
  }
  put("acks_sent", acks_sent_);
  put("acks_repeated", acks_repeated_);
  put("collision_maps_repeated", collision_maps_repeated_);
  put("requests_rejected", requests_rejected_);
  put("scores_answered", scores_answered_);
  put("surfels", static_cast<int64_t>(fusion_.store().surfel_count()));
  put("frontels", static_cast<int64_t>(fusion_.store().frontel_count()));
  if (checkpointer_) {
    put("checkpoints_written", checkpoints_written_);
    put("checkpoint_errors", checkpoint_errors_);
    put("checkpoints_refused", checkpoints_refused_);
    put("checkpoint_files_restored", checkpoint_files_restored_);
    put("checkpoint_last_bytes", checkpoint_last_bytes_);
    put("checkpoint_last_ms", checkpoint_last_ms_);
  }
}

}  // namespace frontel::tsdf
