#pragma once
// The NBV task on the bus: the NBV loop (frontel/executive/nbv_loop.h, no
// bus) with its ports on LCM (bus_ports.h) and the real motion planning
// (frontel/executive/arm_motion.h); the report is written when it ends.

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"
#include "frontel/executive/arm_motion.h"
#include "frontel/executive/nbv_loop.h"
#include "services/executive/service/bus_ports.h"
#include "services/executive/service/task_config.h"

namespace frontel::executive {

/// What the executive knows of the world besides the bus.
struct TaskWorld {
  const robot::RobotModel* robot = nullptr;
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();  ///< hand-eye
  std::vector<FixtureBox> fixtures;                        ///< tables and floor (FixtureBoxes of the task)
};

class NbvTask {
 public:
  NbvTask(Bus& bus, const ChannelNames& channels, TaskSpec task, ExecutiveParams params, TaskWorld world);
  NbvTask(const NbvTask&) = delete;
  NbvTask& operator=(const NbvTask&) = delete;

  /// Runs the task to its end (or abort). With resume, carries on from the
  /// saved progress of the same task and method if there is an unfinished one.
  /// Writes the report and returns the final progress.
  TaskProgress Run(bool resume);

  /// Called after each completed iteration with the record (tests, main).
  std::function<void(const IterationRecord&)> on_iteration;

  const std::string& progress_file() const { return loop_->progress_file(); }
  const TaskProgress& progress() const { return loop_->progress(); }
  /// The candidates of the last scoring, in request order.
  const std::vector<Candidate>& candidates() const { return loop_->candidates(); }

 private:
  TaskSpec task_;
  ExecutiveParams params_;
  TaskWorld world_;
  std::unique_ptr<NbvBusPorts> bus_ports_;
  std::unique_ptr<ArmMotion> motion_;
  std::unique_ptr<NbvLoop> loop_;
};

}  // namespace frontel::executive
