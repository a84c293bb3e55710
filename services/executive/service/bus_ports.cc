#include "services/executive/service/bus_ports.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <sstream>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/base_move_t.hpp"
#include "frontel/candidate_views_t.hpp"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/request_id.h"
#include "frontel/common/time.h"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/task_command_t.hpp"
#include "frontel/task_status_t.hpp"

namespace frontel::executive {
namespace {

int8_t StateToLcm(LoopState state) {
  switch (state) {
    case LoopState::kIdle:
      return task_status_t::STATE_IDLE;
    case LoopState::kInitialising:
      return task_status_t::STATE_INITIALISING;
    case LoopState::kScoring:
      return task_status_t::STATE_SCORING;
    case LoopState::kMoving:
      return task_status_t::STATE_MOVING;
    case LoopState::kObserving:
      return task_status_t::STATE_OBSERVING;
    case LoopState::kDone:
      return task_status_t::STATE_DONE;
    case LoopState::kFailed:
      break;
  }
  return task_status_t::STATE_FAILED;
}

ObserveAck FromLcm(const request_ack_t& a) {
  ObserveAck ack;
  ack.ok = a.status == request_ack_t::STATUS_OK;
  ack.error = a.error;
  ack.request_id = a.request_id;
  ack.frames_integrated = a.frames_integrated;
  ack.unknown_voxels_in_pois = a.unknown_voxels_in_pois;
  ack.delta_id = a.delta_id;
  return ack;
}

}  // namespace

NbvBusPorts::NbvBusPorts(Bus& bus, const ChannelNames& channels, const TaskSpec& task,
                         const ExecutiveParams& params, const robot::RobotModel& robot)
    : bus_(bus), channels_(channels), task_(task), params_(params), robot_(robot) {
  hooks_.interrupt = [this] {
    if (abort_ || StopRequested()) throw TaskAborted("aborted while waiting for " + waiting_for_);
  };
  subscriptions_.push_back(bus_.Subscribe<joint_state_t>(
      channels_.joint_state, [this](const joint_state_t& s, const MessageInfo&) { joint_state_ = s; }));
  subscriptions_.push_back(bus_.Subscribe<base_state_t>(
      channels_.base_state, [this](const base_state_t& s, const MessageInfo&) { base_state_ = s; }));
  subscriptions_.push_back(
      bus_.Subscribe<arm_status_t>(channels_.arm_status, [this](const arm_status_t& s, const MessageInfo&) {
        arm_status_[s.trajectory_id] = s;
        if (s.contact && s.trajectory_id != 0) contact_trajectories_.insert(s.trajectory_id);
      }));
  subscriptions_.push_back(bus_.Subscribe<request_ack_t>(
      channels_.tsdf_ack, [this](const request_ack_t& a, const MessageInfo&) { acks_[a.request_id] = a; }));
  subscriptions_.push_back(bus_.Subscribe<score_result_t>(
      channels_.score_result,
      [this](const score_result_t& r, const MessageInfo&) { results_[r.request_id][r.shard_index] = r; }));
  subscriptions_.push_back(
      bus_.Subscribe<map_status_t>(channels_.map_status, [this](const map_status_t& s, const MessageInfo&) {
        map_version_ = std::max(map_version_, s.map_version);
        if (s.map_version >= map_size_.version) map_size_ = MapVersion{s.map_version, s.num_surfels, s.num_frontels};
        for (int i = 0; i < s.num_applied && i < static_cast<int>(s.applied_delta_ids.size()); ++i) {
          delta_versions_[s.applied_delta_ids[i]] = s.applied_versions[i];
        }
      }));
  subscriptions_.push_back(bus_.Subscribe<tsdf_status_t>(
      channels_.tsdf_status, [this](const tsdf_status_t& s, const MessageInfo&) { tsdf_status_ = s; }));
  subscriptions_.push_back(bus_.Subscribe<collision_map_t>(
      channels_.collision_map, [this](const collision_map_t& c, const MessageInfo&) {
        collision_maps_.push_back(c);
        while (collision_maps_.size() > 4) collision_maps_.pop_front();
      }));
  subscriptions_.push_back(bus_.Subscribe<task_command_t>(
      channels_.task_command, [this](const task_command_t& c, const MessageInfo&) {
        if (c.command_id == last_command_id_) return;
        switch (c.command) {
          case task_command_t::COMMAND_PAUSE:
            paused_ = true;
            break;
          case task_command_t::COMMAND_RESUME:
            paused_ = false;
            break;
          case task_command_t::COMMAND_ABORT:
            abort_ = true;
            break;
          default:
            FRONTEL_LOG(Warn) << "TASK_COMMAND " << c.command_id << ": command " << static_cast<int>(c.command)
                              << " does not apply to a running task";
            return;
        }
        last_command_id_ = c.command_id;
      }));
  status_timer_ = bus_.AddTimer(params_.status_period_s, [this] { PublishStatus(); });
}

NbvBusPorts::~NbvBusPorts() {
  for (const auto id : subscriptions_) bus_.Unsubscribe(id);
  bus_.CancelTimer(status_timer_);
}

bool NbvBusPorts::Wait(const std::function<bool()>& done, double timeout_s, const char* waiting_for) {
  waiting_for_ = waiting_for;
  return WaitFor(bus_, done, timeout_s, hooks_);
}

// --- status ------------------------------------------------------------

void NbvBusPorts::Show(const StatusView& status, bool publish_now) {
  status_ = status;
  if (publish_now) PublishStatus();
}

void NbvBusPorts::PublishStatus() {
  task_status_t s{};
  s.utime = NowUtime();
  s.task_id = task_.task_id;
  s.last_command_id = last_command_id_;
  const bool ended = status_.state == LoopState::kDone || status_.state == LoopState::kFailed;
  s.state = paused_ && !ended ? task_status_t::STATE_PAUSED : StateToLcm(status_.state);
  s.iteration = status_.iteration;
  s.max_iterations = task_.max_iterations;
  s.best_gain = status_.best_gain;
  s.candidates_tried = status_.candidates_tried;
  s.planning_time_s = status_.planning_s;
  s.unknown_voxels_in_pois = status_.unknown_voxels_in_pois;
  s.message = status_.message;
  s.pois = PoisToLcm(task_.pois);
  s.num_pois = static_cast<int32_t>(s.pois.size());
  s.map_version = status_.map_version;
  s.target_X_WC = PoseToLcm(Eigen::Isometry3d::Identity());
  if (status_.target) {
    // What a viewer (and frontel-scorer report-renders) shows of the view being taken.
    const StatusView::Target& t = *status_.target;
    s.has_target = true;
    s.target_view = static_cast<int32_t>(t.index);
    s.target_poi = t.view.poi_name;
    s.target_gain = t.view.gain;
    s.target_X_WC = PoseToLcm(t.view.view.X_WC);
    s.target_intrinsics = CameraToLcm(task_.virtual_camera.Camera());
    for (int i = 0; i < 3; ++i) s.target_volume_center_W[i] = t.view.volume_center_W[i];
    s.target_volume_size_m = static_cast<float>(t.volume_edge_m);
    s.target_map_version = t.map_version;
  }
  bus_.Publish(channels_.task_status, s);
}

void NbvBusPorts::AnnounceCandidates(const std::vector<Candidate>& candidates) {
  candidate_views_t views{};
  views.utime = NowUtime();
  views.task_id = task_.task_id;
  views.method = task_.method;
  views.num_views = static_cast<int32_t>(candidates.size());
  for (const auto& c : candidates) {
    views.X_WC.push_back(PoseToLcm(c.view.X_WC));
    views.poi_index.push_back(c.view.poi_index);
  }
  bus_.Publish(channels_.candidate_views, views);
}

void NbvBusPorts::WaitWhilePaused() {
  while (paused_) Wait([this] { return !paused_; }, 1.0, "TASK_COMMAND resume");
}

// --- arm ---------------------------------------------------------------

ArmReading NbvBusPorts::Read() {
  const int64_t asked = NowUtime();
  // A fresh state: one received after asking, so a finished motion is over.
  joint_state_.reset();
  Wait([this] { return joint_state_.has_value(); }, params_.joint_state_timeout_s, "JOINT_STATE");
  if (!joint_state_) {
    throw std::runtime_error("no JOINT_STATE on " + channels_.joint_state + " for " +
                             std::to_string(params_.joint_state_timeout_s) + " s");
  }
  const joint_state_t& s = *joint_state_;
  const auto& joints = robot_.joints();
  ArmReading reading;
  reading.q.resize(static_cast<Eigen::Index>(joints.size()));
  for (size_t i = 0; i < joints.size(); ++i) {
    const auto it = std::find(s.names.begin(), s.names.end(), joints[i].name);
    if (it == s.names.end()) throw std::runtime_error("JOINT_STATE lacks joint " + joints[i].name);
    const auto k = static_cast<size_t>(it - s.names.begin());
    if (k >= s.position.size()) throw std::runtime_error("JOINT_STATE has no position for joint " + joints[i].name);
    reading.q[static_cast<Eigen::Index>(i)] = s.position[k];
  }
  if (!reading.q.allFinite()) throw std::runtime_error("JOINT_STATE holds a non-finite position");
  reading.utime = std::max(s.utime, asked);
  return reading;
}

std::string NbvBusPorts::Execute(const JointTrajectory& planned, double* seconds) {
  const int64_t id = planned.id;
  joint_trajectory_t trajectory = TrajectoryToLcm(planned);
  const double duration = planned.Duration();
  const Stopwatch clock;
  // A lost ARM_TRAJECTORY shows as no status naming it within the period: sent again.
  waiting_for_ = "ARM_STATUS";
  RetryUntil(
      bus_, params_.trajectory,
      [&](int) {
        trajectory.utime = NowUtime();
        bus_.Publish(channels_.arm_trajectory, trajectory);
      },
      [&] { return arm_status_.count(id) > 0; }, "ARM_TRAJECTORY " + std::to_string(id), hooks_);
  auto final_state = [&]() -> const arm_status_t* {
    const auto it = arm_status_.find(id);
    if (it == arm_status_.end()) return nullptr;
    const int8_t s = it->second.state;
    return s == arm_status_t::STATE_DONE || s == arm_status_t::STATE_REJECTED || s == arm_status_t::STATE_FAULT ||
                   s == arm_status_t::STATE_STOPPED
               ? &it->second
               : nullptr;
  };
  Wait([&] { return final_state() != nullptr; }, duration + params_.arm_timeout_margin_s, "the arm");
  *seconds = clock.ElapsedSeconds();
  const arm_status_t* status = final_state();
  if (status == nullptr) return "arm did not finish trajectory in " + std::to_string(duration) + " s + margin";
  if (status->state == arm_status_t::STATE_REJECTED) return "arm rejected: " + status->reason;
  if (status->state == arm_status_t::STATE_FAULT) return "arm fault: " + status->reason;
  if (status->state == arm_status_t::STATE_STOPPED) return "arm stopped: " + status->reason;
  return "";
}

std::string NbvBusPorts::MoveBase(const Eigen::Isometry3d& X_WB, double* seconds) {
  base_move_t move{};
  move.move_id = NewRequestId();
  move.X_WB = PoseToLcm(X_WB);
  const Stopwatch clock;
  waiting_for_ = "BASE_STATE";
  auto answered = [&] {
    return base_state_ && base_state_->move_id == move.move_id &&
           (base_state_->state == base_state_t::STATE_DONE || base_state_->state == base_state_t::STATE_REJECTED);
  };
  const int sends = RetryUntil(
      bus_, params_.base_move,
      [&](int) {
        move.utime = NowUtime();
        bus_.Publish(channels_.base_move, move);
      },
      answered, "BASE_MOVE " + std::to_string(move.move_id), hooks_);
  *seconds = clock.ElapsedSeconds();
  if (!answered()) {
    return "no BASE_STATE answered BASE_MOVE " + std::to_string(move.move_id) + " in " + std::to_string(sends) +
           " sends on " + channels_.base_move + " (is a mobile base, frontel-sim, running?)";
  }
  if (base_state_->state == base_state_t::STATE_REJECTED) return "base rejected: " + base_state_->reason;
  const Eigen::Isometry3d X = PoseFromLcm(base_state_->X_WB);
  if (!X.isApprox(X_WB, 1e-9)) return "the base reports another pose than the one asked for";
  return "";
}

// --- observe -----------------------------------------------------------

VolumeGrid NbvBusPorts::AnnouncedGrid() {
  Wait([this] { return tsdf_status_.has_value(); }, params_.tsdf_status_timeout_s, "TSDF_STATUS");
  if (!tsdf_status_) {
    throw std::runtime_error("no TSDF_STATUS on " + channels_.tsdf_status + " for " +
                             std::to_string(params_.tsdf_status_timeout_s) +
                             " s: frontel-tsdf's volume grid is unknown (is frontel-tsdf running?)");
  }
  const tsdf_status_t& s = *tsdf_status_;
  const VolumeGrid grid{s.resolution, s.voxel_m, s.snap_voxels};
  try {
    grid.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("TSDF_STATUS from " + s.tsdf_id + ": " + e.what());
  }
  FRONTEL_LOG(Info) << "volume grid of " << s.tsdf_id << " (TSDF_STATUS): " << grid.ToString();
  return grid;
}

request_ack_t NbvBusPorts::RequestAck(const std::string& channel, int64_t request_id, const RetryPolicy& policy,
                                      const std::function<void()>& send, const char* what) {
  waiting_for_ = what;
  RetryUntil(
      bus_, policy, [&](int) { send(); }, [&] { return acks_.count(request_id) > 0; },
      std::string(what) + " " + std::to_string(request_id) + " (TSDF_ACK)", hooks_);
  const auto it = acks_.find(request_id);
  if (it == acks_.end()) {
    throw std::runtime_error(std::string(what) + ": no answer on " + channels_.tsdf_ack + " to " + channel +
                             " after " + std::to_string(policy.max_attempts) + " attempts");
  }
  return it->second;
}

ObserveAck NbvBusPorts::InitPois(int64_t request_id, const std::vector<Poi>& pois) {
  poi_init_t init{};
  init.request_id = request_id;
  init.pois = PoisToLcm(pois);
  init.num_pois = static_cast<int32_t>(init.pois.size());
  return FromLcm(RequestAck(channels_.poi_init, init.request_id, params_.poi_init, [&] {
    init.utime = NowUtime();
    bus_.Publish(channels_.poi_init, init);
  }, "POI_INIT"));
}

ObserveAck NbvBusPorts::Observe(const ObserveQuery& query) {
  observe_t observe{};
  observe.request_id = query.request_id;
  observe.num_frames = query.num_frames;
  observe.after_utime = query.after_utime;
  if (query.volume_center_W) {
    observe.recenter = true;
    for (int i = 0; i < 3; ++i) observe.volume_center_W[i] = (*query.volume_center_W)[i];
  }
  for (int failed = 0;; ++failed) {
    const request_ack_t ack = RequestAck(channels_.observe, observe.request_id, params_.observe, [&] {
      observe.utime = NowUtime();
      bus_.Publish(channels_.observe, observe);
    }, "OBSERVE");
    // Only a shortage of frames is worth another request (a failure after
    // the frames, such as the collision map's, would come again).
    last_observe_ = observe;
    const bool short_of_frames =
        ack.status == request_ack_t::STATUS_FAILED && ack.frames_integrated < observe.num_frames;
    if (!short_of_frames || failed >= params_.observe_failed_retries) return FromLcm(ack);
    // The arm still stands where it was: later frames can make it up. A new
    // request (a new id), as the tsdf answers a repeated one from its cache.
    FRONTEL_LOG(Warn) << ack.error << "; OBSERVE again (" << failed + 1 << " of " << params_.observe_failed_retries
                      << ")";
    observe.request_id = NewRequestId();
  }
}

MapVersion NbvBusPorts::WaitMapVersion(int64_t delta_id) {
  if (delta_id == 0) {
    Wait([this] { return map_version_ >= 0; }, params_.map_version_timeout_s, "MAP_STATUS");
    return MapVersion{map_version_, -1, -1};
  }
  Wait([&] { return delta_versions_.count(delta_id) > 0; }, params_.map_version_timeout_s,
       "MAP_STATUS with the delta");
  const auto it = delta_versions_.find(delta_id);
  if (it == delta_versions_.end()) {
    throw std::runtime_error("MAP_STATUS did not list delta " + std::to_string(delta_id) + " within " +
                             std::to_string(params_.map_version_timeout_s) + " s (is frontel-map running?)");
  }
  MapVersion version{it->second, -1, -1};
  // The MAP_STATUS listing the delta has come, so the latest counts are of
  // that version or a later one (none comes before the next OBSERVE).
  if (map_size_.version >= version.version) {
    version.surfels = map_size_.surfels;
    version.frontels = map_size_.frontels;
  }
  return version;
}

std::shared_ptr<octomap::OcTree> NbvBusPorts::CollisionMap(int64_t observe_request_id) {
  auto find = [&] {
    return std::find_if(collision_maps_.begin(), collision_maps_.end(),
                        [&](const collision_map_t& c) { return c.observe_request_id == observe_request_id; });
  };
  Wait([&] { return find() != collision_maps_.end(); }, params_.collision_map_timeout_s, "COLLISION_MAP");
  if (find() == collision_maps_.end() && last_observe_ && last_observe_->request_id == observe_request_id) {
    // Lost on the way (several datagrams: at 10 % loss often): frontel-tsdf
    // sends the latest OBSERVE's map again when that OBSERVE is repeated.
    // With no earlier map to plan on (a respawned executive), ask as long as
    // an OBSERVE may take; else a little, then plan on the earlier one.
    const int attempts = collision_maps_.empty() ? params_.observe.max_attempts : 2;
    waiting_for_ = "COLLISION_MAP";
    RetryUntil(
        bus_, RetryPolicy{params_.observe.timeout_s, attempts},
        [&](int) {
          last_observe_->utime = NowUtime();
          bus_.Publish(channels_.observe, *last_observe_);
        },
        [&] { return find() != collision_maps_.end(); },
        "COLLISION_MAP of OBSERVE " + std::to_string(observe_request_id), hooks_);
  }
  auto it = find();
  if (it == collision_maps_.end()) {
    if (collision_maps_.empty()) {
      throw std::runtime_error("no COLLISION_MAP on " + channels_.collision_map + ": cannot plan safely");
    }
    it = std::prev(collision_maps_.end());
    FRONTEL_LOG(Warn) << "no COLLISION_MAP for OBSERVE " << observe_request_id
                      << " yet: planning on the latest one (more unknown, so more conservative)";
  }
  const std::string data(it->data.begin(), it->data.end());
  std::istringstream in(data);
  auto tree = std::make_shared<octomap::OcTree>(it->resolution_m);
  if (!tree->readBinary(in)) throw std::runtime_error("COLLISION_MAP does not parse as an OctoMap .bt tree");
  if (std::abs(tree->getResolution() - it->resolution_m) > 1e-9) {
    throw std::runtime_error("COLLISION_MAP resolution " + std::to_string(tree->getResolution()) +
                             " m disagrees with its resolution_m " + std::to_string(it->resolution_m));
  }
  return tree;
}

// --- score -------------------------------------------------------------

Scores NbvBusPorts::Score(const ScoreQuery& query) {
  const std::vector<Candidate>& views = *query.views;
  score_request_t request{};
  request.request_id = NewRequestId();
  request.method = MethodToLcm(query.method);
  request.min_map_version = query.min_map_version;
  request.intrinsics = CameraToLcm(query.camera);
  for (const auto& c : views) AppendScoringView({c.view.X_WC, c.volume_center_W, query.volume_edge_m}, &request);
  const int shards = request.method == score_request_t::METHOD_SRP ? params_.score_shards : 1;
  auto& got = results_[request.request_id];
  auto complete = [&] {
    int ok = 0;
    for (const auto& [shard, r] : got) ok += r.status == score_result_t::STATUS_OK && r.num_shards == shards;
    return ok >= shards;
  };
  WaitHooks hooks = hooks_;
  // A shard that answers "not yet" (map not new enough) is asked again at once.
  hooks.resend_now = [&] {
    return std::any_of(got.begin(), got.end(),
                       [](const auto& entry) { return entry.second.status != score_result_t::STATUS_OK; });
  };
  const Stopwatch clock;
  waiting_for_ = "SCORE_RESULT";
  RetryUntil(
      bus_, params_.score,
      [&](int) {
        // Good answers are kept; failed shards are asked again.
        for (auto it = got.begin(); it != got.end();) {
          if (it->second.status == score_result_t::STATUS_REJECTED) {
            throw std::runtime_error("SCORE_REQUEST rejected by " + it->second.scorer_id + ": " + it->second.error);
          }
          it = it->second.status == score_result_t::STATUS_OK ? std::next(it) : got.erase(it);
        }
        request.utime = NowUtime();
        bus_.Publish(channels_.score_request, request);
      },
      complete, std::string("SCORE_REQUEST ") + std::to_string(request.request_id) + " (" +
                    MethodLabel(query.method) + ", " + std::to_string(shards) + " shards)",
      hooks);
  if (!complete()) {
    std::string why;
    for (const auto& [shard, r] : got) {
      if (!r.error.empty()) why = ": " + r.error;
    }
    results_.erase(request.request_id);
    throw std::runtime_error(std::string("no complete SCORE_RESULT for the ") + MethodLabel(query.method) +
                             " request after " + std::to_string(params_.score.max_attempts) + " attempts" + why);
  }
  Scores scores;
  scores.phase_s["score"] = clock.ElapsedSeconds();
  scores.gains.assign(views.size(), 0.0f);
  std::vector<bool> seen(views.size(), false);
  for (const auto& [shard, r] : got) {
    for (int i = 0; i < r.num_views; ++i) {
      const int index = r.view_indices[static_cast<size_t>(i)];
      if (index < 0 || index >= static_cast<int>(views.size())) {
        throw std::runtime_error("SCORE_RESULT from " + r.scorer_id + " names view " + std::to_string(index) +
                                 " of " + std::to_string(views.size()));
      }
      const float g = r.gains[static_cast<size_t>(i)];
      scores.gains[static_cast<size_t>(index)] = std::isfinite(g) ? g : 0.0f;
      seen[static_cast<size_t>(index)] = true;
    }
    for (int k = 0; k < r.num_phases; ++k) {
      auto& slot = scores.phase_s["score." + r.phase_names[static_cast<size_t>(k)]];
      slot = std::max(slot, static_cast<double>(r.phase_seconds[static_cast<size_t>(k)]));  // shards in parallel
    }
  }
  results_.erase(request.request_id);
  const auto missing = std::count(seen.begin(), seen.end(), false);
  if (missing > 0) {
    throw std::runtime_error("SCORE_RESULT left " + std::to_string(missing) + " of " + std::to_string(views.size()) +
                             " views without a gain");
  }
  return scores;
}

}  // namespace frontel::executive
