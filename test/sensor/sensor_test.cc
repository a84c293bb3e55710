// Sensor ingestion: joint-state interpolation, posing a frame by FK and
// hand-eye, dropping frames that cannot be posed, filters, and the service
// on memq://.

#include <gtest/gtest.h>

#include <opencv2/core.hpp>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/time.h"
#include "services/sensor/service/sensor_service.h"
#include "support/robot_fixture.h"
#include "support/test_support.h"

namespace frontel::sensor {
namespace {

constexpr double kPoseTolerance = 1e-9;

JointStates State(const robot::RobotModel& robot, int64_t utime, const Eigen::VectorXd& q, double speed = 0) {
  return JointStates{utime, robot.joint_names(), q, Eigen::VectorXd::Constant(robot.num_joints(), speed)};
}

depth_image_t Image(int64_t sensor_utime, uint16_t mm = 1000) {
  PinholeCamera camera;
  camera.width = 64;
  camera.height = 48;
  camera.cx = 31.5;
  camera.cy = 23.5;
  depth_image_t image =
      EncodeDepth(cv::Mat(48, 64, CV_16UC1, cv::Scalar(mm)), camera, depth_image_t::ENCODING_RAW_U16);
  image.utime = image.sensor_utime = sensor_utime;
  image.camera_id = "wrist";
  return image;
}

Eigen::VectorXd Q(double a) {
  Eigen::VectorXd q(6);
  q << a, 0.2, -1.3, 0.1, 1.0, -0.5;
  return q;
}

TEST(JointStateBuffer, InterpolatesBetweenBracketingSamples) {
  const auto robot = test::RepositoryRobot();
  JointStateBuffer buffer(robot.joint_names(), 5.0);
  buffer.Add(State(robot, 1'000'000, Q(0.0)));
  buffer.Add(State(robot, 1'010'000, Q(0.1)));
  const auto mid = buffer.At(1'002'500, 0.05);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->position[0], 0.025, 1e-12);
  EXPECT_NEAR(mid->position[1], 0.2, 1e-12);
  EXPECT_FALSE(buffer.At(1'020'000, 0.05));  // after the newest sample
  EXPECT_FALSE(buffer.At(990'000, 0.05));    // before the oldest
  buffer.Add(State(robot, 1'200'000, Q(0.2)));
  EXPECT_FALSE(buffer.At(1'100'000, 0.05)) << "samples 190 ms apart must not bracket";
  EXPECT_TRUE(buffer.At(1'100'000, 0.2));
}

TEST(JointStateBuffer, RejectsBadStates) {
  const auto robot = test::RepositoryRobot();
  JointStateBuffer buffer(robot.joint_names(), 5.0);
  auto s = State(robot, 1, Q(0));
  s.names[2] = "elbow";
  EXPECT_THROW(buffer.Add(s), std::invalid_argument);
  s = State(robot, 1, Q(0));
  s.position[3] = NAN;
  EXPECT_THROW(buffer.Add(s), std::invalid_argument);
  s = State(robot, 1, Q(0));
  s.velocity.conservativeResize(5);
  EXPECT_THROW(buffer.Add(s), std::invalid_argument);
}

TEST(FramePoser, PosesByForwardKinematicsAndHandEye) {
  const auto robot = test::RepositoryRobot();
  const robot::RobotParams robot_params;
  SensorParams params;
  FramePoser poser(robot, robot_params.HandEye(), params);
  JointStateBuffer buffer(robot.joint_names(), 5.0);
  buffer.Add(State(robot, 1'000'000, Q(0.3)));
  buffer.Add(State(robot, 1'010'000, Q(0.3)));
  const PoseResult result = poser.Pose(1'005'000, buffer, 0.0, 1'006'000);
  ASSERT_TRUE(result.pose) << result.dropped;
  const Eigen::Isometry3d expected = robot.Flange(Q(0.3)) * robot_params.HandEye();
  EXPECT_TRUE(result.pose->X_WC.isApprox(expected, kPoseTolerance));
  EXPECT_TRUE(result.pose->arm_at_rest);
  EXPECT_EQ(result.pose->frame_id, 1);
  EXPECT_EQ(poser.Pose(1'005'000, buffer, 0.0, 1'006'000).pose->frame_id, 2);
}

Eigen::Isometry3d BasePose(double x, double y, double yaw_rad) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X.translation() = Eigen::Vector3d(x, y, 0);
  return X;
}

TEST(BaseStateBuffer, GivesThePlacementOfEachTimeOnceHeardPastIt) {
  BaseStateBuffer base(5.0);
  EXPECT_TRUE(base.At(123)->isApprox(Eigen::Isometry3d::Identity())) << "never told: a fixed base, W";
  const Eigen::Isometry3d A = BasePose(1, 2, 0.5), B = BasePose(-3, 1, -1.0);
  base.Add(1'000'000, 500'000, A);
  EXPECT_TRUE(base.At(900'000)->isApprox(A));
  EXPECT_FALSE(base.At(1'000'001)) << "after the newest report a move may have come unheard";
  EXPECT_FALSE(base.At(400'000)) << "before the first placement";
  base.Add(1'100'000, 1'050'000, B);  // moved at 1.05 s
  EXPECT_TRUE(base.At(1'040'000)->isApprox(A));
  EXPECT_TRUE(base.At(1'050'000)->isApprox(B));
  EXPECT_TRUE(base.At(1'100'000)->isApprox(B));
  base.Add(1'090'000, 500'000, A);  // a late report of the old placement changes nothing
  EXPECT_TRUE(base.At(1'060'000)->isApprox(B));
  EXPECT_EQ(base.newest_utime(), 1'100'000);
  EXPECT_THROW(base.Add(10, 20, A), std::invalid_argument);
  Eigen::Isometry3d bad = A;
  bad.translation().x() = NAN;
  EXPECT_THROW(base.Add(2'000'000, 1'900'000, bad), std::invalid_argument);
}

TEST(FramePoser, PosesOnTheBaseOfTheExposure) {
  const auto robot = test::RepositoryRobot();
  const robot::RobotParams robot_params;
  SensorParams params;
  FramePoser poser(robot, robot_params.HandEye(), params);
  JointStateBuffer joints(robot.joint_names(), 5.0);
  for (int64_t t = 1'000'000; t <= 1'200'000; t += 10'000) joints.Add(State(robot, t, Q(0.3)));
  BaseStateBuffer base(5.0);
  const Eigen::Isometry3d A = BasePose(2, -1, 0.7), B = BasePose(-2, 1.5, 3.0);
  base.Add(1'050'000, 0, A);
  const Eigen::Isometry3d X_BC = robot.Flange(Q(0.3)) * robot_params.HandEye();
  const PoseResult on_a = poser.Pose(1'040'000, joints, base, 0.0, 1'060'000);
  ASSERT_TRUE(on_a.pose) << on_a.dropped;
  EXPECT_TRUE(on_a.pose->X_WC.isApprox(A * X_BC, kPoseTolerance));
  // A frame after the newest base report waits for the next one ...
  const PoseResult waiting = poser.Pose(1'100'000, joints, base, 0.0, 1'110'000);
  EXPECT_FALSE(waiting.pose);
  EXPECT_TRUE(waiting.dropped.empty()) << waiting.dropped;
  // ... which says the base moved before it was taken.
  base.Add(1'150'000, 1'080'000, B);
  const PoseResult on_b = poser.Pose(1'100'000, joints, base, 0.0, 1'160'000);
  ASSERT_TRUE(on_b.pose) << on_b.dropped;
  EXPECT_TRUE(on_b.pose->X_WC.isApprox(B * X_BC, kPoseTolerance));
  // One that never gets a later report is dropped after the wait, saying why.
  const PoseResult late = poser.Pose(1'190'000, joints, base, params.wait_for_joint_state_s, 1'500'000);
  EXPECT_FALSE(late.pose);
  EXPECT_NE(late.dropped.find("no base state"), std::string::npos) << late.dropped;
}

TEST(FramePoser, DropsFramesItCannotPose) {
  const auto robot = test::RepositoryRobot();
  SensorParams params;
  FramePoser poser(robot, Eigen::Isometry3d::Identity(), params);
  JointStateBuffer buffer(robot.joint_names(), 5.0);
  buffer.Add(State(robot, 1'000'000, Q(0), 2.0));
  buffer.Add(State(robot, 1'010'000, Q(0.02), 2.0));
  auto fast = poser.Pose(1'005'000, buffer, 0.0, 1'005'000);
  EXPECT_FALSE(fast.pose);
  EXPECT_NE(fast.dropped.find("arm moving at 2 rad/s"), std::string::npos) << fast.dropped;

  // After the newest joint state: wait while it may still come, then drop.
  auto waiting = poser.Pose(1'020'000, buffer, 0.01, 1'030'000);
  EXPECT_FALSE(waiting.pose);
  EXPECT_TRUE(waiting.dropped.empty());
  auto ahead = poser.Pose(1'020'000 + 5'000'000, buffer, 0.0, 1'020'000);
  EXPECT_NE(ahead.dropped.find("ahead of this host's clock"), std::string::npos) << ahead.dropped;
  auto late = poser.Pose(1'020'000, buffer, 1.0, 1'030'000);
  EXPECT_FALSE(late.pose);
  EXPECT_NE(late.dropped.find("no joint states"), std::string::npos);
}

TEST(FramePoser, ClipsRangeAndKeepsHoles) {
  const auto robot = test::RepositoryRobot();
  SensorParams params;
  params.clip_max_m = 0.9;
  params.bilateral = true;
  FramePoser poser(robot, Eigen::Isometry3d::Identity(), params);
  ASSERT_TRUE(poser.filters());
  cv::Mat depth(48, 64, CV_16UC1, cv::Scalar(800));
  depth(cv::Rect(0, 0, 10, 48)).setTo(2000);  // beyond the clip
  depth(cv::Rect(30, 20, 4, 4)).setTo(0);     // a hole
  const cv::Mat out = poser.Filter(depth, 0.001f);
  EXPECT_EQ(out.at<uint16_t>(10, 2), 0) << "beyond clip_max_m";
  EXPECT_EQ(out.at<uint16_t>(21, 31), 0) << "holes stay holes";
  EXPECT_NEAR(out.at<uint16_t>(40, 50), 800, 1);
}

/// A SensorService on memq:// and the DEPTH_FRAMEs it publishes.
struct SensorOnBus {
  SensorOnBus(const SensorParams& params, const Eigen::Isometry3d& X_FC)
      : heartbeat(bus, channels.heartbeat, "frontel-sensor", 10.0),
        service(bus, channels, robot, X_FC, params, heartbeat) {
    bus.Subscribe<depth_frame_t>(channels.depth_frame,
                                 [this](const depth_frame_t& f, const MessageInfo&) { frames.push_back(f); });
  }

  const robot::RobotModel robot = test::RepositoryRobot();
  Bus bus{"memq://"};
  const ChannelNames channels;
  Heartbeat heartbeat;
  SensorService service;
  std::vector<depth_frame_t> frames;
};

TEST(SensorService, PublishesPosedFramesOnTheBus) {
  SensorParams params;
  params.wait_for_joint_state_s = 0.05;
  const robot::RobotParams robot_params;
  SensorOnBus sensor(params, robot_params.HandEye());
  const robot::RobotModel& robot = sensor.robot;
  Bus& bus = sensor.bus;
  const ChannelNames& channels = sensor.channels;
  const std::vector<depth_frame_t>& frames = sensor.frames;

  const int64_t t0 = NowUtime();
  bus.Publish(channels.joint_state, JointStatesToLcm(State(robot, t0, Q(0.5))));
  bus.Publish(channels.depth_raw, Image(t0 + 5'000));  // waits for the next joint state
  bus.Publish(channels.joint_state, JointStatesToLcm(State(robot, t0 + 10'000, Q(0.5))));
  bus.Publish(channels.depth_raw, Image(t0 - 1'000'000));  // older than every joint state: never posable
  ASSERT_TRUE(bus.SpinUntil([&] { return !frames.empty(); }, 1.0));
  EXPECT_TRUE(
      PoseFromLcm(frames[0].X_WC).isApprox(robot.Flange(Q(0.5)) * robot_params.HandEye(), kPoseTolerance));
  EXPECT_EQ(frames[0].pose_source, depth_frame_t::POSE_SOURCE_ARM_FK);
  EXPECT_TRUE(frames[0].arm_at_rest);
  EXPECT_EQ(frames[0].image.sensor_utime, t0 + 5'000);
  EXPECT_EQ(frames[0].image.data, Image(t0 + 5'000).data) << "no filter, same encoding: the pixels as received";
  // The unposable frame is dropped and counted.
  EXPECT_TRUE(bus.SpinUntil([&] { return bus.counters().dropped == 1; }, 1.0));
  EXPECT_EQ(frames.size(), 1u);
  EXPECT_EQ(sensor.service.frames_published(), 1);
  // A malformed image is refused by the guard, never queued.
  depth_image_t broken = Image(t0 + 6'000);
  broken.data.resize(10);
  broken.data_size = 10;
  bus.Publish(channels.depth_raw, broken);
  EXPECT_TRUE(bus.SpinUntil([&] { return bus.counters().handler_errors >= 1; }, 1.0));
}

TEST(SensorService, FiltersReencodesAndDropsPixelsThatDoNotDecode) {
  SensorParams params;
  params.clip_max_m = 0.9;
  params.output_encoding = "png";
  SensorOnBus sensor(params, Eigen::Isometry3d::Identity());
  const robot::RobotModel& robot = sensor.robot;
  Bus& bus = sensor.bus;
  const ChannelNames& channels = sensor.channels;
  const std::vector<depth_frame_t>& frames = sensor.frames;
  const int64_t t0 = NowUtime();
  bus.Publish(channels.joint_state, JointStatesToLcm(State(robot, t0, Q(0))));
  // A PNG whose header is sound but whose pixels do not inflate: dropped when
  // filtered, and the frame after it still goes out (it must not block the queue).
  depth_image_t corrupt = EncodeDepth(cv::Mat(48, 64, CV_16UC1, cv::Scalar(800)), CameraFromLcm(Image(0).intrinsics),
                                      depth_image_t::ENCODING_PNG16);
  corrupt.sensor_utime = t0 + 2'000;
  for (size_t i = 40; i < corrupt.data.size(); ++i) corrupt.data[i] = 0x5a;
  bus.Publish(channels.depth_raw, corrupt);
  bus.Publish(channels.depth_raw, Image(t0 + 4'000, 2000));  // beyond the clip
  bus.Publish(channels.joint_state, JointStatesToLcm(State(robot, t0 + 10'000, Q(0))));
  ASSERT_TRUE(bus.SpinUntil([&] { return !frames.empty(); }, 1.0));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].image.sensor_utime, t0 + 4'000);
  EXPECT_EQ(frames[0].image.encoding, depth_image_t::ENCODING_PNG16);
  EXPECT_EQ(cv::countNonZero(DecodeDepth(frames[0].image)), 0) << "all of it beyond clip_max_m";
  EXPECT_EQ(bus.counters().dropped, 1);
}

}  // namespace
}  // namespace frontel::sensor
