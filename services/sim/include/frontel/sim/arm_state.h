#pragma once
// frontel-sim --state-file: the arm's joint position kept in a small text
// file, so that a restarted simulator puts the arm back where it stood (a
// real controller that restarts leaves the arm where it is; without the file
// the simulated arm would teleport to its initial position).
//
// Format: the line "frontel-sim arm position v1", then the positions, rad,
// in URDF joint order, separated by blanks.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "frontel/robot/robot_model.h"

namespace frontel::sim {

/// The positions of a state file, checked against the robot's joint count
/// and limits; throws std::runtime_error naming the file and what is wrong.
std::vector<double> ReadArmState(const std::string& file, const robot::RobotModel& robot);

/// Writes the positions to FILE.tmp and renames it over FILE: a kill at any
/// moment leaves the old position or the new one (no fsync: it guards
/// against a killed process, not a lost machine). Throws on failure.
void WriteArmState(const std::string& file, const Eigen::VectorXd& q);

}  // namespace frontel::sim
