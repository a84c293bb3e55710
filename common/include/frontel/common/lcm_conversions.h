#pragma once
// Conversions between our Eigen types and the LCM message structs. These
// touch message structs only, never the bus.

#include "frontel/camera_intrinsics_t.hpp"
#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"
#include "frontel/pose_t.hpp"

namespace frontel {

/// Throws std::invalid_argument (naming what) for a non-finite pose or a
/// quaternion that is not unit length (see MakePose).
Isometry3 PoseFromLcm(const pose_t& pose);
pose_t PoseToLcm(const Isometry3& X);

/// Throws std::invalid_argument naming the bad field (PinholeCamera::Validate).
PinholeCamera CameraFromLcm(const camera_intrinsics_t& intrinsics);
camera_intrinsics_t CameraToLcm(const PinholeCamera& camera);

}  // namespace frontel
