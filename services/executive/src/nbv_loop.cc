#include "frontel/executive/nbv_loop.h"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <tuple>

#include "frontel/common/log.h"
#include "frontel/common/request_id.h"
#include "frontel/executive/candidate_order.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

/// A planner or arm failure text reduced to its kind, for the attempt tally.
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

}  // namespace

NbvLoop::NbvLoop(TaskSpec task, const robot::RobotModel& robot, NbvLoopSettings settings, NbvPorts ports)
    : task_(std::move(task)), robot_(robot), settings_(std::move(settings)), ports_(ports) {
  if (task_.pois.empty()) throw std::invalid_argument("task " + task_.task_id + ": no POIs");
  progress_file_ = (fs::path(settings_.state_dir) / (task_.task_id + "-" + task_.method + ".json")).string();
}

void NbvLoop::Show(LoopState state, const std::string& message) {
  status_.state = state;
  status_.message = message;
  status_.iteration = static_cast<int>(progress_.iterations.size());
  ports_.status.Show(status_, true);
}

void NbvLoop::Save() {
  progress_.wall_s += wall_.ElapsedSeconds();
  wall_.Restart();
  progress_.contacts = ports_.arm.Contacts();
  SaveProgress(progress_, progress_file_);
}

std::string NbvLoop::Execute(const std::vector<Eigen::VectorXd>& path, double* seconds) {
  const JointTrajectory planned = TimeParametrize(robot_, path, settings_.timing, NewRequestId());
  const std::string failure = ports_.arm.Execute(planned, seconds);
  if (!failure.empty()) return failure;
  // Where the arm went is now known to be free of obstacles (self filter).
  Eigen::VectorXd last = path.front();
  ports_.plan.ArmWasAt(last);
  for (const auto& point : planned.points) {
    if ((point.positions - last).cwiseAbs().maxCoeff() >= 0.03) {
      last = point.positions;
      ports_.plan.ArmWasAt(last);
    }
  }
  ports_.plan.ArmWasAt(path.back());
  return "";
}

void NbvLoop::UseCollisionMap(int64_t observe_request_id) {
  std::shared_ptr<octomap::OcTree> tree = ports_.observe.CollisionMap(observe_request_id);
  if (!progress_.run_folder.empty()) {
    // What the planner saw, for octovis or `frontel-executive slices`.
    tree->writeBinary((fs::path(progress_.run_folder) / "collision_map.bt").string());
  }
  const size_t leaves = tree->getNumLeafNodes();
  const size_t freed = ports_.plan.UseCollisionMap(std::move(tree));
  FRONTEL_LOG(Info) << "collision map of OBSERVE " << observe_request_id << ": " << leaves << " leaves, " << freed
                    << " cells freed where the arm has been and in known-free space";
  have_collision_map_ = true;
}

NbvLoop::Observed NbvLoop::ObserveAtRest(int64_t request_id, const Eigen::Vector3d* volume_center_W,
                                         const std::string& what) {
  Observed out;
  const Stopwatch observe_clock;
  ObserveQuery query;
  query.request_id = request_id;
  query.after_utime = ports_.arm.Read().utime;
  query.num_frames = task_.observe_frames;
  if (volume_center_W != nullptr) query.volume_center_W = *volume_center_W;
  out.ack = ports_.observe.Observe(query);
  if (!out.ack.ok) throw std::runtime_error(what + " failed: " + out.ack.error);
  status_.unknown_voxels_in_pois = out.ack.unknown_voxels_in_pois;
  out.observe_s = observe_clock.ElapsedSeconds();
  const Stopwatch map_clock;
  out.map = ports_.observe.WaitMapVersion(out.ack.delta_id);
  progress_.map_version = out.map.version;
  UseCollisionMap(out.ack.request_id);
  out.map_s = map_clock.ElapsedSeconds();
  return out;
}

void NbvLoop::MoveStraight(const std::vector<double>& target, const std::string& what) {
  const Eigen::VectorXd q0 = ports_.arm.Read().q;
  const Eigen::VectorXd goal =
      Eigen::Map<const Eigen::VectorXd>(target.data(), static_cast<Eigen::Index>(target.size()));
  if (goal.size() != q0.size()) {
    throw std::runtime_error(what + " has " + std::to_string(goal.size()) + " joints, the arm " +
                             std::to_string(q0.size()));
  }
  if ((goal - q0).cwiseAbs().maxCoeff() < 1e-3) return;
  const std::string blocked = ports_.plan.StraightMoveBlocked(q0, goal);
  if (!blocked.empty()) throw std::runtime_error(what + ": the straight move collides (" + blocked + ")");
  double s = 0;
  const std::string failure = Execute({q0, goal}, &s);
  if (!failure.empty()) throw std::runtime_error(what + ": " + failure);
}

void NbvLoop::Initialise() {
  Show(LoopState::kInitialising, "initial scan");
  // Before anything is observed only the fixtures and the arm itself are
  // known: the scan path is the user's (as in the paper), checked for those.
  if (!task_.start_positions_rad.empty()) MoveStraight(task_.start_positions_rad, "start_positions_rad");
  for (size_t i = 0; i < task_.initial_scan_rad.size(); ++i) {
    const std::string what = "initial_scan_rad[" + std::to_string(i) + "]";
    MoveStraight(task_.initial_scan_rad[i], what);
    ObserveQuery query;
    query.request_id = NewRequestId();
    query.after_utime = ports_.arm.Read().utime;
    query.num_frames = task_.observe_frames;
    const ObserveAck ack = ports_.observe.Observe(query);
    if (!ack.ok) throw std::runtime_error(what + ": OBSERVE failed: " + ack.error);
    FRONTEL_LOG(Info) << "initial scan " << i + 1 << "/" << task_.initial_scan_rad.size() << ": "
                      << ack.frames_integrated << " frames";
  }
  Show(LoopState::kInitialising, "POI_INIT");
  if (progress_.poi_init_request_id == 0) progress_.poi_init_request_id = NewRequestId();
  if (progress_.initial_observe_request_id == 0) progress_.initial_observe_request_id = NewRequestId();
  Save();
  const ObserveAck init = ports_.observe.InitPois(progress_.poi_init_request_id, task_.pois);
  if (!init.ok) throw std::runtime_error("POI_INIT failed: " + init.error);
  ports_.observe.WaitMapVersion(init.delta_id);

  Show(LoopState::kObserving, "first view");
  ports_.plan.ArmWasAt(ports_.arm.Read().q);
  const Observed first = ObserveAtRest(progress_.initial_observe_request_id, nullptr, "first OBSERVE");
  progress_.initial_unknown_voxels = first.ack.unknown_voxels_in_pois;
  status_.map_version = progress_.map_version;
  progress_.initialised = true;
  Save();
  if (on_first_view) on_first_view(first.ack.unknown_voxels_in_pois);
}

void NbvLoop::BuildCandidates() {
  candidates_.clear();
  // What frontel-tsdf announces, never its config or code (DESIGN.md §5).
  const VolumeGrid grid = ports_.observe.AnnouncedGrid();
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
  sphere_candidates_ = candidates_;
  if (task_.prefilter_reachable) {
    // Whole viewpoints only (POI, latitude, longitude): one stays when some
    // roll of it has an IK solution. A viewpoint's gains do not depend on the
    // other viewpoints scored (the scorer renders its rolls together), and
    // a view without an IK solution is refused whatever the arm's state
    // (the closed form's solutions exist or not regardless of q), so the
    // view chosen is the one chosen without the filter.
    const Eigen::VectorXd q = ports_.arm.Read().q;
    const size_t before = candidates_.size();
    auto viewpoint = [](const Candidate& c) {
      return std::make_tuple(c.view.poi_index, c.view.latitude_index, c.view.longitude_index);
    };
    std::set<std::tuple<int, int, int>> reachable;
    size_t with_ik = 0;
    for (const Candidate& c : candidates_) {
      if (ports_.plan.Reachable(c.view.X_WC, q)) {
        reachable.insert(viewpoint(c));
        ++with_ik;
      }
    }
    candidates_.erase(std::remove_if(candidates_.begin(), candidates_.end(),
                                     [&](const Candidate& c) { return reachable.count(viewpoint(c)) == 0; }),
                      candidates_.end());
    FRONTEL_LOG(Info) << "reachability pre-filter: " << with_ik << " of " << before << " views have an IK solution; "
                      << candidates_.size() << " views of " << reachable.size()
                      << " viewpoints with one are scored";
  }
}

bool NbvLoop::MoveToBest(const std::vector<size_t>& order, IterationRecord* record, bool* below_threshold) {
  *below_threshold = false;
  double ik_s = 0, planning_s = 0;
  status_.candidates_tried = 0;
  status_.planning_s = 0;
  // The arm moves only while a trajectory runs: one fresh reading serves
  // every candidate refused before that (thousands per view, most without IK).
  Eigen::VectorXd q0 = ports_.arm.Read().q;
  for (const size_t index : order) {
    const Candidate& c = candidates_[index];
    if (task_.Scored() && (c.gain < task_.MinGain() || c.gain <= 0)) {  // the rest gain too little
      *below_threshold = true;
      break;
    }
    if (record->attempts >= task_.max_candidates) break;
    ++record->attempts;
    status_.candidates_tried = record->attempts;
    const MotionAttempt motion = ports_.plan.PlanTo(q0, c.view.X_WC);
    ik_s += motion.ik_s;
    planning_s += motion.planning_s;
    status_.planning_s = static_cast<float>(planning_s);
    Update();
    if (motion.path.empty()) {
      FRONTEL_LOG(Debug) << "view " << index << " (gain " << c.gain << "): " << motion.failure;
      ++record->failures[FailureKind(motion.failure)];
      continue;
    }
    status_.target = StatusView::Target{index, c, predicted_volume_m_, progress_.map_version};
    Show(LoopState::kMoving, "view " + std::to_string(index) + " of " + c.poi_name);
    double execution_s = 0;
    const std::string failure = Execute(motion.path, &execution_s);
    record->phase_s["execution"] += execution_s;
    if (!failure.empty()) {
      FRONTEL_LOG(Warn) << "view " << index << ": " << failure;
      ++record->failures[FailureKind(failure)];
      q0 = ports_.arm.Read().q;  // a fault may have left the arm part way
      continue;
    }
    record->chosen_view = static_cast<int>(index);
    record->chosen_gain = c.gain;
    record->chosen_poi = c.poi_name;
    record->X_WC = PoseVector(c.view.X_WC);
    const Eigen::VectorXd& q = motion.path.back();
    record->q.assign(q.data(), q.data() + q.size());
    break;
  }
  record->phase_s["ik"] = ik_s;
  record->phase_s["planning"] = planning_s;
  if (record->chosen_view < 0) status_.target.reset();
  return record->chosen_view >= 0;
}

bool NbvLoop::Iterate() {
  ports_.status.WaitWhilePaused();
  IterationRecord record;
  record.iteration = static_cast<int>(progress_.iterations.size()) + 1;
  if (!have_collision_map_) {
    // Resumed: observe from where the arm stands, which brings a fresh
    // collision map and the map version to score on.
    Show(LoopState::kObserving, "resuming");
    ports_.plan.ArmWasAt(ports_.arm.Read().q);
    ObserveAtRest(NewRequestId(), nullptr, "OBSERVE on resuming");
  }
  Show(LoopState::kScoring,
       std::string(MethodLabel(task_.Method())) + " on " + std::to_string(candidates_.size()) + " views");
  // Every view of the spheres, the pre-filter's dropped ones too: frontel-eval's
  // observability (and so its figures) does not depend on the filter.
  ports_.status.AnnounceCandidates(sphere_candidates_);
  for (auto& c : candidates_) c.gain = 0;
  std::vector<size_t> order;
  if (task_.Scored()) {
    ScoreQuery query;
    query.method = task_.Method();
    query.min_map_version = progress_.map_version;
    query.views = &candidates_;
    query.volume_edge_m = predicted_volume_m_;
    query.camera = task_.virtual_camera.Camera();
    const Scores scores = ports_.score.Score(query);
    if (scores.gains.size() != candidates_.size()) {
      throw std::runtime_error("the scoring gave " + std::to_string(scores.gains.size()) + " gains for " +
                               std::to_string(candidates_.size()) + " views");
    }
    for (const auto& [name, s] : scores.phase_s) record.phase_s[name] = s;
    record.best_gain = 0;
    std::vector<float> gains;
    for (size_t i = 0; i < candidates_.size(); ++i) {
      Candidate& c = candidates_[i];
      c.gain = std::isfinite(scores.gains[i]) ? scores.gains[i] : 0.0f;
      gains.push_back(c.gain);
      record.best_gain = std::max<double>(record.best_gain, c.gain);
      auto& poi_best = record.best_gain_by_poi[c.poi_name];
      poi_best = std::max<double>(poi_best, c.gain);
    }
    status_.best_gain = static_cast<float>(record.best_gain);
    if (record.best_gain < task_.MinGain()) {
      progress_.stop_reason =
          "best gain " + std::to_string(record.best_gain) + " below " + std::to_string(task_.MinGain());
      return false;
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
  Show(LoopState::kMoving, "trying candidates");
  bool below_threshold = false;
  if (!MoveToBest(order, &record, &below_threshold)) {
    // The NBV is the best feasible view (the paper plans in decreasing gain).
    progress_.stop_reason = below_threshold ? "the best feasible view gains less than " +
                                                  std::to_string(task_.MinGain()) + " ("
                                            : "no feasible view among the candidates (";
    progress_.stop_reason += std::to_string(record.attempts) + " tried: ";
    for (const auto& [why, n] : record.failures) progress_.stop_reason += why + " x" + std::to_string(n) + "; ";
    progress_.stop_reason += ")";
    return false;
  }
  Show(LoopState::kObserving, "view " + std::to_string(record.iteration));
  // The volume the view was scored with, so the view sees what its gain counted.
  const Eigen::Vector3d center = candidates_[static_cast<size_t>(record.chosen_view)].volume_center_W;
  const Observed observed = ObserveAtRest(NewRequestId(), &center, "OBSERVE");
  record.frames_integrated = observed.ack.frames_integrated;
  record.unknown_voxels = observed.ack.unknown_voxels_in_pois;
  record.phase_s["observe"] = observed.observe_s;
  record.phase_s["map"] = observed.map_s;
  record.map_version = observed.map.version;
  record.surfels = observed.map.surfels;
  record.frontels = observed.map.frontels;
  progress_.iterations.push_back(record);
  status_.target.reset();
  status_.map_version = record.map_version;
  Save();
  if (on_iteration) on_iteration(record);
  return true;
}

TaskProgress NbvLoop::Run(bool resume) {
  fs::create_directories(settings_.state_dir);
  bool resumed = false;
  if (resume && fs::exists(progress_file_)) {
    try {
      TaskProgress saved = LoadProgress(progress_file_);
      if (!saved.finished && saved.task_id == task_.task_id && saved.method == task_.method) {
        progress_ = std::move(saved);
        ++progress_.restarts;
        // Why the previous run ended is not why this one will: a task that
        // finishes after a resume says how it finished (found by the chaos
        // run: its report said "failed" for a task that completed).
        progress_.stop_reason.clear();
        resumed = true;
        FRONTEL_LOG(Info) << "resuming task " << task_.task_id << " after view " << progress_.iterations.size()
                          << " (" << progress_file_ << ")";
        for (const auto& r : progress_.iterations) {
          if (r.q.size() == static_cast<size_t>(robot_.num_joints())) {
            ports_.plan.ArmWasAt(Eigen::Map<const Eigen::VectorXd>(r.q.data(), static_cast<Eigen::Index>(r.q.size())));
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
    progress_.run_folder =
        (fs::path(settings_.report_dir) / (task_.task_id + "-" + task_.method + "-" + stamp)).string();
  }
  fs::create_directories(progress_.run_folder);
  wall_.Restart();
  auto end = [&](LoopState state) {
    Save();  // unfinished unless done: a later run resumes
    if (on_end) on_end(progress_);
    Show(state, state == LoopState::kDone ? progress_.stop_reason : status_.message);
  };
  try {
    if (!progress_.initialised) Initialise();
    if (status_.map_version < 0) {
      status_.map_version =
          progress_.iterations.empty() ? progress_.map_version : progress_.iterations.back().map_version;
    }
    BuildCandidates();
    while (static_cast<int>(progress_.iterations.size()) < task_.max_iterations && Iterate()) {
    }
    if (progress_.stop_reason.empty()) {
      progress_.stop_reason = "reached " + std::to_string(task_.max_iterations) + " views";
    }
    progress_.finished = true;
    end(LoopState::kDone);
  } catch (const TaskAborted& e) {
    progress_.stop_reason = e.what();
    status_.message = e.what();
    end(LoopState::kFailed);
    throw;
  } catch (const std::exception& e) {
    progress_.stop_reason = std::string("failed: ") + e.what();
    status_.message = e.what();
    end(LoopState::kFailed);
    throw;
  }
  return progress_;
}

}  // namespace frontel::executive
