#include "frontel/sim/arm_state.h"

#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace frontel::sim {
namespace {

constexpr char kHeader[] = "frontel-sim arm position v1";

}  // namespace

std::vector<double> ReadArmState(const std::string& file, const robot::RobotModel& robot) {
  std::ifstream in(file);
  std::string header;
  if (!in || !std::getline(in, header)) throw std::runtime_error("cannot read the arm state " + file);
  if (header != kHeader) throw std::runtime_error("arm state " + file + ": first line is not '" + kHeader + "'");
  std::vector<double> q;
  for (double v; in >> v;) q.push_back(v);
  if (!in.eof()) throw std::runtime_error("arm state " + file + ": not a list of numbers after the first line");
  if (static_cast<int>(q.size()) != robot.num_joints()) {
    throw std::runtime_error("arm state " + file + ": " + std::to_string(q.size()) + " positions for " +
                             std::to_string(robot.num_joints()) + " joints");
  }
  const Eigen::Map<const Eigen::VectorXd> position(q.data(), static_cast<Eigen::Index>(q.size()));
  if (!position.allFinite()) throw std::runtime_error("arm state " + file + ": a position is not finite");
  const std::string problem = robot.CheckPosition(position);
  if (!problem.empty()) throw std::runtime_error("arm state " + file + ": " + problem);
  return q;
}

void WriteArmState(const std::string& file, const Eigen::VectorXd& q) {
  const std::string tmp = file + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << kHeader << "\n";
    out.precision(17);
    for (Eigen::Index i = 0; i < q.size(); ++i) out << (i ? " " : "") << q[i];
    out << "\n";
    if (!out) throw std::runtime_error("cannot write the arm state " + tmp);
  }
  if (std::rename(tmp.c_str(), file.c_str()) != 0) {
    throw std::runtime_error("cannot rename " + tmp + " to " + file);
  }
}

}  // namespace frontel::sim
