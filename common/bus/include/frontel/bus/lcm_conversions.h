#pragma once
// Conversions between our Eigen types and the LCM message structs. These
// touch message structs only, never the bus.

#include <vector>

#include "frontel/camera_intrinsics_t.hpp"
#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"
#include "frontel/common/joint_motion.h"
#include "frontel/common/poi.h"
#include "frontel/common/scoring_view.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/poi_t.hpp"
#include "frontel/pose_t.hpp"
#include "frontel/score_request_t.hpp"

namespace frontel {

/// Throws std::invalid_argument (naming what) for a non-finite pose or a
/// quaternion that is not unit length (see MakePose).
Isometry3 PoseFromLcm(const pose_t& pose);
pose_t PoseToLcm(const Isometry3& X);

/// Throws std::invalid_argument naming the bad field (PinholeCamera::Validate).
PinholeCamera CameraFromLcm(const camera_intrinsics_t& intrinsics);
camera_intrinsics_t CameraToLcm(const PinholeCamera& camera);

/// Values as sent: whoever takes a POI checks it (the tsdf against its volume).
Poi PoiFromLcm(const poi_t& poi);
poi_t PoiToLcm(const Poi& poi);

/// Throws std::invalid_argument when num_joints disagrees with an array
/// (values are not checked: the algorithm judges them).
JointStates JointStatesFromLcm(const joint_state_t& msg);
joint_state_t JointStatesToLcm(const JointStates& states);

/// Throws std::invalid_argument naming the point whose sizes disagree with
/// the trajectory's joints. utime and start_utime are the bus's business.
JointTrajectory TrajectoryFromLcm(const joint_trajectory_t& msg);
joint_trajectory_t TrajectoryToLcm(const JointTrajectory& trajectory);

/// The views of a SCORE_REQUEST (its sizes already checked by the bus
/// guard). Throws std::invalid_argument naming the view for a bad pose or a
/// volume that is not finite and positive.
std::vector<ScoringView> ScoringViewsFromLcm(const score_request_t& request);
/// Appends one view to a SCORE_REQUEST (num_views too).
void AppendScoringView(const ScoringView& view, score_request_t* request);

}  // namespace frontel
