#pragma once
// The NBV policy (paper Sec. III, DESIGN §2) without a bus: the initial
// scan, POI_INIT and a first view, then per iteration the candidates scored,
// tried in decreasing gain (or the random baseline's order) through
// planning until one is executed, observed from, and the stop rule. With
// stations (a mobile base, TaskSpec::stations) it does so at each station
// in turn for the POIs that station serves: the arm to travel_rad, the
// base moved, the station's initial scan, POI_INIT of its POIs, its first
// view and its views until its stop rule (the gain threshold, its
// max_views, no feasible view); the map and the volume carry over, and
// max_iterations bounds the views over all stations. It
// talks to the world through its ports (nbv_ports.h) and saves its progress
// after every completed step, so a restarted executive carries on from
// there (the saved request ids make the retried requests idempotent).

#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "frontel/common/time.h"
#include "frontel/executive/nbv_ports.h"
#include "frontel/executive/task_progress.h"
#include "frontel/executive/task_spec.h"
#include "frontel/executive/time_parametrization.h"
#include "frontel/robot/robot_model.h"

namespace frontel::executive {

struct NbvPorts {
  ScorePort& score;
  PlanPort& plan;
  ArmPort& arm;
  ObservePort& observe;
  StatusPort& status;
};

struct NbvLoopSettings {
  TimingParams timing;                                ///< time parametrisation of the planned paths
  std::string state_dir = "/tmp/frontel-executive";   ///< progress per task and method
  std::string report_dir = "/tmp/frontel-reports";    ///< a folder per run (progress.run_folder)
};

class NbvLoop {
 public:
  /// The robot model and the ports must outlive the loop.
  NbvLoop(TaskSpec task, const robot::RobotModel& robot, NbvLoopSettings settings, NbvPorts ports);

  /// Runs the task to its end. With resume, carries on from the saved
  /// progress of the same task and method if there is an unfinished one.
  /// Before the final status (kDone or kFailed) is shown, on_end runs with
  /// the final progress (the report). Throws TaskAborted or
  /// std::runtime_error after saving and showing why.
  TaskProgress Run(bool resume);

  /// After the first view (of each station): unknown voxels in its POIs.
  std::function<void(int64_t unknown_voxels)> on_first_view;
  /// After each completed iteration, with its record.
  std::function<void(const IterationRecord&)> on_iteration;
  /// Once the task ended, failed or was aborted, before the final status.
  std::function<void(const TaskProgress&)> on_end;

  const std::string& progress_file() const { return progress_file_; }
  const TaskProgress& progress() const { return progress_; }
  /// The candidates of the last scoring, in request order.
  const std::vector<Candidate>& candidates() const { return candidates_; }

 private:
  /// A station as the loop runs it (the task's, or one standing for the
  /// fixed base at W serving every POI, which moves no base).
  struct Station {
    std::string name;
    bool moves_base = false;
    Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
    std::vector<std::string> listed_pois;
    std::vector<std::vector<double>> initial_scan_rad;
    int max_views = 0;
  };
  /// Runs the stations from progress_.station on; sets progress_.stop_reason.
  void RunStations();
  /// The base to station s (the arm first to travel_rad when `travel`), the
  /// plan port told where it stands.
  void ArriveAt(size_t s, bool travel);
  /// The POIs station s serves (indices in task_.pois).
  std::vector<size_t> ChoosePois(size_t s);
  /// Views taken at station s so far.
  int StationViews(size_t s) const;
  void Initialise();
  void BuildCandidates();
  struct Observed {
    ObserveAck ack;
    MapVersion map;
    double observe_s = 0, map_s = 0;  ///< the two phases
  };
  /// OBSERVE where the arm now rests (the volume first re-centred on
  /// volume_center_W if given), then the map version holding it
  /// (progress_.map_version) and its collision map. `what` names the step
  /// in the error when the tsdf answers failed.
  Observed ObserveAtRest(int64_t request_id, const Eigen::Vector3d* volume_center_W, const std::string& what);
  /// One iteration: false when the stop rule ends the station (station_stop_ set).
  bool Iterate();
  /// Tries candidates in `order` until one is executed. Returns false when
  /// none is; *below_threshold then tells whether the rest gain less than
  /// the stop threshold (rather than running out of candidates).
  bool MoveToBest(const std::vector<size_t>& order, IterationRecord* record, bool* below_threshold);
  /// Executes a path (timed here); "" on success, else why not.
  std::string Execute(const std::vector<Eigen::VectorXd>& path, double* seconds);
  void MoveStraight(const std::vector<double>& target, const std::string& what);
  void UseCollisionMap(int64_t observe_request_id);
  /// A new state, shown at once.
  void Show(LoopState state, const std::string& message = "");
  /// Counters of the same state, shown with the next periodic status.
  void Update() { ports_.status.Show(status_, false); }
  void Save();

  TaskSpec task_;
  std::vector<Station> stations_;
  std::vector<size_t> station_pois_;  ///< the POIs of the current station (indices in task_.pois)
  std::string station_stop_;          ///< why the current station ended
  /// The paths executed since the base arrived at its station (the way back to travel_rad).
  std::vector<std::vector<Eigen::VectorXd>> executed_paths_;
  static constexpr int kTravelPlanAttempts = 3;  ///< RRT-Connect tries to travel_rad before retracing
  const robot::RobotModel& robot_;
  NbvLoopSettings settings_;
  NbvPorts ports_;
  std::string progress_file_;
  TaskProgress progress_;
  std::vector<Candidate> candidates_;
  std::vector<Candidate> sphere_candidates_;  ///< before the reachability pre-filter
  double predicted_volume_m_ = 0;  ///< edge of the volume each view is scored in
  bool have_collision_map_ = false;
  StatusView status_;
  Stopwatch wall_;  ///< since the last Save
};

}  // namespace frontel::executive
