#pragma once
// Recent joint states of the arm, for posing a depth frame at its exposure
// time: positions interpolated between the samples that bracket the time.

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "frontel/common/joint_motion.h"

namespace frontel::sensor {

struct JointSample {
  int64_t utime = 0;
  Eigen::VectorXd position;
  Eigen::VectorXd velocity;
};

class JointStateBuffer {
 public:
  /// joint_names: the URDF order every sample is stored in.
  JointStateBuffer(std::vector<std::string> joint_names, double history_s);

  /// Adds a measurement (any joint order, extra joints ignored). Throws
  /// std::invalid_argument naming what is wrong (missing joint, sizes, NaN).
  void Add(const JointStates& states);

  /// The state at `utime`, linearly interpolated between the samples before
  /// and after it, when both exist and neither is more than max_gap_s away.
  std::optional<JointSample> At(int64_t utime, double max_gap_s) const;

  /// Time of the newest sample, 0 if none.
  int64_t newest_utime() const { return samples_.empty() ? 0 : samples_.back().utime; }
  size_t size() const { return samples_.size(); }

 private:
  std::vector<std::string> names_;
  int64_t history_us_;
  std::deque<JointSample> samples_;
};

}  // namespace frontel::sensor
