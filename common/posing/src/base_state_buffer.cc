#include "frontel/posing/base_state_buffer.h"

#include <stdexcept>
#include <string>

namespace frontel::sensor {

BaseStateBuffer::BaseStateBuffer(double history_s) : history_us_(static_cast<int64_t>(history_s * 1e6)) {
  if (!(history_s > 0)) throw std::invalid_argument("BaseStateBuffer: history_s must be > 0");
}

void BaseStateBuffer::Add(int64_t utime, int64_t since_utime, const Eigen::Isometry3d& X_WB) {
  if (!X_WB.matrix().allFinite()) throw std::invalid_argument("base state: X_WB is not finite");
  if (since_utime > utime) {
    throw std::invalid_argument("base state: since_utime " + std::to_string(since_utime) + " is after utime " +
                                std::to_string(utime));
  }
  if (placements_.empty() || since_utime > placements_.back().since_utime) {
    placements_.push_back({since_utime, X_WB});
  } else if (since_utime == placements_.back().since_utime) {
    placements_.back().X_WB = X_WB;
  }
  if (utime > newest_utime_) newest_utime_ = utime;
  // Keep a placement while the one after it began within the history.
  while (placements_.size() > 1 && placements_[1].since_utime < newest_utime_ - history_us_) {
    placements_.pop_front();
  }
}

std::optional<Eigen::Isometry3d> BaseStateBuffer::At(int64_t utime) const {
  if (placements_.empty()) return Eigen::Isometry3d::Identity();
  if (utime > newest_utime_) return std::nullopt;
  for (auto it = placements_.rbegin(); it != placements_.rend(); ++it) {
    if (it->since_utime <= utime) return it->X_WB;
  }
  return std::nullopt;
}

}  // namespace frontel::sensor
