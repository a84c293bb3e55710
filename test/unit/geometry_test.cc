// Poses, the pinhole camera and the paper's view sphere.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/camera.h"
#include "frontel/common/geometry.h"
#include "frontel/common/view_sampling.h"

namespace frontel {
namespace {

constexpr double kTight = 1e-12;

TEST(Pose, LcmRoundTrip) {
  Isometry3 X = Isometry3::Identity();
  X.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(0.1, -0.2, 1.3);
  const Isometry3 back = PoseFromLcm(PoseToLcm(X));
  EXPECT_TRUE(back.isApprox(X, kTight));
}

TEST(Pose, QuaternionOrderIsWxyz) {
  pose_t p{};
  p.orientation[0] = std::cos(M_PI / 4);  // 90 degrees about z
  p.orientation[3] = std::sin(M_PI / 4);
  const Isometry3 X = PoseFromLcm(p);
  EXPECT_TRUE((X * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), kTight));
}

TEST(Pose, RejectsNonFiniteAndNonUnit) {
  pose_t p{};
  p.orientation[0] = 1;
  p.position[1] = NAN;
  EXPECT_THROW(PoseFromLcm(p), std::invalid_argument);
  p.position[1] = 0;
  p.orientation[0] = 2;
  try {
    PoseFromLcm(p);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unit quaternion"), std::string::npos);
  }
  p.orientation[0] = 1.0005;  // within tolerance: renormalised
  EXPECT_NEAR(Eigen::Quaterniond(PoseFromLcm(p).rotation()).norm(), 1.0, kTight);
}

TEST(JointMotion, LcmRoundTripAndSizeChecks) {
  JointTrajectory trajectory{42, {"a", "b"}, {}};
  trajectory.points.push_back({0.0, Eigen::Vector2d(0.1, 0.2), Eigen::Vector2d::Zero()});
  trajectory.points.push_back({0.5, Eigen::Vector2d(0.3, -0.2), Eigen::Vector2d(1.0, 0.0)});
  joint_trajectory_t msg = TrajectoryToLcm(trajectory);
  EXPECT_EQ(msg.num_joints, 2);
  EXPECT_EQ(msg.num_points, 2);
  const JointTrajectory back = TrajectoryFromLcm(msg);
  EXPECT_EQ(back.id, 42);
  EXPECT_EQ(back.joint_names, trajectory.joint_names);
  ASSERT_EQ(back.points.size(), 2u);
  EXPECT_EQ(back.points[1].positions, trajectory.points[1].positions);
  EXPECT_EQ(back.points[1].velocities, trajectory.points[1].velocities);
  EXPECT_EQ(back.Duration(), 0.5);

  msg.num_points = 40;  // disagrees with the points sent
  EXPECT_THROW(TrajectoryFromLcm(msg), std::invalid_argument);
  msg = TrajectoryToLcm(trajectory);
  msg.points[1].velocities.pop_back();
  try {
    TrajectoryFromLcm(msg);
    ADD_FAILURE() << "a point with one velocity too few was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("point 1"), std::string::npos) << e.what();
  }

  const JointStates states{7, {"a", "b"}, Eigen::Vector2d(1, 2), Eigen::Vector2d(3, 4)};
  joint_state_t state = JointStatesToLcm(states);
  EXPECT_EQ(JointStatesFromLcm(state).position, states.position);
  state.num_joints = 3;
  EXPECT_THROW(JointStatesFromLcm(state), std::invalid_argument);
}

TEST(LookAt, OpticalAxisPointsAtTargetAndImageDownIsWorldDown) {
  const Eigen::Vector3d eye(1, 0, 0.5), target(0, 0, 0.5);
  const Isometry3 X_WC = LookAt(eye, target);
  EXPECT_TRUE(X_WC.linear().isUnitary(1e-12));
  EXPECT_NEAR(X_WC.linear().determinant(), 1.0, kTight);
  EXPECT_TRUE((X_WC.linear().col(2)).isApprox(Eigen::Vector3d(-1, 0, 0), kTight));
  EXPECT_TRUE((X_WC.linear().col(1)).isApprox(Eigen::Vector3d(0, 0, -1), kTight));
  // The target projects to the image centre.
  const Eigen::Vector3d p_C = X_WC.inverse() * target;
  EXPECT_NEAR(p_C.x(), 0, kTight);
  EXPECT_NEAR(p_C.y(), 0, kTight);
  EXPECT_NEAR(p_C.z(), 1, kTight);
  EXPECT_THROW(LookAt(eye, eye), std::invalid_argument);
  EXPECT_THROW(LookAt(Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(0, 0, 0)), std::invalid_argument);
}

TEST(PinholeCamera, ProjectUnprojectRoundTrip) {
  const PinholeCamera camera;
  const Eigen::Vector3d p = camera.Unproject(100.25, 400.5, 1.7);
  const auto uv = camera.Project(p);
  ASSERT_TRUE(uv);
  EXPECT_NEAR(uv->x(), 100.25, 1e-9);
  EXPECT_NEAR(uv->y(), 400.5, 1e-9);
  EXPECT_FALSE(camera.Project(Eigen::Vector3d(0, 0, -1)));
  EXPECT_TRUE(camera.Sees(camera.Unproject(0, 0, 1.0)));
  EXPECT_FALSE(camera.Sees(camera.Unproject(-1, 0, 1.0)));
  EXPECT_FALSE(camera.Sees(Eigen::Vector3d(0, 0, 0.3)));  // nearer than min range
}

TEST(PinholeCamera, HalfFovOfAKinect) {
  const PinholeCamera camera;  // 640 px wide, F = 528
  EXPECT_NEAR(camera.HalfFovX() * 180 / M_PI, 31.2, 0.1);
  EXPECT_GT(camera.HalfFovDiagonal(), camera.HalfFovX());
}

TEST(PinholeCamera, ValidateNamesTheField) {
  PinholeCamera camera;
  camera.fy = -1;
  try {
    camera.Validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fy"), std::string::npos);
  }
  camera = PinholeCamera();
  camera.max_range_m = camera.min_range_m;
  EXPECT_THROW(camera.Validate(), std::invalid_argument);
  EXPECT_THROW(CameraFromLcm(CameraToLcm(camera)), std::invalid_argument);
}

// The culling test is conservative: it never rejects a sphere containing a
// point the camera sees (brute force over random spheres).
TEST(PinholeCamera, SphereCullingIsConservative) {
  PinholeCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.fx = camera.fy = 50;
  camera.cx = 31.5;
  camera.cy = 23.5;
  std::mt19937 random(7);
  std::uniform_real_distribution<double> coord(-3, 5), radius(0.01, 0.5), unit(-1, 1);
  int culled = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::Vector3d c(coord(random), coord(random), coord(random));
    const double r = radius(random);
    if (camera.SphereMayBeVisible(c, r)) continue;
    ++culled;
    for (int s = 0; s < 200; ++s) {
      Eigen::Vector3d d(unit(random), unit(random), unit(random));
      if (d.norm() > 1) continue;
      ASSERT_FALSE(camera.Sees(c + r * d)) << "culled a visible sphere at " << c.transpose() << " r " << r;
    }
  }
  EXPECT_GT(culled, 500);
}

TEST(ViewSphere, PaperSamplingGives960ViewsLookingAtThePoi) {
  const Eigen::Vector3d poi(0.9, -0.3, 0.8);
  const ViewSphereParams params;
  const auto views = SampleViewSphere(poi, 2, params);
  ASSERT_EQ(views.size(), 960u);
  std::set<std::tuple<int, int, int>> cells;
  for (const auto& v : views) {
    EXPECT_EQ(v.poi_index, 2);
    EXPECT_NEAR((v.X_WC.translation() - poi).norm(), 0.8, 1e-12);
    const Eigen::Vector3d p_C = v.X_WC.inverse() * poi;
    EXPECT_NEAR(p_C.head<2>().norm(), 0, 1e-12);
    EXPECT_NEAR(p_C.z(), 0.8, 1e-12);
    EXPECT_TRUE(v.X_WC.linear().isUnitary(1e-12));
    cells.insert({v.latitude_index, v.longitude_index, v.roll_index});
  }
  EXPECT_EQ(cells.size(), 960u);
  // Rolls of one viewpoint are contiguous and 45 degrees apart about the axis.
  const auto& a = views[8 * 5 + 0];
  const auto& b = views[8 * 5 + 1];
  EXPECT_TRUE(a.X_WC.translation().isApprox(b.X_WC.translation()));
  const double angle = Eigen::AngleAxisd(a.X_WC.linear().transpose() * b.X_WC.linear()).angle();
  EXPECT_NEAR(angle, M_PI / 4, 1e-9);
  // Latitudes are centred in their intervals: lowest at -81 degrees.
  const double lowest = std::asin((views.front().X_WC.translation() - poi).z() / 0.8);
  EXPECT_NEAR(lowest * 180 / M_PI, -81, 1e-9);
}

TEST(ViewSphere, RejectsBadParams) {
  ViewSphereParams params;
  params.min_latitude_rad = 0.5;
  params.max_latitude_rad = 0.5;
  EXPECT_THROW(SampleViewSphere(Eigen::Vector3d::Zero(), 0, params), std::invalid_argument);
  EXPECT_THROW(SampleViewSphere(Eigen::Vector3d(NAN, 0, 0), 0, ViewSphereParams()), std::invalid_argument);
}

}  // namespace
}  // namespace frontel
