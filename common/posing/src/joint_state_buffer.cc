#include "frontel/posing/joint_state_buffer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace frontel::sensor {

JointStateBuffer::JointStateBuffer(std::vector<std::string> joint_names, double history_s)
    : names_(std::move(joint_names)), history_us_(static_cast<int64_t>(history_s * 1e6)) {}

void JointStateBuffer::Add(const JointStates& states) {
  const Eigen::Index n = static_cast<Eigen::Index>(states.names.size());
  if (states.position.size() != n || states.velocity.size() != n) {
    throw std::invalid_argument("joint state: names, positions and velocities differ in number");
  }
  JointSample sample{states.utime, Eigen::VectorXd(names_.size()), Eigen::VectorXd(names_.size())};
  for (size_t i = 0; i < names_.size(); ++i) {
    const auto it = std::find(states.names.begin(), states.names.end(), names_[i]);
    if (it == states.names.end()) throw std::invalid_argument("joint state lacks joint " + names_[i]);
    const Eigen::Index k = it - states.names.begin();
    sample.position[i] = states.position[k];
    sample.velocity[i] = states.velocity[k];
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
