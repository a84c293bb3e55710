#pragma once
// Where the arm's base stood, for posing a depth frame taken on a mobile
// base: X_WC = X_WB(t) * FK(q(t)) * X_FC. The base reports BASE_STATE (its
// pose since its last move); a frame exposed at t takes the pose of the
// newest report whose since_utime <= t, once a report stamped at or after t
// has come (so no move between the two went unheard). A robot that never
// reports a base is a fixed one: its base is W.

#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <optional>

namespace frontel::sensor {

class BaseStateBuffer {
 public:
  explicit BaseStateBuffer(double history_s);

  /// A report: at `utime` the base stands at X_WB, where it has been since
  /// since_utime. Throws std::invalid_argument for a non-finite pose or
  /// since_utime after utime. Older placements than the newest are ignored
  /// (a late message); placements older than history_s before the newest
  /// report are forgotten (the newest is always kept).
  void Add(int64_t utime, int64_t since_utime, const Eigen::Isometry3d& X_WB);

  /// Whether any report came (else the base is W: fixed).
  bool heard() const { return !placements_.empty(); }
  /// Time of the newest report, 0 if none.
  int64_t newest_utime() const { return newest_utime_; }

  /// The base's pose at `utime`: identity when no report ever came; none
  /// when no report stamped at or after utime has come yet, or utime lies
  /// before the placements kept.
  std::optional<Eigen::Isometry3d> At(int64_t utime) const;

 private:
  struct Placement {
    int64_t since_utime;
    Eigen::Isometry3d X_WB;
  };
  int64_t history_us_;
  int64_t newest_utime_ = 0;
  std::deque<Placement> placements_;  ///< by since_utime
};

}  // namespace frontel::sensor
