#include "services/executive/service/nbv_task.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <deque>
#include <cstdio>
#include <filesystem>
#include <numeric>
#include <set>
#include <sstream>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/candidate_views_t.hpp"
#include "frontel/common/geometry.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/time.h"
#include "frontel/executive/candidate_order.h"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "services/executive/service/task_report.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

/// A planner or IK failure text reduced to its kind, for the attempt tally.
std::string FailureKind(const std::string& why) {
  if (why.rfind("goal", 0) == 0) return "goal in collision";
  if (why.rfind("start in collision", 0) == 0) return "start in collision";
  if (why.rfind("no exact path", 0) == 0) return "no path";
  if (why.rfind("path failed the dense", 0) == 0) return "dense re-check";
  if (why.rfind("no goal within", 0) == 0) return "outside joint bounds";
  const auto colon = why.find(':');
  return colon == std::string::npos ? why : why.substr(0, colon);
}

std::vector<double> PoseVector(const Eigen::Isometry3d& X) {
  const Eigen::Quaterniond q(X.linear());
  return {X.translation().x(), X.translation().y(), X.translation().z(), q.w(), q.x(), q.y(), q.z()};
}

const char* MethodLabel(int8_t method) {
  switch (method) {
    case score_request_t::METHOD_SRP:
      return "SRP";
    case score_request_t::METHOD_RCP:
      return "RCP";
    case score_request_t::METHOD_RCV:
      return "RCV";
    case score_request_t::METHOD_ORACLE:
      return "oracle";
    default:
      return "random";
  }
}

}  // namespace

struct NbvTask::Impl {
  std::vector<Bus::SubscriptionId> subscriptions;
  Bus::TimerId status_timer = 0;
  // Latest of each input.
  std::optional<joint_state_t> joint_state;
  std::map<int64_t, arm_status_t> arm_status;  // by trajectory id (latest)
  std::map<int64_t, request_ack_t> acks;       // by request id
  std::map<int64_t, std::map<int32_t, score_result_t>> results;  // request id -> shard -> result
  std::map<int64_t, int64_t> delta_versions;                     // delta id -> map version
  int64_t map_version = -1;
  int64_t map_size_version = -1, map_surfels = -1, map_frontels = -1;  // the latest MAP_STATUS's counts
  std::deque<collision_map_t> collision_maps;  // the latest few, oldest first
  int64_t collision_map_in_use = -1;
  std::optional<tsdf_status_t> tsdf_status;  // the latest: the volume grid the views are predicted on
  // Task control.
  bool paused = false, abort = false;
  int64_t last_command_id = 0;
  // Status shown.
  int8_t state = task_status_t::STATE_IDLE;
  std::string message;
  float best_gain = 0;
  int candidates_tried = 0;
  float planning_s = 0;
  int64_t unknown = -1;
  int64_t shown_map_version = -1;  // the map version holding the last completed view
  std::optional<size_t> target;     // the candidate being moved to or observed from
  int64_t target_map_version = -1;  // the map version it was scored on
  // Motion.
  std::unique_ptr<InverseKinematics> ik;
  std::unique_ptr<CollisionChecker> checker;
  std::unique_ptr<Planner> planner;
  std::vector<Eigen::VectorXd> arm_configurations;  // where the arm has been (self filter)
  std::set<int64_t> contact_trajectories;
  Stopwatch wall;
};

NbvTask::NbvTask(Bus& bus, const ChannelNames& channels, TaskSpec task, ExecutiveParams params,
                 TaskWorld world, std::string instance_id)
    : bus_(bus),
      channels_(channels),
      task_(std::move(task)),
      params_(std::move(params)),
      world_(std::move(world)),
      instance_id_(std::move(instance_id)),
      impl_(std::make_unique<Impl>()) {
  if (world_.robot == nullptr) throw std::invalid_argument("NbvTask: no robot model");
  if (task_.pois.empty()) throw std::invalid_argument("task " + task_.task_id + ": no POIs");
  Impl& m = *impl_;
  m.ik = std::make_unique<InverseKinematics>(*world_.robot, world_.X_FC, params_.ik);
  m.checker = std::make_unique<CollisionChecker>(*world_.robot, params_.collision);
  m.checker->SetFixtures(world_.fixtures);
  m.planner = std::make_unique<Planner>(*world_.robot, *m.checker, params_.planner);
  progress_file_ = (fs::path(params_.state_dir) / (task_.task_id + "-" + task_.method + ".json")).string();

  m.subscriptions.push_back(bus_.Subscribe<joint_state_t>(
      channels_.joint_state, [&m](const joint_state_t& s, const MessageInfo&) { m.joint_state = s; }));
  m.subscriptions.push_back(
      bus_.Subscribe<arm_status_t>(channels_.arm_status, [&m](const arm_status_t& s, const MessageInfo&) {
        m.arm_status[s.trajectory_id] = s;
        if (s.contact && s.trajectory_id != 0) m.contact_trajectories.insert(s.trajectory_id);
      }));
  m.subscriptions.push_back(bus_.Subscribe<request_ack_t>(
      channels_.tsdf_ack, [&m](const request_ack_t& a, const MessageInfo&) { m.acks[a.request_id] = a; }));
  m.subscriptions.push_back(bus_.Subscribe<score_result_t>(
      channels_.score_result, [&m](const score_result_t& r, const MessageInfo&) {
        m.results[r.request_id][r.shard_index] = r;
      }));
  m.subscriptions.push_back(
      bus_.Subscribe<map_status_t>(channels_.map_status, [&m](const map_status_t& s, const MessageInfo&) {
        m.map_version = std::max(m.map_version, s.map_version);
        if (s.map_version >= m.map_size_version) {
          m.map_size_version = s.map_version;
          m.map_surfels = s.num_surfels;
          m.map_frontels = s.num_frontels;
        }
        for (int i = 0; i < s.num_applied && i < static_cast<int>(s.applied_delta_ids.size()); ++i) {
          m.delta_versions[s.applied_delta_ids[i]] = s.applied_versions[i];
        }
      }));
  m.subscriptions.push_back(bus_.Subscribe<tsdf_status_t>(
      channels_.tsdf_status, [&m](const tsdf_status_t& s, const MessageInfo&) { m.tsdf_status = s; }));
  m.subscriptions.push_back(bus_.Subscribe<collision_map_t>(
      channels_.collision_map, [&m](const collision_map_t& c, const MessageInfo&) {
        m.collision_maps.push_back(c);
        while (m.collision_maps.size() > 4) m.collision_maps.pop_front();
      }));
  m.subscriptions.push_back(bus_.Subscribe<task_command_t>(
      channels_.task_command, [&m](const task_command_t& c, const MessageInfo&) {
        if (c.command_id == m.last_command_id) return;
        switch (c.command) {
          case task_command_t::COMMAND_PAUSE:
            m.paused = true;
            break;
          case task_command_t::COMMAND_RESUME:
            m.paused = false;
            break;
          case task_command_t::COMMAND_ABORT:
            m.abort = true;
            break;
          default:
            FRONTEL_LOG(Warn) << "TASK_COMMAND " << c.command_id << ": command " << static_cast<int>(c.command)
                              << " does not apply to a running task";
            return;
        }
        m.last_command_id = c.command_id;
      }));
  m.status_timer = bus_.AddTimer(params_.status_period_s, [this] { PublishStatus(impl_->state, impl_->message); });
}

NbvTask::~NbvTask() {
  for (const auto id : impl_->subscriptions) bus_.Unsubscribe(id);
  bus_.CancelTimer(impl_->status_timer);
}

void NbvTask::SpinOrAbort(const std::function<bool()>& done, double timeout_s, const char* waiting_for) {
  Impl& m = *impl_;
  const Stopwatch clock;
  while (true) {
    if (m.abort || StopRequested()) throw TaskAborted(std::string("aborted while waiting for ") + waiting_for);
    if (done()) return;
    const double left = timeout_s - clock.ElapsedSeconds();
    if (left <= 0) return;
    bus_.SpinOnce(std::min(left, 0.05));
  }
}

void NbvTask::PublishStatus(int8_t state, const std::string& message) {
  Impl& m = *impl_;
  m.state = state;
  m.message = message;
  task_status_t s{};
  s.utime = NowUtime();
  s.task_id = task_.task_id;
  s.last_command_id = m.last_command_id;
  s.state = m.paused && state != task_status_t::STATE_DONE && state != task_status_t::STATE_FAILED
                ? task_status_t::STATE_PAUSED
                : state;
  s.iteration = static_cast<int32_t>(progress_.iterations.size());
  s.max_iterations = task_.max_iterations;
  s.best_gain = m.best_gain;
  s.candidates_tried = m.candidates_tried;
  s.planning_time_s = m.planning_s;
  s.unknown_voxels_in_pois = m.unknown;
  s.message = message;
  s.pois = PoisToLcm(task_.pois);
  s.num_pois = static_cast<int32_t>(s.pois.size());
  s.map_version = m.shown_map_version;
  s.target_X_WC = PoseToLcm(Eigen::Isometry3d::Identity());
  if (m.target && *m.target < candidates_.size()) {
    // What a viewer (and frontel-scorer report-renders) shows of the view being taken.
    const Candidate& c = candidates_[*m.target];
    s.has_target = true;
    s.target_view = static_cast<int32_t>(*m.target);
    s.target_poi = c.poi_name;
    s.target_gain = c.gain;
    s.target_X_WC = PoseToLcm(c.view.X_WC);
    s.target_intrinsics = CameraToLcm(task_.virtual_camera.Camera());
    for (int i = 0; i < 3; ++i) s.target_volume_center_W[i] = c.volume_center_W[i];
    s.target_volume_size_m = static_cast<float>(predicted_volume_m_);
    s.target_map_version = m.target_map_version;
  }
  bus_.Publish(channels_.task_status, s);
}

Eigen::VectorXd NbvTask::CurrentJoints(int64_t* utime) {
  Impl& m = *impl_;
  const int64_t asked = NowUtime();
  // A fresh state: one received after asking, so a finished motion is over.
  m.joint_state.reset();
  SpinOrAbort([&] { return m.joint_state.has_value(); }, params_.joint_state_timeout_s, "JOINT_STATE");
  if (!m.joint_state) {
    throw std::runtime_error("no JOINT_STATE on " + channels_.joint_state + " for " +
                             std::to_string(params_.joint_state_timeout_s) + " s");
  }
  const auto& s = *m.joint_state;
  const auto& joints = world_.robot->joints();
  Eigen::VectorXd q(joints.size());
  for (size_t i = 0; i < joints.size(); ++i) {
    const auto it = std::find(s.names.begin(), s.names.end(), joints[i].name);
    if (it == s.names.end()) throw std::runtime_error("JOINT_STATE lacks joint " + joints[i].name);
    q[static_cast<Eigen::Index>(i)] = s.position[static_cast<size_t>(it - s.names.begin())];
  }
  if (!q.allFinite()) throw std::runtime_error("JOINT_STATE holds a non-finite position");
  if (utime != nullptr) *utime = std::max(s.utime, asked);
  return q;
}

request_ack_t NbvTask::RequestWithAck(const std::string& channel, int64_t request_id, const RetryPolicy& policy,
                                      const std::function<void()>& send, const char* what) {
  Impl& m = *impl_;
  for (int attempt = 1; attempt <= policy.max_attempts; ++attempt) {
    send();
    SpinOrAbort([&] { return m.acks.count(request_id) > 0; }, policy.timeout_s, what);
    const auto it = m.acks.find(request_id);
    if (it != m.acks.end()) return it->second;
    FRONTEL_LOG(Warn) << what << " " << request_id << ": no TSDF_ACK after attempt " << attempt << " of "
                      << policy.max_attempts;
  }
  throw std::runtime_error(std::string(what) + ": no answer on " + channels_.tsdf_ack + " to " + channel +
                           " after " + std::to_string(policy.max_attempts) + " attempts");
}

int64_t NbvTask::WaitMapVersion(int64_t delta_id) {
  Impl& m = *impl_;
  if (delta_id == 0) {
    SpinOrAbort([&] { return m.map_version >= 0; }, params_.map_version_timeout_s, "MAP_STATUS");
    return m.map_version;
  }
  SpinOrAbort([&] { return m.delta_versions.count(delta_id) > 0; }, params_.map_version_timeout_s,
              "MAP_STATUS with the delta");
  const auto it = m.delta_versions.find(delta_id);
  if (it == m.delta_versions.end()) {
    throw std::runtime_error("MAP_STATUS did not list delta " + std::to_string(delta_id) + " within " +
                             std::to_string(params_.map_version_timeout_s) + " s (is frontel-map running?)");
  }
  return it->second;
}

void NbvTask::UseCollisionMap(int64_t observe_request_id) {
  Impl& m = *impl_;
  auto find = [&] {
    return std::find_if(m.collision_maps.begin(), m.collision_maps.end(),
                        [&](const collision_map_t& c) { return c.observe_request_id == observe_request_id; });
  };
  SpinOrAbort([&] { return find() != m.collision_maps.end(); }, params_.collision_map_timeout_s, "COLLISION_MAP");
  auto it = find();
  if (it == m.collision_maps.end()) {
    if (m.collision_maps.empty()) {
      throw std::runtime_error("no COLLISION_MAP on " + channels_.collision_map + ": cannot plan safely");
    }
    it = std::prev(m.collision_maps.end());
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
  size_t freed = m.checker->FreeCellsOccupiedByArm(*tree, m.arm_configurations);
  for (const auto& box : task_.known_free) freed += CollisionChecker::FreeCellsInBox(*tree, box.min_W, box.max_W);
 FRONTEL_LOG(Info) << "collision map of OBSERVE " << it->observe_request_id << ": " << tree->getNumLeafNodes()
                    << " leaves, " << freed << " cells freed where the arm has been and in known-free space";
  if (!progress_.run_folder.empty()) {
    // What the planner saw, for octovis or `frontel-executive slices`.
    tree->writeBinary((fs::path(progress_.run_folder) / "collision_map.bt").string());
  }
  m.checker->SetCollisionMap(std::move(tree));
  m.collision_map_in_use = it->observe_request_id;
}

VolumeGrid NbvTask::AnnouncedVolumeGrid() {
  Impl& m = *impl_;
  SpinOrAbort([&] { return m.tsdf_status.has_value(); }, params_.tsdf_status_timeout_s, "TSDF_STATUS");
  if (!m.tsdf_status) {
    throw std::runtime_error("no TSDF_STATUS on " + channels_.tsdf_status + " for " +
                             std::to_string(params_.tsdf_status_timeout_s) +
                             " s: frontel-tsdf's volume grid is unknown (is frontel-tsdf running?)");
  }
  const tsdf_status_t& s = *m.tsdf_status;
  const VolumeGrid grid{s.resolution, s.voxel_m, s.snap_voxels};
  try {
    grid.Validate();
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error("TSDF_STATUS from " + s.tsdf_id + ": " + e.what());
  }
  FRONTEL_LOG(Info) << "volume grid of " << s.tsdf_id << " (TSDF_STATUS): " << grid.ToString();
  return grid;
}

void NbvTask::BuildCandidates() {
  candidates_.clear();
  // What frontel-tsdf announces, never its config or code (DESIGN.md §5).
  const VolumeGrid grid = AnnouncedVolumeGrid();
  predicted_volume_m_ = task_.predicted_volume_m > 0 ? task_.predicted_volume_m : grid.PredictedEdge();
  if (!(predicted_volume_m_ > 0)) {
    throw std::runtime_error("TSDF_STATUS announces " + grid.ToString() + ": nothing is left " +
                             std::to_string(VolumeGrid::kPredictionMarginVoxels) +
                             " voxels off each face (set the task's predicted_volume_m)");
  }
  for (size_t p = 0; p < task_.pois.size(); ++p) {
    // Where frontel-tsdf will centre its volume on this POI (its grid snaps the centre).
    const Eigen::Vector3d center = grid.SnappedCenter(task_.pois[p].center_W);
    for (const auto& v : SampleViewSphere(task_.pois[p].center_W, static_cast<int>(p), task_.views)) {
      Candidate c;
      c.view = v;
      c.poi_name = task_.pois[p].name;
      c.volume_center_W = center;
      candidates_.push_back(c);
    }
  }
  if (task_.prefilter_reachable) {
    Eigen::VectorXd q = CurrentJoints();
    const size_t before = candidates_.size();
    candidates_.erase(std::remove_if(candidates_.begin(), candidates_.end(),
                                     [&](const Candidate& c) { return impl_->ik->Solve(c.view.X_WC, q).empty(); }),
                      candidates_.end());
    FRONTEL_LOG(Info) << "reachability pre-filter: " << candidates_.size() << " of " << before
                      << " views have an IK solution";
  }
}

void NbvTask::AnnounceCandidates() {
  candidate_views_t views{};
  views.utime = NowUtime();
  views.task_id = task_.task_id;
  views.method = task_.method;
  views.num_views = static_cast<int32_t>(candidates_.size());
  for (const auto& c : candidates_) {
    views.X_WC.push_back(PoseToLcm(c.view.X_WC));
    views.poi_index.push_back(c.view.poi_index);
  }
  bus_.Publish(channels_.candidate_views, views);
}

std::map<std::string, double> NbvTask::Score(int64_t min_map_version) {
  Impl& m = *impl_;
  score_request_t request{};
  request.request_id = NewRequestId();
  request.method = task_.Method();
  request.min_map_version = min_map_version;
  request.intrinsics = CameraToLcm(task_.virtual_camera.Camera());
  request.num_views = static_cast<int32_t>(candidates_.size());
  for (const auto& c : candidates_) {
    request.X_WC.push_back(PoseToLcm(c.view.X_WC));
    request.volume_center_W.push_back({c.volume_center_W.x(), c.volume_center_W.y(), c.volume_center_W.z()});
    request.volume_size_m.push_back(static_cast<float>(predicted_volume_m_));
  }
  const int shards = request.method == score_request_t::METHOD_SRP ? params_.score_shards : 1;
  auto complete = [&] {
    const auto it = m.results.find(request.request_id);
    if (it == m.results.end()) return false;
    int ok = 0;
    for (const auto& [shard, r] : it->second) ok += r.status == score_result_t::STATUS_OK && r.num_shards == shards;
    return ok >= shards;
  };
  const Stopwatch clock;
  for (int attempt = 1; attempt <= params_.score.max_attempts && !complete(); ++attempt) {
    // Failed shards (map not new enough yet) are asked again; good answers kept.
    auto& got = m.results[request.request_id];
    for (auto it = got.begin(); it != got.end();) {
      if (it->second.status == score_result_t::STATUS_REJECTED) {
        throw std::runtime_error("SCORE_REQUEST rejected by " + it->second.scorer_id + ": " + it->second.error);
      }
      it = it->second.status == score_result_t::STATUS_OK ? std::next(it) : got.erase(it);
    }
    request.utime = NowUtime();
    bus_.Publish(channels_.score_request, request);
    SpinOrAbort(
        [&] {
          if (complete()) return true;
          for (const auto& [shard, r] : m.results[request.request_id]) {
            if (r.status != score_result_t::STATUS_OK) return true;  // retry now
          }
          return false;
        },
        params_.score.timeout_s, "SCORE_RESULT");
    if (!complete()) {
      FRONTEL_LOG(Warn) << "SCORE_REQUEST " << request.request_id << " (" << MethodLabel(request.method)
                        << "): " << m.results[request.request_id].size() << " of " << shards
                        << " shards answered after attempt " << attempt << " of " << params_.score.max_attempts;
    }
  }
  if (!complete()) {
    std::string why;
    for (const auto& [shard, r] : m.results[request.request_id]) {
      if (!r.error.empty()) why = ": " + r.error;
    }
    throw std::runtime_error(std::string("no complete SCORE_RESULT for the ") + MethodLabel(request.method) +
                             " request after " + std::to_string(params_.score.max_attempts) + " attempts" + why);
  }
  std::map<std::string, double> phases;
  phases["score"] = clock.ElapsedSeconds();
  std::vector<bool> seen(candidates_.size(), false);
  for (const auto& [shard, r] : m.results[request.request_id]) {
    for (int i = 0; i < r.num_views; ++i) {
      const int index = r.view_indices[static_cast<size_t>(i)];
      if (index < 0 || index >= static_cast<int>(candidates_.size())) {
        throw std::runtime_error("SCORE_RESULT from " + r.scorer_id + " names view " + std::to_string(index) +
                                 " of " + std::to_string(candidates_.size()));
      }
      const float g = r.gains[static_cast<size_t>(i)];
      candidates_[static_cast<size_t>(index)].gain = std::isfinite(g) ? g : 0.0f;
      seen[static_cast<size_t>(index)] = true;
    }
    for (int k = 0; k < r.num_phases; ++k) {
      auto& slot = phases["score." + r.phase_names[static_cast<size_t>(k)]];
      slot = std::max(slot, static_cast<double>(r.phase_seconds[static_cast<size_t>(k)]));  // shards in parallel
    }
  }
  const auto missing = std::count(seen.begin(), seen.end(), false);
  if (missing > 0) {
    throw std::runtime_error("SCORE_RESULT left " + std::to_string(missing) + " of " +
                             std::to_string(candidates_.size()) + " views without a gain");
  }
  m.results.erase(request.request_id);
  return phases;
}

std::string NbvTask::Execute(const std::vector<Eigen::VectorXd>& path, double* seconds) {
  Impl& m = *impl_;
  const int64_t id = NewRequestId();
  const JointTrajectory planned = TimeParametrize(*world_.robot, path, params_.timing, id);
  joint_trajectory_t trajectory = TrajectoryToLcm(planned);
  trajectory.utime = NowUtime();
  const double duration = planned.Duration();
  const Stopwatch clock;
  bus_.Publish(channels_.arm_trajectory, trajectory);
  auto final_state = [&]() -> const arm_status_t* {
    const auto it = m.arm_status.find(id);
    if (it == m.arm_status.end()) return nullptr;
    const int8_t s = it->second.state;
    return s == arm_status_t::STATE_DONE || s == arm_status_t::STATE_REJECTED || s == arm_status_t::STATE_FAULT
               ? &it->second
               : nullptr;
  };
  // A lost ARM_TRAJECTORY shows as no status naming it: send it once more.
  SpinOrAbort([&] { return m.arm_status.count(id) > 0; }, 2.0, "ARM_STATUS");
  if (m.arm_status.count(id) == 0) {
    FRONTEL_LOG(Warn) << "trajectory " << id << ": no ARM_STATUS names it, sending again";
    trajectory.utime = NowUtime();
    bus_.Publish(channels_.arm_trajectory, trajectory);
  }
  SpinOrAbort([&] { return final_state() != nullptr; }, duration + params_.arm_timeout_margin_s, "the arm");
  *seconds = clock.ElapsedSeconds();
  const arm_status_t* status = final_state();
  if (status == nullptr) return "arm did not finish trajectory in " + std::to_string(duration) + " s + margin";
  // Where the arm went is now known to be free of obstacles (self filter).
  Eigen::VectorXd last = path.front();
  m.arm_configurations.push_back(last);
  for (const auto& point : planned.points) {
    const Eigen::VectorXd& q = point.positions;
    if ((q - last).cwiseAbs().maxCoeff() >= 0.03) {
      m.arm_configurations.push_back(q);
      last = q;
    }
  }
  m.arm_configurations.push_back(path.back());
  if (status->state == arm_status_t::STATE_REJECTED) return "arm rejected: " + status->reason;
  if (status->state == arm_status_t::STATE_FAULT) return "arm fault: " + status->reason;
  return "";
}

bool NbvTask::MoveToBest(const std::vector<size_t>& order, IterationRecord* record, bool* below_threshold) {
  *below_threshold = false;
  Impl& m = *impl_;
  double ik_s = 0, planning_s = 0;
  m.candidates_tried = 0;
  // The arm moves only while a trajectory runs: one fresh reading serves
  // every candidate refused before that (thousands per view, most without IK).
  Eigen::VectorXd q0 = CurrentJoints();
  for (const size_t index : order) {
    const Candidate& c = candidates_[index];
    if (task_.Scored() && (c.gain < task_.MinGain() || c.gain <= 0)) {  // the rest gain too little
      *below_threshold = true;
      break;
    }
    if (record->attempts >= task_.max_candidates) break;
    ++record->attempts;
    m.candidates_tried = record->attempts;
    const Stopwatch ik_clock;
    const auto solutions = m.ik->Solve(c.view.X_WC, q0);
    ik_s += ik_clock.ElapsedSeconds();
    if (solutions.empty()) {
      ++record->failures["no IK solution"];
      continue;
    }
    const PlanResult plan = m.planner->Plan(q0, solutions);
    planning_s += plan.planning_s;
    m.planning_s = static_cast<float>(planning_s);
    if (plan.path.empty()) {
      FRONTEL_LOG(Debug) << "view " << index << " (gain " << c.gain << "): " << plan.failure;
      ++record->failures[FailureKind(plan.failure)];
      continue;
    }
    m.target = index;
    m.target_map_version = progress_.map_version;  // what the candidates were scored on
    PublishStatus(task_status_t::STATE_MOVING, "view " + std::to_string(index) + " of " + c.poi_name);
    double execution_s = 0;
    const std::string failure = Execute(plan.path, &execution_s);
    record->phase_s["execution"] += execution_s;
    if (!failure.empty()) {
      FRONTEL_LOG(Warn) << "view " << index << ": " << failure;
      ++record->failures[FailureKind(failure)];
      q0 = CurrentJoints();  // a fault may have left the arm part way
      continue;
    }
    record->chosen_view = static_cast<int>(index);
    record->chosen_gain = c.gain;
    record->chosen_poi = c.poi_name;
    record->X_WC = PoseVector(c.view.X_WC);
    const Eigen::VectorXd& q = plan.path.back();
    record->q.assign(q.data(), q.data() + q.size());
    break;
  }
  record->phase_s["ik"] = ik_s;
  record->phase_s["planning"] = planning_s;
  if (record->chosen_view < 0) m.target.reset();
  return record->chosen_view >= 0;
}

request_ack_t NbvTask::Observe(int64_t request_id, int64_t after_utime, const Eigen::Vector3d* volume_center_W) {
  observe_t observe{};
  observe.request_id = request_id;
  observe.num_frames = task_.observe_frames;
  observe.after_utime = after_utime;
  if (volume_center_W != nullptr) {
    observe.recenter = true;
    for (int i = 0; i < 3; ++i) observe.volume_center_W[i] = (*volume_center_W)[i];
  }
  for (int failed = 0;; ++failed) {
    const request_ack_t ack = RequestWithAck(channels_.observe, observe.request_id, params_.observe,
                                             [&] {
                                               observe.utime = NowUtime();
                                               bus_.Publish(channels_.observe, observe);
                                             },
                                             "OBSERVE");
    // Only a shortage of frames is worth another try (a failure after the
    // frames, such as the collision map's, would come again).
    const bool short_of_frames =
        ack.status == request_ack_t::STATUS_FAILED && ack.frames_integrated < observe.num_frames;
    if (!short_of_frames || failed >= params_.observe_failed_retries) return ack;
    // The arm still stands where it was: later frames can make it up. A new
    // id, as the tsdf answers a repeated one from its cache.
    FRONTEL_LOG(Warn) << ack.error << "; OBSERVE again (" << failed + 1 << " of " << params_.observe_failed_retries
                      << ")";
    observe.request_id = NewRequestId();
  }
}

void NbvTask::RecordMapSize(IterationRecord* record, int64_t map_version) {
  const Impl& m = *impl_;
  // WaitMapVersion saw the MAP_STATUS listing the step's delta, so the
  // latest counts are of that version or a later one (none comes before
  // the next OBSERVE).
  if (m.map_size_version < map_version) return;
  record->surfels = m.map_surfels;
  record->frontels = m.map_frontels;
}

void NbvTask::Save() {
  progress_.wall_s += impl_->wall.ElapsedSeconds();
  impl_->wall.Restart();
  progress_.contacts = static_cast<int>(impl_->contact_trajectories.size());
  SaveProgress(progress_, progress_file_);
}

void NbvTask::Initialise() {
  Impl& m = *impl_;
  PublishStatus(task_status_t::STATE_INITIALISING, "initial scan");
  // Before anything is observed only the fixtures and the arm itself are
  // known: the scan path is the user's (as in the paper), checked for those.
  auto move_straight = [&](const std::vector<double>& target, const std::string& what) {
    const Eigen::VectorXd q0 = CurrentJoints();
    const Eigen::VectorXd goal = Eigen::Map<const Eigen::VectorXd>(target.data(), static_cast<Eigen::Index>(target.size()));
    if (goal.size() != q0.size()) {
      throw std::runtime_error(what + " has " + std::to_string(goal.size()) + " joints, the arm " +
                               std::to_string(q0.size()));
    }
    if ((goal - q0).cwiseAbs().maxCoeff() < 1e-3) return;
    std::string why;
    if (!m.checker->SegmentFree(q0, goal, params_.planner.check_step_rad, &why)) {
      throw std::runtime_error(what + ": the straight move collides (" + why + ")");
    }
    double s = 0;
    const std::string failure = Execute({q0, goal}, &s);
    if (!failure.empty()) throw std::runtime_error(what + ": " + failure);
  };
  if (!task_.start_positions_rad.empty()) move_straight(task_.start_positions_rad, "start_positions_rad");
  for (size_t i = 0; i < task_.initial_scan_rad.size(); ++i) {
    const std::string what = "initial_scan_rad[" + std::to_string(i) + "]";
    move_straight(task_.initial_scan_rad[i], what);
    int64_t rest_utime = 0;
    CurrentJoints(&rest_utime);
    const request_ack_t ack = Observe(NewRequestId(), rest_utime);
    if (ack.status != request_ack_t::STATUS_OK) throw std::runtime_error(what + ": OBSERVE failed: " + ack.error);
    FRONTEL_LOG(Info) << "initial scan " << i + 1 << "/" << task_.initial_scan_rad.size() << ": "
                      << ack.frames_integrated << " frames";
  }
  PublishStatus(task_status_t::STATE_INITIALISING, "POI_INIT");
  if (progress_.poi_init_request_id == 0) progress_.poi_init_request_id = NewRequestId();
  if (progress_.initial_observe_request_id == 0) progress_.initial_observe_request_id = NewRequestId();
  Save();
  poi_init_t init{};
  init.request_id = progress_.poi_init_request_id;
  init.pois = PoisToLcm(task_.pois);
  init.num_pois = static_cast<int32_t>(init.pois.size());
  const request_ack_t init_ack = RequestWithAck(channels_.poi_init, init.request_id, params_.poi_init, [&] {
    init.utime = NowUtime();
    bus_.Publish(channels_.poi_init, init);
  }, "POI_INIT");
  if (init_ack.status != request_ack_t::STATUS_OK) throw std::runtime_error("POI_INIT failed: " + init_ack.error);
  WaitMapVersion(init_ack.delta_id);

  PublishStatus(task_status_t::STATE_OBSERVING, "first view");
  int64_t rest_utime = 0;
  const Eigen::VectorXd q = CurrentJoints(&rest_utime);
  m.arm_configurations.push_back(q);
  const request_ack_t ack = Observe(progress_.initial_observe_request_id, rest_utime);
  if (ack.status != request_ack_t::STATUS_OK) throw std::runtime_error("first OBSERVE failed: " + ack.error);
  progress_.map_version = WaitMapVersion(ack.delta_id);
  progress_.initial_unknown_voxels = ack.unknown_voxels_in_pois;
  m.unknown = ack.unknown_voxels_in_pois;
  UseCollisionMap(ack.request_id);
  m.shown_map_version = progress_.map_version;
  progress_.initialised = true;
  Save();
  std::printf("frontel-executive: task %s (%s): first view: %ld unknown voxels in %zu POIs\n",
              task_.task_id.c_str(), task_.method.c_str(), static_cast<long>(ack.unknown_voxels_in_pois),
              task_.pois.size());
  std::fflush(stdout);
}

TaskProgress NbvTask::Run(bool resume) {
  Impl& m = *impl_;
  fs::create_directories(params_.state_dir);
  bool resumed = false;
  if (resume && fs::exists(progress_file_)) {
    try {
      TaskProgress saved = LoadProgress(progress_file_);
      if (!saved.finished && saved.task_id == task_.task_id && saved.method == task_.method) {
        progress_ = std::move(saved);
        ++progress_.restarts;
        resumed = true;
        FRONTEL_LOG(Info) << "resuming task " << task_.task_id << " after view " << progress_.iterations.size()
                          << " (" << progress_file_ << ")";
        for (const auto& r : progress_.iterations) {
          if (r.q.size() == static_cast<size_t>(world_.robot->num_joints())) {
            m.arm_configurations.push_back(Eigen::Map<const Eigen::VectorXd>(r.q.data(), r.q.size()));
          }
        }
      }
    } catch (const std::exception& e) {
      FRONTEL_LOG(Warn) << e.what() << ": starting the task afresh";
    }
  }
  if (!resumed) {
    progress_ = TaskProgress{};
    progress_.task_id = task_.task_id;
    progress_.method = task_.method;
    const std::string stamp = std::to_string(NowUtime() / 1000000);
    progress_.run_folder = (fs::path(params_.report_dir) / (task_.task_id + "-" + task_.method + "-" + stamp)).string();
  }
  fs::create_directories(progress_.run_folder);
  try {
    if (!progress_.initialised) Initialise();
    if (m.shown_map_version < 0) {
      m.shown_map_version = progress_.iterations.empty() ? progress_.map_version : progress_.iterations.back().map_version;
    }
    BuildCandidates();
    while (static_cast<int>(progress_.iterations.size()) < task_.max_iterations) {
      while (m.paused) SpinOrAbort([&] { return !m.paused; }, 1.0, "TASK_COMMAND resume");
      IterationRecord record;
      record.iteration = static_cast<int>(progress_.iterations.size()) + 1;
      if (m.collision_map_in_use < 0) {
        // Resumed: observe from where the arm stands, which brings a fresh
        // collision map and the map version to score on.
        PublishStatus(task_status_t::STATE_OBSERVING, "resuming");
        int64_t rest_utime = 0;
        m.arm_configurations.push_back(CurrentJoints(&rest_utime));
        const request_ack_t ack = Observe(NewRequestId(), rest_utime);
        if (ack.status != request_ack_t::STATUS_OK) throw std::runtime_error("OBSERVE on resuming failed: " + ack.error);
        progress_.map_version = WaitMapVersion(ack.delta_id);
        m.unknown = ack.unknown_voxels_in_pois;
        UseCollisionMap(ack.request_id);
      }
      PublishStatus(task_status_t::STATE_SCORING, std::string(MethodLabel(task_.Method())) + " on " +
                                                      std::to_string(candidates_.size()) + " views");
      AnnounceCandidates();
      for (auto& c : candidates_) c.gain = 0;
      std::vector<size_t> order;
      if (task_.Scored()) {
        for (const auto& [name, s] : Score(progress_.map_version)) record.phase_s[name] = s;
        record.best_gain = 0;
        std::vector<float> gains;
        for (const auto& c : candidates_) {
          gains.push_back(c.gain);
          record.best_gain = std::max<double>(record.best_gain, c.gain);
          auto& poi_best = record.best_gain_by_poi[c.poi_name];
          poi_best = std::max<double>(poi_best, c.gain);
        }
        m.best_gain = static_cast<float>(record.best_gain);
        if (record.best_gain < task_.MinGain()) {
          progress_.stop_reason = "best gain " + std::to_string(record.best_gain) + " below " +
                                  std::to_string(task_.MinGain());
          break;
        }
        order = ByDecreasingGain(gains);
      } else {
        // The random baseline: no gains; the views not yet taken in a seeded order.
        std::set<size_t> taken;
        for (const auto& r : progress_.iterations) {
          if (r.chosen_view >= 0) taken.insert(static_cast<size_t>(r.chosen_view));
        }
        order = RandomOrder(candidates_.size(), task_.seed, record.iteration, taken);
      }
      PublishStatus(task_status_t::STATE_MOVING, "trying candidates");
      bool below_threshold = false;
      if (!MoveToBest(order, &record, &below_threshold)) {
        // The NBV is the best feasible view (the paper plans in decreasing gain).
        progress_.stop_reason = below_threshold ? "the best feasible view gains less than " +
                                                      std::to_string(task_.MinGain()) + " ("
                                                : "no feasible view among the candidates (";
        progress_.stop_reason += std::to_string(record.attempts) + " tried: ";
        for (const auto& [why, n] : record.failures) progress_.stop_reason += why + " x" + std::to_string(n) + "; ";
        progress_.stop_reason += ")";
        break;
      }
      PublishStatus(task_status_t::STATE_OBSERVING, "view " + std::to_string(record.iteration));
      const Stopwatch observe_clock;
      int64_t rest_utime = 0;
      CurrentJoints(&rest_utime);
      // The volume the view was scored with, so the view sees what its gain counted.
      const Eigen::Vector3d center = candidates_[static_cast<size_t>(record.chosen_view)].volume_center_W;
      const request_ack_t ack = Observe(NewRequestId(), rest_utime, &center);
      if (ack.status != request_ack_t::STATUS_OK) throw std::runtime_error("OBSERVE failed: " + ack.error);
      record.frames_integrated = ack.frames_integrated;
      record.unknown_voxels = ack.unknown_voxels_in_pois;
      m.unknown = ack.unknown_voxels_in_pois;
      record.phase_s["observe"] = observe_clock.ElapsedSeconds();
      const Stopwatch map_clock;
      record.map_version = progress_.map_version = WaitMapVersion(ack.delta_id);
      UseCollisionMap(ack.request_id);
      record.phase_s["map"] = map_clock.ElapsedSeconds();
      RecordMapSize(&record, record.map_version);
      progress_.iterations.push_back(record);
      m.target.reset();
      m.shown_map_version = record.map_version;
      Save();
      std::printf(
          "frontel-executive: view %d/%d  best gain %.5g  view %d (%s) gain %.5g  tried %d  planning %.2f s  "
          "unknown voxels %ld\n",
          record.iteration, task_.max_iterations, record.best_gain, record.chosen_view, record.chosen_poi.c_str(),
          record.chosen_gain, record.attempts, record.phase_s["planning"], static_cast<long>(record.unknown_voxels));
      std::fflush(stdout);
      if (on_iteration) on_iteration(record);
    }
    if (progress_.stop_reason.empty()) progress_.stop_reason = "reached " + std::to_string(task_.max_iterations) + " views";
    progress_.finished = true;
    Save();
    WriteReport(progress_, task_, (fs::path(progress_.run_folder)).string());
    PublishStatus(task_status_t::STATE_DONE, progress_.stop_reason);
  } catch (const TaskAborted& e) {
    progress_.stop_reason = e.what();
    Save();  // not finished: a later run resumes
    WriteReport(progress_, task_, progress_.run_folder);
    PublishStatus(task_status_t::STATE_FAILED, e.what());
    throw;
  } catch (const std::exception& e) {
    progress_.stop_reason = std::string("failed: ") + e.what();
    Save();
    WriteReport(progress_, task_, progress_.run_folder);
    PublishStatus(task_status_t::STATE_FAILED, e.what());
    throw;
  }
  return progress_;
}

}  // namespace frontel::executive
