#pragma once
// Frames and poses on Eigen (DESIGN.md §6): X_AB maps points in frame B to
// frame A; quaternions are stored w, x, y, z; world W is the robot base, z up;
// camera C is x right, y down, z forward.

#include <Eigen/Geometry>

namespace frontel {

using Isometry3 = Eigen::Isometry3d;

/// True when every entry of the transform is finite.
bool IsFinite(const Isometry3& X);

/// Builds X_AB from a translation and a quaternion (w, x, y, z). Throws
/// std::invalid_argument when a value is not finite or the quaternion is not
/// unit length within kQuaternionNormTolerance; a quaternion within the
/// tolerance is renormalised.
Isometry3 MakePose(const Eigen::Vector3d& p_AB, const Eigen::Vector4d& q_AB_wxyz);

/// How far a quaternion's norm may stray from 1 before MakePose rejects it.
inline constexpr double kQuaternionNormTolerance = 1e-3;

/// Camera pose X_WC with its optical axis (z_C) from eye_W towards target_W and
/// image "down" (y_C) as close to world -z as the axis allows, then rotated by
/// roll_rad about z_C. Throws std::invalid_argument when eye and target
/// coincide or the axis is vertical (roll is then undefined).
Isometry3 LookAt(const Eigen::Vector3d& eye_W, const Eigen::Vector3d& target_W, double roll_rad = 0.0);

}  // namespace frontel
