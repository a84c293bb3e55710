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
  if (task_.stations.empty()) {
    Station fixed;  // the base at W serves every POI
    fixed.name = "base";
    fixed.initial_scan_rad = task_.initial_scan_rad;
    stations_.push_back(std::move(fixed));
  }
  for (const TaskStation& t : task_.stations) {
    Station station;
    station.name = t.name;
    station.moves_base = true;
    station.X_WB = t.X_WB();
    station.listed_pois = t.pois;
    station.initial_scan_rad = t.initial_scan_rad.empty() ? task_.initial_scan_rad : t.initial_scan_rad;
    station.max_views = t.max_views;
    stations_.push_back(std::move(station));
  }
}

int NbvLoop::StationViews(size_t s) const {
  int views = 0;
  for (const auto& r : progress_.iterations) views += r.station == static_cast<int>(s);
  return views;
}

void NbvLoop::ArriveAt(size_t s, bool travel) {
  const Station& station = stations_[s];
  const std::string what = "station " + station.name;
  // Where the base stands as far as the loop knows: the previous station
  // (or W, where a mobile base starts) on a fresh arrival, else this one.
  const Eigen::Isometry3d X_WB_before =
      !travel ? station.X_WB : s > 0 ? stations_[s - 1].X_WB : Eigen::Isometry3d::Identity();
  ports_.plan.SetBasePose(X_WB_before);
  if (travel && !task_.travel_rad.empty()) {
    // Planned (RRT-Connect through what is known): from a view the straight
    // joint move sweeps through space no camera has seen.
    const Eigen::VectorXd q0 = ports_.arm.Read().q;
    const Eigen::VectorXd goal = Eigen::Map<const Eigen::VectorXd>(
        task_.travel_rad.data(), static_cast<Eigen::Index>(task_.travel_rad.size()));
    if (goal.size() != q0.size()) {
      throw std::runtime_error("travel_rad has " + std::to_string(goal.size()) + " joints, the arm " +
                               std::to_string(q0.size()));
    }
    if ((goal - q0).cwiseAbs().maxCoeff() >= 1e-3) {
      if (!have_collision_map_) {
        MoveStraight(task_.travel_rad, what + ": travel_rad");  // nothing observed yet: the user's move
      } else {
        MotionAttempt motion;
        for (int attempt = 0; attempt < kTravelPlanAttempts && motion.path.empty(); ++attempt) {
          motion = ports_.plan.PlanToJoints(q0, goal);
        }
        std::vector<Eigen::VectorXd> path = motion.path;
        if (path.empty()) {
          // Back the way the arm came since it arrived at the last station
          // (every motion it executed there, reversed: space it has been in),
          // which ends where it arrived, at travel_rad.
          FRONTEL_LOG(Warn) << what << ": no path to travel_rad (" << motion.failure << "): retracing "
                            << executed_paths_.size() << " motions";
          for (auto it = executed_paths_.rbegin(); it != executed_paths_.rend(); ++it) {
            for (auto p = it->rbegin(); p != it->rend(); ++p) {
              if (path.empty() || (path.back() - *p).cwiseAbs().maxCoeff() > 1e-9) path.push_back(*p);
            }
          }
          if (path.empty() || (path.back() - goal).cwiseAbs().maxCoeff() > 1e-3) {
            throw std::runtime_error(what + ": no path to travel_rad (" + motion.failure +
                                     ") and the way back does not end there");
          }
        }
        double seconds = 0;
        const std::string failure = Execute(path, &seconds);
        if (!failure.empty()) throw std::runtime_error(what + ": travel_rad: " + failure);
      }
    }
  }
  // From here until the station's first view the arm moves on the user's
  // path (its scan), checked against the fixtures and the arm itself only,
  // as at the first station: the map so far holds the new cell as unknown,
  // which the collision map makes an obstacle.
  ports_.plan.UseCollisionMap(nullptr);
  have_collision_map_ = false;
  // The arm as it stands must be free of the fixtures at the new base
  // before the base goes there (they are in W).
  const Eigen::VectorXd q = ports_.arm.Read().q;
  ports_.plan.SetBasePose(station.X_WB);
  const std::string blocked = ports_.plan.StraightMoveBlocked(q, q);
  if (!blocked.empty()) {
    ports_.plan.SetBasePose(X_WB_before);
    throw std::runtime_error(what + ": the arm would stand in collision there (" + blocked + ")");
  }
  Show(LoopState::kMoving, what + ": moving the base");
  double seconds = 0;
  const std::string failure = ports_.arm.MoveBase(station.X_WB, &seconds);
  if (!failure.empty()) {
    ports_.plan.SetBasePose(X_WB_before);
    throw std::runtime_error(what + ": " + failure);
  }
  ports_.plan.ArmWasAt(q);
  executed_paths_.clear();  // the way back from here starts at travel_rad
  const Eigen::Vector3d p = station.X_WB.translation();
  FRONTEL_LOG(Info) << what << ": the base at [" << p.x() << ", " << p.y() << ", " << p.z() << "] after " << seconds
                    << " s";
}

std::vector<size_t> NbvLoop::ChoosePois(size_t s) {
  const Station& station = stations_[s];
  std::vector<size_t> chosen;
  auto index_of = [&](const std::string& name) {
    for (size_t p = 0; p < task_.pois.size(); ++p) {
      if (task_.pois[p].name == name) return p;
    }
    throw std::runtime_error("station " + station.name + ": no POI named '" + name + "'");
  };
  if (!station.moves_base) {
    for (size_t p = 0; p < task_.pois.size(); ++p) chosen.push_back(p);
    return chosen;
  }
  if (!station.listed_pois.empty()) {
    for (const auto& name : station.listed_pois) chosen.push_back(index_of(name));
    return chosen;
  }
  // Those no station lists and no earlier station served, reachable from here.
  std::set<std::string> taken;
  for (const Station& other : stations_) taken.insert(other.listed_pois.begin(), other.listed_pois.end());
  for (size_t k = 0; k < s && k < progress_.stations.size(); ++k) {
    taken.insert(progress_.stations[k].pois.begin(), progress_.stations[k].pois.end());
  }
  const Eigen::VectorXd q = ports_.arm.Read().q;
  for (size_t p = 0; p < task_.pois.size(); ++p) {
    if (taken.count(task_.pois[p].name)) continue;
    std::set<std::pair<int, int>> viewpoints;
    for (const auto& v : SampleViewSphere(task_.pois[p].center_W, static_cast<int>(p), task_.views)) {
      if (!viewpoints.count({v.latitude_index, v.longitude_index}) && ports_.plan.Reachable(v.X_WC, q)) {
        viewpoints.insert({v.latitude_index, v.longitude_index});
      }
    }
    FRONTEL_LOG(Info) << "station " << station.name << ": POI " << task_.pois[p].name << " has " << viewpoints.size()
                      << " viewpoints with an IK solution (" << task_.min_reachable_viewpoints << " make it served here)";
    if (static_cast<int>(viewpoints.size()) >= task_.min_reachable_viewpoints) chosen.push_back(p);
  }
  return chosen;
}

void NbvLoop::RunStations() {
  bool out_of_views = false;
  while (progress_.station < stations_.size()) {
    const size_t s = progress_.station;
    const Station& station = stations_[s];
    if (progress_.stations.size() <= s) {
      StationRecord fresh;
      fresh.name = station.name;
      progress_.stations.push_back(fresh);
    }
    if (!progress_.stations[s].done) {
      if (station.moves_base) ArriveAt(s, !progress_.initialised);
      if (!progress_.initialised) {
        std::vector<std::string> names;
        for (const size_t p : ChoosePois(s)) names.push_back(task_.pois[p].name);
        progress_.stations[s].pois = names;
        Save();
      }
      station_pois_.clear();
      for (const auto& name : progress_.stations[s].pois) {
        for (size_t p = 0; p < task_.pois.size(); ++p) {
          if (task_.pois[p].name == name) station_pois_.push_back(p);
        }
      }
      station_stop_.clear();
      if (station_pois_.empty()) {
        station_stop_ = "no POI to serve (none reachable that another station does not serve)";
      } else {
        if (!progress_.initialised) Initialise();
        if (status_.map_version < 0) {
          status_.map_version =
              progress_.iterations.empty() ? progress_.map_version : progress_.iterations.back().map_version;
        }
        BuildCandidates();
        while (true) {
          if (static_cast<int>(progress_.iterations.size()) >= task_.max_iterations) {
            station_stop_ = "reached " + std::to_string(task_.max_iterations) + " views";
            out_of_views = true;
            break;
          }
          if (station.max_views > 0 && StationViews(s) >= station.max_views) {
            station_stop_ = "reached " + std::to_string(station.max_views) + " views at the station";
            break;
          }
          if (!Iterate()) break;
        }
      }
      StationRecord& record = progress_.stations[s];
      record.stop_reason = station_stop_;
      record.views = StationViews(s);
      if (!station_pois_.empty()) record.final_unknown_voxels = status_.unknown_voxels_in_pois;
      record.done = true;
      if (station.moves_base) {
        FRONTEL_LOG(Info) << "station " << station.name << " done: " << record.views << " views of "
                          << record.pois.size() << " POIs; " << record.stop_reason;
      }
      Save();
    }
    if (out_of_views || s + 1 == stations_.size()) break;
    progress_.station = s + 1;
    progress_.initialised = false;
    progress_.poi_init_request_id = 0;
    progress_.initial_observe_request_id = 0;
    Save();
  }
  if (task_.stations.empty()) {
    progress_.stop_reason = progress_.stations.empty() ? station_stop_ : progress_.stations.front().stop_reason;
    return;
  }
  std::set<std::string> served;
  for (const auto& r : progress_.stations) served.insert(r.pois.begin(), r.pois.end());
  progress_.unserved_pois.clear();
  for (const Poi& poi : task_.pois) {
    if (!served.count(poi.name)) progress_.unserved_pois.push_back(poi.name);
  }
  progress_.stop_reason = out_of_views ? "reached " + std::to_string(task_.max_iterations) + " views at station " +
                                             progress_.stations.back().name
                                       : "visited " + std::to_string(progress_.stations.size()) + " stations";
  if (!progress_.unserved_pois.empty()) {
    progress_.stop_reason += "; POIs no station served:";
    for (const auto& name : progress_.unserved_pois) progress_.stop_reason += " " + name;
  }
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
  executed_paths_.push_back(path);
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
  const size_t s = progress_.station;
  const Station& station = stations_[s];
  const std::string at = station.moves_base ? "station " + station.name + ": " : "";
  std::vector<Poi> pois;
  for (const size_t p : station_pois_) pois.push_back(task_.pois[p]);
  Show(LoopState::kInitialising, at + "initial scan");
  // Before anything is observed only the fixtures and the arm itself are
  // known: the scan path is the user's (as in the paper), checked for those
  // (at a later station also against what the earlier ones observed).
  if (s == 0 && !task_.start_positions_rad.empty()) MoveStraight(task_.start_positions_rad, "start_positions_rad");
  const auto& scan = station.initial_scan_rad;
  for (size_t i = 0; i < scan.size(); ++i) {
    const std::string what = at + "initial_scan_rad[" + std::to_string(i) + "]";
    MoveStraight(scan[i], what);
    ObserveQuery query;
    query.request_id = NewRequestId();
    query.after_utime = ports_.arm.Read().utime;
    query.num_frames = task_.observe_frames;
    const ObserveAck ack = ports_.observe.Observe(query);
    if (!ack.ok) throw std::runtime_error(what + ": OBSERVE failed: " + ack.error);
    FRONTEL_LOG(Info) << at << "initial scan " << i + 1 << "/" << scan.size() << ": "
                      << ack.frames_integrated << " frames";
  }
  Show(LoopState::kInitialising, at + "POI_INIT");
  if (progress_.poi_init_request_id == 0) progress_.poi_init_request_id = NewRequestId();
  if (progress_.initial_observe_request_id == 0) progress_.initial_observe_request_id = NewRequestId();
  Save();
  const ObserveAck init = ports_.observe.InitPois(progress_.poi_init_request_id, pois);
  if (!init.ok) throw std::runtime_error("POI_INIT failed: " + init.error);
  ports_.observe.WaitMapVersion(init.delta_id);

  Show(LoopState::kObserving, at + "first view");
  ports_.plan.ArmWasAt(ports_.arm.Read().q);
  const Observed first = ObserveAtRest(progress_.initial_observe_request_id, nullptr, "first OBSERVE");
  if (s == 0) progress_.initial_unknown_voxels = first.ack.unknown_voxels_in_pois;
  progress_.stations[s].initial_unknown_voxels = first.ack.unknown_voxels_in_pois;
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
  for (const size_t p : station_pois_) {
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
  record.station = static_cast<int>(progress_.station);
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
      station_stop_ =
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
    station_stop_ = below_threshold ? "the best feasible view gains less than " + std::to_string(task_.MinGain()) + " ("
                                    : "no feasible view among the candidates (";
    station_stop_ += std::to_string(record.attempts) + " tried: ";
    for (const auto& [why, n] : record.failures) station_stop_ += why + " x" + std::to_string(n) + "; ";
    station_stop_ += ")";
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
          if (r.station >= 0 && static_cast<size_t>(r.station) < stations_.size()) {
            ports_.plan.SetBasePose(stations_[static_cast<size_t>(r.station)].X_WB);
          }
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
    RunStations();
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
