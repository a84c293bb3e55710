#pragma once
// frontel-bustool arm-check: exercises a running arm driver against the
// contract of docs/arm-driver.md and prints a pass/fail table. Every motion
// it commands is small (--amplitude per joint, slow, inside the URDF limits,
// away from the nearer limit) and it leaves the arm where it found it.

#include <string>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"

namespace frontel::bustool {

struct ArmCheckOptions {
  double amplitude_rad = 0.05;           ///< each joint moves this far in the small motions
  double duration_s = 2.0;               ///< of each small motion
  double min_joint_state_hz = 50.0;      ///< JOINT_STATE must come at least this often
  double max_joint_state_age_s = 0.05;   ///< receipt time minus utime (same host or synchronised clocks)
  double position_tolerance_rad = 0.01;  ///< where a trajectory ends vs where the arm ends
  double stop_latency_s = 0.5;           ///< ARM_STOP -> STATE_STOPPED and at rest
  double status_latency_s = 1.0;         ///< ARM_TRAJECTORY -> its first ARM_STATUS
};

/// Runs the checks; prints the table to stdout. Returns 0 when every check
/// passed, 1 otherwise.
int RunArmCheck(const SystemConfig& system, Bus& bus, const ArmCheckOptions& options);

}  // namespace frontel::bustool
