#pragma once
// The NBV loop's ports: what the policy (nbv_loop.h) asks of the world, in
// our own types. The executive's bus adapter implements them over LCM
// (services/executive/service/bus_ports.h: one retry mechanism,
// frontel/bus/request.h); the loop's tests implement them in process.
//
//   ScorePort    the predicted gain of every candidate view (SCORE_REQUEST)
//   PlanPort     a collision-free path to a camera pose (IK, FCL, RRT-Connect;
//                ArmMotion in arm_motion.h is the real one)
//   ArmPort      where the arm is, and executing a timed trajectory
//   ObservePort  the tsdf's volume grid, POI_INIT, OBSERVE, the map version
//                holding a delta, the collision map of an OBSERVE
//   StatusPort   what the operator sees (TASK_STATUS, CANDIDATE_VIEWS) and
//                the operator's pause
//
// A port throws TaskAborted when the operator (or a stop signal) ends the
// task while it waits, and std::runtime_error naming what failed.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/joint_motion.h"
#include "frontel/common/poi.h"
#include "frontel/common/view_sampling.h"
#include "frontel/common/volume_grid.h"
#include "frontel/executive/task_spec.h"

namespace octomap {
class OcTree;
}

namespace frontel::executive {

/// Thrown when a TASK_COMMAND abort or a stop signal ends the task.
struct TaskAborted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// A candidate view with where it came from.
struct Candidate {
  CandidateView view;
  std::string poi_name;
  Eigen::Vector3d volume_center_W = Eigen::Vector3d::Zero();  ///< as the announced grid snaps the POI
  float gain = 0;
};

// --- score -------------------------------------------------------------

struct ScoreQuery {
  ScoringMethod method = ScoringMethod::kSrp;
  int64_t min_map_version = -1;                   ///< score on this map version or a later one
  const std::vector<Candidate>* views = nullptr;  ///< poses and volume centres, in request order
  double volume_edge_m = 0;                       ///< edge of the volume each view is predicted in
  PinholeCamera camera;                           ///< the virtual sensor
};

struct Scores {
  std::vector<float> gains;             ///< one per view, in request order (non-finite read as 0)
  std::map<std::string, double> phase_s;  ///< "score" and the scorer's phases ("score.render", ...)
};

class ScorePort {
 public:
  virtual ~ScorePort() = default;
  /// Every view's gain; throws when some view is left without one.
  virtual Scores Score(const ScoreQuery& query) = 0;
};

// --- plan --------------------------------------------------------------

struct MotionAttempt {
  std::vector<Eigen::VectorXd> path;  ///< joint waypoints from q0 to the goal; empty when none
  std::string failure;                ///< why not ("no IK solution", a planner message)
  double ik_s = 0, planning_s = 0;
};

class PlanPort {
 public:
  virtual ~PlanPort() = default;
  /// A collision-free path from q0 to a configuration that puts the camera at X_WC.
  virtual MotionAttempt PlanTo(const Eigen::VectorXd& q0, const Eigen::Isometry3d& X_WC) = 0;
  /// A collision-free path from q0 to the joint position `goal` (the arm's
  /// travel pose before its base moves).
  virtual MotionAttempt PlanToJoints(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) = 0;
  /// false only when no configuration, whatever the arm's state, puts the
  /// camera at X_WC (the reachability pre-filter's test).
  virtual bool Reachable(const Eigen::Isometry3d& X_WC, const Eigen::VectorXd& q0) = 0;
  /// "" when the straight joint move q0 -> goal is free of what is known, else why not.
  virtual std::string StraightMoveBlocked(const Eigen::VectorXd& q0, const Eigen::VectorXd& goal) = 0;
  /// Plans from now on with this map of the observed space (cells where the
  /// arm has been are freed in it first). Returns the cells freed. nullptr:
  /// against the fixtures and the arm itself only (a station's scan path).
  virtual size_t UseCollisionMap(std::shared_ptr<octomap::OcTree> tree) = 0;
  /// The arm stood at q (on its current base): space it took is free (the self filter).
  virtual void ArmWasAt(const Eigen::VectorXd& q) = 0;
  /// The arm's base stands at X_WB from now on (camera poses, link poses and
  /// reachability are taken from there); identity until told.
  virtual void SetBasePose(const Eigen::Isometry3d& X_WB) = 0;
};

// --- arm ---------------------------------------------------------------

struct ArmReading {
  Eigen::VectorXd q;  ///< joint positions in the robot model's order, rad
  int64_t utime = 0;  ///< when they held (not before the reading was asked for)
};

class ArmPort {
 public:
  virtual ~ArmPort() = default;
  /// A reading taken after the call began (a finished motion is over).
  virtual ArmReading Read() = 0;
  /// Runs the trajectory to its end: "" on success, else why not ("arm
  /// rejected: ...", "arm fault: ..."). *seconds: time it took.
  virtual std::string Execute(const JointTrajectory& trajectory, double* seconds) = 0;
  /// Trajectories during which the arm touched something, so far.
  virtual int Contacts() const = 0;
  /// Moves the arm's base to X_WB (the arm at rest): "" once it stands
  /// there, else why not ("base rejected: ..."). *seconds: time it took.
  virtual std::string MoveBase(const Eigen::Isometry3d& X_WB, double* seconds) = 0;
};

// --- observe -----------------------------------------------------------

struct ObserveQuery {
  int64_t request_id = 0;  ///< the same id on every retry (the tsdf answers it once)
  int64_t after_utime = 0; ///< fuse only frames taken after this
  int num_frames = 3;
  std::optional<Eigen::Vector3d> volume_center_W;  ///< re-centre the volume here first
};

/// The tsdf's answer to POI_INIT or OBSERVE.
struct ObserveAck {
  bool ok = false;
  std::string error;
  int64_t request_id = 0;  ///< the request answered (an OBSERVE sent again has a new one)
  int frames_integrated = 0;
  int64_t unknown_voxels_in_pois = -1;
  int64_t delta_id = 0;  ///< the map delta it produced (0: none)
};

/// The map version holding a delta, with the map's size at it where known.
struct MapVersion {
  int64_t version = -1;
  int64_t surfels = -1, frontels = -1;
};

class ObservePort {
 public:
  virtual ~ObservePort() = default;
  /// The volume grid the tsdf announces; throws when it announces none.
  virtual VolumeGrid AnnouncedGrid() = 0;
  virtual ObserveAck InitPois(int64_t request_id, const std::vector<Poi>& pois) = 0;
  virtual ObserveAck Observe(const ObserveQuery& query) = 0;
  /// Waits until the map holds the delta (0: any version); throws when it does not in time.
  virtual MapVersion WaitMapVersion(int64_t delta_id) = 0;
  /// The collision map the tsdf made for the OBSERVE (or the latest one,
  /// when that one does not come in time); throws when there is none at all.
  virtual std::shared_ptr<octomap::OcTree> CollisionMap(int64_t observe_request_id) = 0;
};

// --- status ------------------------------------------------------------

enum class LoopState { kIdle, kInitialising, kScoring, kMoving, kObserving, kDone, kFailed };

/// What the operator is shown of the task (TASK_STATUS).
struct StatusView {
  LoopState state = LoopState::kIdle;
  std::string message;
  int iteration = 0;  ///< views taken
  float best_gain = 0;
  int candidates_tried = 0;
  float planning_s = 0;
  int64_t unknown_voxels_in_pois = -1;
  int64_t map_version = -1;  ///< the map version holding the last completed view
  /// The view being moved to or observed from (what a viewer draws).
  struct Target {
    size_t index = 0;  ///< in the candidates
    Candidate view;
    double volume_edge_m = 0;  ///< of the volume it was scored in
    int64_t map_version = -1;  ///< the map version it was scored on
  };
  std::optional<Target> target;
};

class StatusPort {
 public:
  virtual ~StatusPort() = default;
  /// The latest status. publish_now: a new state, shown at once; else
  /// counters that the next periodic status carries.
  virtual void Show(const StatusView& status, bool publish_now) = 0;
  /// Every view of the POIs' view spheres, before the reachability
  /// pre-filter (frontel-eval's observability and the oracle's views).
  virtual void AnnounceCandidates(const std::vector<Candidate>& candidates) = 0;
  /// Returns at once unless the operator paused the task; then when resumed.
  virtual void WaitWhilePaused() = 0;
};

}  // namespace frontel::executive
