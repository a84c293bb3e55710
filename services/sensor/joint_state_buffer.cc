#include "services/sensor/joint_state_buffer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace frontel::sensor {

JointStateBuffer::JointStateBuffer(std::vector<std::string> joint_names, double history_s)
    : names_(std::move(joint_names)), history_us_(static_cast<int64_t>(history_s * 1e6)) {}

void JointStateBuffer::Add(const joint_state_t& msg) {
  const size_t n = static_cast<size_t>(std::max(0, msg.num_joints));
  if (msg.names.size() != n || msg.position.size() != n || msg.velocity.size() != n) {
    throw std::invalid_argument("joint state: num_joints disagrees with the arrays");
  }
  JointSample sample{msg.utime, Eigen::VectorXd(names_.size()), Eigen::VectorXd(names_.size())};
  for (size_t i = 0; i < names_.size(); ++i) {
    const auto it = std::find(msg.names.begin(), msg.names.end(), names_[i]);
    if (it == msg.names.end()) throw std::invalid_argument("joint state lacks joint " + names_[i]);
    const size_t k = static_cast<size_t>(it - msg.names.begin());
    sample.position[i] = msg.position[k];
    sample.velocity[i] = msg.velocity[k];
  }
  if (!sample.position.allFinite() || !sample.velocity.allFinite()) {
    throw std::invalid_argument("joint state has non-finite values");
  }
  if (!samples_.empty() && sample.utime <= samples_.back().utime) {
    // Out of order (or a restarted publisher with an older clock): keep time increasing.
    if (sample.utime < samples_.back().utime - history_us_)
      samples_.clear();
    else
      throw std::invalid_argument("joint state older than the newest one");
  }
  samples_.push_back(std::move(sample));
  while (samples_.size() > 2 && samples_.front().utime < samples_.back().utime - history_us_)
    samples_.pop_front();
}

std::optional<JointSample> JointStateBuffer::At(int64_t utime, double max_gap_s) const {
  const auto after = std::lower_bound(samples_.begin(), samples_.end(), utime,
                                      [](const JointSample& s, int64_t t) { return s.utime < t; });
  if (after == samples_.end()) return std::nullopt;
  const int64_t max_gap_us = static_cast<int64_t>(max_gap_s * 1e6);
  if (after->utime == utime) return *after;
  if (after == samples_.begin()) return std::nullopt;
  const JointSample& a = *(after - 1);
  const JointSample& b = *after;
  if (utime - a.utime > max_gap_us || b.utime - utime > max_gap_us) return std::nullopt;
  const double s = static_cast<double>(utime - a.utime) / static_cast<double>(b.utime - a.utime);
  return JointSample{utime, a.position + s * (b.position - a.position),
                     a.velocity + s * (b.velocity - a.velocity)};
}

}  // namespace frontel::sensor
