#pragma once
// The repository's arm for tests: config/system.yaml's `robot` section (the
// Comau SMART SiX URDF and the hand-eye transform). Header-only so only the
// tests that link frontel::robot include it.

#include "frontel/common/system_config.h"
#include "frontel/robot/robot_model.h"
#include "support/test_support.h"

namespace frontel::test {

inline robot::RobotParams RepositoryRobotParams() {
  return SystemConfig::LoadFile(SourceDir() + "/config/system.yaml").RobotParams<robot::RobotParams>();
}

inline robot::RobotModel RepositoryRobot() {
  const auto system = SystemConfig::LoadFile(SourceDir() + "/config/system.yaml");
  const auto params = system.RobotParams<robot::RobotParams>();
  return robot::RobotModel::FromUrdfFile(system.ResolvePath(params.urdf), params.base_link, params.flange_link);
}

}  // namespace frontel::test
