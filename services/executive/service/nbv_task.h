#pragma once
// The NBV task (paper Sec. III, DESIGN §2) as the executive runs it on the
// bus: POI_INIT and a first view, then per iteration SCORE_REQUEST (SRP to the
// scorer shards, RCP/RCV to the tsdf), candidates in decreasing gain through
// IK, collision checking, RRT-Connect and timing until one is executed
// (ARM_TRAJECTORY / ARM_STATUS), OBSERVE, and the stop rule.
//
// Written as straight-line steps that spin the bus while they wait, so
// handlers (status, heartbeat) keep running and the code reads
// like the paper's loop. Every request has a timeout and retries with the
// same id (responders are idempotent); progress is saved after every
// completed step, so a restarted executive carries on from there.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "frontel/arm_status_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/collision_map_t.hpp"
#include "frontel/common/system_config.h"
#include "frontel/common/view_sampling.h"
#include "frontel/common/volume_grid.h"
#include "frontel/executive/task_progress.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_command_t.hpp"
#include "frontel/task_status_t.hpp"
#include "services/executive/service/task_config.h"

namespace frontel::executive {

/// What the executive knows of the world besides the bus.
struct TaskWorld {
  const robot::RobotModel* robot = nullptr;
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();  ///< hand-eye
  std::vector<FixtureBox> fixtures;                        ///< tables and floor (FixtureBoxes of the task)
};

/// A candidate view with where it came from.
struct Candidate {
  CandidateView view;
  std::string poi_name;
  Eigen::Vector3d volume_center_W = Eigen::Vector3d::Zero();  ///< as the announced grid snaps the POI
  float gain = 0;
};

/// Thrown when a TASK_COMMAND abort or a stop signal ends the task.
struct TaskAborted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class NbvTask {
 public:
  /// progress_file: where progress is saved ("" = state_dir/<task_id>.json).
  NbvTask(Bus& bus, const ChannelNames& channels, TaskSpec task, ExecutiveParams params, TaskWorld world,
          std::string instance_id);
  ~NbvTask();
  NbvTask(const NbvTask&) = delete;
  NbvTask& operator=(const NbvTask&) = delete;

  /// Runs the task to its end (or abort). With resume, carries on from the
  /// saved progress of the same task and method if there is an unfinished one.
  /// Writes the report and returns the final progress.
  TaskProgress Run(bool resume);

  /// Called after each completed iteration with the record (tests, main).
  std::function<void(const IterationRecord&)> on_iteration;

  const std::string& progress_file() const { return progress_file_; }
  const TaskProgress& progress() const { return progress_; }
  /// The candidates of the last scoring, in request order.
  const std::vector<Candidate>& candidates() const { return candidates_; }

 private:
  struct Impl;
  // Steps (each waits on the bus; throw TaskAborted or std::runtime_error).
  void Initialise();
  /// Scores every candidate; fills candidates_[i].gain. Returns phase times.
  std::map<std::string, double> Score(int64_t min_map_version);
  /// Tries candidates in `order` (decreasing gain, or the random
  /// baseline's) until one is executed. Returns false when none is;
  /// *below_threshold then tells whether the rest gain less than the stop
  /// threshold (rather than running out of candidates).
  bool MoveToBest(const std::vector<size_t>& order, IterationRecord* record, bool* below_threshold);
  /// CANDIDATE_VIEWS: the views every method chooses among (frontel-eval's observability).
  void AnnounceCandidates();
  /// Executes a trajectory to its end; "" on success, else why not.
  std::string Execute(const std::vector<Eigen::VectorXd>& path, double* seconds);
  /// OBSERVE after the arm came to rest (the volume first re-centred on
  /// volume_center_W if given); returns the ack.
  request_ack_t Observe(int64_t request_id, int64_t after_utime, const Eigen::Vector3d* volume_center_W = nullptr);
  request_ack_t RequestWithAck(const std::string& channel, int64_t request_id, const RetryPolicy& policy,
                               const std::function<void()>& send, const char* what);
  int64_t WaitMapVersion(int64_t delta_id);
  void UseCollisionMap(int64_t observe_request_id);
  /// The map's size after a step, from the MAP_STATUS that listed its delta.
  void RecordMapSize(IterationRecord* record, int64_t map_version);
  Eigen::VectorXd CurrentJoints(int64_t* utime = nullptr);
  /// The grid frontel-tsdf announces in TSDF_STATUS (waits for it).
  VolumeGrid AnnouncedVolumeGrid();
  void BuildCandidates();
  void Save();
  void PublishStatus(int8_t state, const std::string& message = "");
  void SpinOrAbort(const std::function<bool()>& done, double timeout_s, const char* waiting_for);

  Bus& bus_;
  ChannelNames channels_;
  TaskSpec task_;
  ExecutiveParams params_;
  TaskWorld world_;
  std::string instance_id_;
  std::string progress_file_;
  TaskProgress progress_;
  std::vector<Candidate> candidates_;
  double predicted_volume_m_ = 0;  ///< edge of the volume each view is scored in
  std::unique_ptr<Impl> impl_;
};

}  // namespace frontel::executive
