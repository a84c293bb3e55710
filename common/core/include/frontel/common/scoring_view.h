#pragma once
// A candidate view as a scorer scores it, whichever scorer (SRP in
// frontel-scorer, RCP/RCV in frontel-tsdf): what SCORE_REQUEST carries per view.

#include <Eigen/Core>

#include "frontel/common/geometry.h"

namespace frontel {

/// The camera pose and the TSDF volume the tsdf is predicted to hold when the
/// view is taken (the paper's KinFu cannot see outside its volume, so elements
/// outside it occlude but do not count).
struct ScoringView {
  Isometry3 X_WC = Isometry3::Identity();
  Eigen::Vector3d volume_center_W = Eigen::Vector3d::Zero();
  double volume_size_m = 1.5;  ///< cube edge E
};

}  // namespace frontel
