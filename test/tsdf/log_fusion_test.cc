// Offline fusion of an LCM log (FuseLog, `frontel-tsdf fuse RUN.lcmlog`) on
// logs the test writes: posed frames with a POI_INIT and an OBSERVE give the
// plane's surfels where the plane is, the same map twice; DEPTH_RAW +
// JOINT_STATE are posed as frontel-sensor poses them (the same map as the
// frames posed by hand from FK and the hand-eye transform); a frame with no
// joint state around it is dropped; bad events are counted and skipped; an
// OBSERVE short of frames times out on the log's clock; only the whole
// events before a truncated or lying one are read; a log without frames is
// refused naming the channel.

#include "services/tsdf/service/log_fusion.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/lcm_log.h"
#include "frontel/common/geometry.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "log_writer.h"
#include "support/test_support.h"

namespace frontel::tsdf {
namespace {

namespace fs = std::filesystem;

constexpr double kPlaneZ = 0.3;
constexpr double kCameraZ = 0.8;
constexpr int64_t kT0 = 1'700'000'000'000'000;  // log time of the first event, µs
constexpr double kVoxel = 0.01;

PinholeCamera SmallCamera() {
  PinholeCamera c;
  c.width = 80;
  c.height = 60;
  c.fx = c.fy = 60;
  c.cx = 39.5;
  c.cy = 29.5;
  c.min_range_m = 0.1;
  c.max_range_m = 3.0;
  return c;
}

depth_image_t Image(int64_t sensor_utime, double depth_m, int64_t sequence) {
  const PinholeCamera camera = SmallCamera();
  const cv::Mat depth(camera.height, camera.width, CV_16UC1, cv::Scalar(static_cast<int>(std::lround(depth_m * 1000))));
  depth_image_t image = EncodeDepth(depth, camera, depth_image_t::ENCODING_RAW_U16, 0.001f);
  image.utime = image.sensor_utime = sensor_utime;
  image.camera_id = "test";
  image.sequence = sequence;
  return image;
}

depth_frame_t Frame(int64_t sensor_utime, const Isometry3& X_WC, int64_t id, double depth_m) {
  depth_frame_t f{};
  f.image = Image(sensor_utime, depth_m, id);
  f.utime = sensor_utime;
  f.frame_id = id;
  f.X_WC = PoseToLcm(X_WC);
  f.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  f.arm_at_rest = true;
  return f;
}

// Camera at (0, 0, kCameraZ) looking straight down at the plane.
Isometry3 DownPose() { return MakePose(Eigen::Vector3d(0, 0, kCameraZ), Eigen::Vector4d(0, 1, 0, 0)); }

LogFusionOptions SmallOptions() {
  LogFusionOptions o;
  o.tsdf.volume.resolution = 64;
  o.tsdf.volume.voxel_m = kVoxel;
  o.tsdf.volume.truncation_m = 0.03;
  o.tsdf.volume.threads = 2;
  o.tsdf.initial_center_W = Eigen::Vector3d(0, 0, kCameraZ - 0.32);  // E/2 ahead of the camera: no shift
  o.tsdf.observe_timeout_s = 5.0;
  o.tsdf.fuse_idle_frames = false;
  o.tsdf.collision.workspace_min_W = Eigen::Vector3d(-0.5, -0.5, 0.0);
  o.tsdf.collision.workspace_max_W = Eigen::Vector3d(0.5, 0.5, 1.0);
  return o;
}

poi_init_t PoiInit() {
  poi_init_t init{};
  init.utime = kT0;
  init.request_id = 11;
  poi_t poi{};
  poi.name = "plane";
  poi.center_W[2] = kPlaneZ;
  poi.radius_m = 0.1;
  init.pois = {poi};
  init.num_pois = 1;
  return init;
}

observe_t Observe(int64_t id, int64_t utime, int frames) {
  observe_t o{};
  o.utime = utime;
  o.request_id = id;
  o.num_frames = frames;
  o.after_utime = utime;
  return o;
}

/// POI_INIT, two frames at rest before the OBSERVE (skipped: fuse_idle_frames
/// false), the OBSERVE of 3 frames, 5 frames after it (3 counted, then 2 idle).
std::vector<Event> PosedEvents() {
  const ChannelNames ch;
  std::vector<Event> events{Encoded(kT0, ch.poi_init, PoiInit())};
  int64_t t = kT0 + 100000;
  for (int i = 1; i <= 2; ++i, t += 33000) events.push_back(Encoded(t, ch.depth_frame, Frame(t, DownPose(), i, 0.5)));
  events.push_back(Encoded(t, ch.observe, Observe(21, t, 3)));
  t += 1000;
  for (int i = 3; i <= 7; ++i, t += 33000) events.push_back(Encoded(t, ch.depth_frame, Frame(t, DownPose(), i, 0.5)));
  return events;
}

TEST(LogFusion, PosedFramesGiveThePlaneWhereItIsAndTheSameMapTwice) {
  const std::string log = WriteLog("log_fusion_test_posed", PosedEvents());
  EXPECT_TRUE(IsLcmLog(log));
  const LogFusionResult r = FuseLog(log, SmallOptions());
  EXPECT_EQ(r.frames_channel, "DEPTH_FRAME");
  EXPECT_EQ(r.frames_in_log, 7);
  EXPECT_EQ(r.frames_to_tsdf, 7);
  // Idle frames are skipped as the live service skips them: the 2 before the
  // OBSERVE and the 2 after its 3 (the OBSERVE was done).
  EXPECT_EQ(r.frames_fused, 3);
  EXPECT_EQ(r.frames_idle_skipped, 4);
  EXPECT_EQ(r.poi_inits, 1);
  EXPECT_EQ(r.observes, 1);
  EXPECT_EQ(r.acks_ok, 2);
  EXPECT_EQ(r.acks_failed + r.acks_rejected, 0);
  EXPECT_EQ(r.deltas, 2);  // POI_INIT's, OBSERVE's
  EXPECT_FALSE(r.extracted_at_end);
  EXPECT_EQ(r.messages_bad, 0);
  ASSERT_TRUE(r.map);
  EXPECT_EQ(r.map->version(), 2);
  const map::MapCounts counts = r.map->Counts();
  EXPECT_GT(counts.surfels, 500);
  EXPECT_EQ(static_cast<size_t>(counts.surfels), r.surfels.size());
  EXPECT_EQ(static_cast<size_t>(counts.frontels), r.frontels.size());
  // Surfels sit in the empty voxels just in front of the plane (eq. 1).
  for (const auto& [key, block] : r.map->blocks()) {
    for (const map::Element& e : block.surfels) {
      ASSERT_NEAR(e.position_W.z(), kPlaneZ, 2 * kVoxel) << e.position_W.transpose();
    }
  }
  const LogFusionResult again = FuseLog(log, SmallOptions());
  EXPECT_EQ(map::DigestHash(again.map->blocks()), map::DigestHash(r.map->blocks()));
  // --frames: only the first 4 go to the tsdf (2 skipped, 2 of the OBSERVE's 3).
  LogFusionOptions first4 = SmallOptions();
  first4.max_frames = 4;
  const LogFusionResult cut = FuseLog(log, first4);
  EXPECT_EQ(cut.frames_to_tsdf, 4);
  EXPECT_EQ(cut.frames_fused, 2);
  EXPECT_EQ(cut.acks_ok, 1);  // the OBSERVE never got its 3 frames
}

TEST(LogFusion, RawFramesArePosedAsTheSensorPosesThem) {
  const SystemConfig system = SystemConfig::LoadFile(test::SourceDir() + "/config/system.yaml");
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  auto robot = std::make_shared<robot::RobotModel>(robot::RobotModel::FromUrdfFile(
      system.ResolvePath(robot_params.urdf), robot_params.base_link, robot_params.flange_link));
  Eigen::VectorXd q(6);
  q << 0.0, -0.3, -0.3, 0.0, 1.64, 0.0;  // the simulator's start: the camera looks ahead and down
  const Isometry3 X_WC = robot->Flange(q) * robot_params.HandEye();
  const ChannelNames ch;
  joint_state_t joints{};
  joints.num_joints = robot->num_joints();
  joints.names = robot->joint_names();
  joints.position.assign(q.data(), q.data() + 6);
  joints.velocity.assign(6, 0.0);

  std::vector<Event> raw, posed;
  // A frame exposed before any joint state: the sensor cannot pose it.
  raw.push_back(Encoded(kT0 - 50000, ch.depth_raw, Image(kT0 - 60000, 0.45, 0)));
  int64_t sequence = 1;
  for (int64_t t = kT0; t <= kT0 + 1000000; t += 10000) {  // joint states at 100 Hz for 1 s
    joints.utime = t;
    raw.push_back(Encoded(t, ch.joint_state, joints));
    if ((t - kT0) % 100000 == 50000 && t + 100000 <= kT0 + 1000000) {
      // A frame exposed 5 ms after this joint state, logged when it came.
      const int64_t exposed = t + 5000;
      raw.push_back(Encoded(t + 6000, ch.depth_raw, Image(exposed, 0.45, sequence)));
      posed.push_back(Encoded(t + 6000, ch.depth_frame, Frame(exposed, X_WC, sequence, 0.45)));
      ++sequence;
    }
  }
  LogFusionOptions options = SmallOptions();
  options.tsdf.initial_center_W = X_WC * Eigen::Vector3d(0, 0, 0.32);
  options.robot = robot;
  options.X_FC = robot_params.HandEye();
  options.sensor = system.ServiceParams<sensor::SensorParams>("frontel-sensor");
  const LogFusionResult from_raw = FuseLog(WriteLog("log_fusion_test_raw", raw), options);
  const LogFusionResult from_posed = FuseLog(WriteLog("log_fusion_test_raw_posed", posed), options);
  EXPECT_EQ(from_raw.frames_channel, "DEPTH_RAW");
  EXPECT_EQ(from_raw.frames_in_log, sequence);
  EXPECT_EQ(from_raw.raw_dropped_no_pose, 1);
  EXPECT_EQ(from_raw.frames_to_tsdf, sequence - 1);
  EXPECT_EQ(from_posed.frames_to_tsdf, sequence - 1);
  EXPECT_GE(sequence - 1, 9);
  EXPECT_EQ(from_raw.frames_fused, from_posed.frames_fused);
  // No OBSERVE in these logs: every frame at rest fused (fuse_idle_frames is
  // false in SmallOptions) and one extraction at the end, as for a dataset.
  EXPECT_TRUE(from_raw.idle_frames_fused);
  EXPECT_EQ(from_raw.frames_idle_skipped, 0);
  EXPECT_TRUE(from_raw.extracted_at_end);
  EXPECT_GT(from_raw.map->Counts().surfels, 100);
  EXPECT_EQ(map::DigestHash(from_raw.map->blocks()), map::DigestHash(from_posed.map->blocks()));
  // auto picks DEPTH_FRAME when a log has both.
  std::vector<Event> both = raw;
  both.insert(both.end(), posed.begin(), posed.end());
  const LogFusionResult from_both = FuseLog(WriteLog("log_fusion_test_both", both), options);
  EXPECT_EQ(from_both.frames_channel, "DEPTH_FRAME");
  EXPECT_EQ(map::DigestHash(from_both.map->blocks()), map::DigestHash(from_posed.map->blocks()));
  LogFusionOptions no_robot = options;
  no_robot.robot.reset();
  no_robot.source = LogFusionOptions::Source::kRaw;
  EXPECT_THROW(FuseLog(WriteLog("log_fusion_test_raw2", raw), no_robot), std::invalid_argument);
}

TEST(LogFusion, BadEventsAreCountedAndSkipped) {
  const ChannelNames ch;
  std::vector<Event> events = PosedEvents();
  // A truncated frame, a frame whose image claims 2^31-1 bytes, and bytes of another type.
  Event truncated = events[4];
  truncated.bytes.resize(truncated.bytes.size() / 2);
  depth_frame_t hostile = Frame(kT0 + 150000, DownPose(), 99, 0.5);
  Event lying = Encoded(kT0 + 150000, ch.depth_frame, hostile);
  // image.data_size sits 4 bytes before the pixels at the end of the message.
  const size_t pixels = hostile.image.data.size();
  const size_t at = lying.bytes.size() - pixels - 4;
  lying.bytes[at] = 0x7f;
  lying.bytes[at + 1] = lying.bytes[at + 2] = lying.bytes[at + 3] = 0xff;
  Event wrong = Encoded(kT0 + 160000, ch.depth_frame, PoiInit());
  events.insert(events.begin() + 3, {truncated, lying, wrong});
  const LogFusionResult r = FuseLog(WriteLog("log_fusion_test_bad", events), SmallOptions());
  EXPECT_EQ(r.messages_bad, 3);
  EXPECT_EQ(r.frames_fused, 3);
  EXPECT_EQ(r.acks_ok, 2);
  EXPECT_GT(r.map->Counts().surfels, 500);
}

TEST(LogFusion, ReadsTheWholeEventsBeforeATruncatedOrLyingOne) {
  const std::vector<Event> events = PosedEvents();
  const std::string good = WriteLog("log_fusion_test_framed", events);
  std::string problem = "unset";
  EXPECT_EQ(CountWholeLogEvents(good, &problem), static_cast<int64_t>(events.size()));
  EXPECT_EQ(problem, "");
  // An event whose header claims 2^31-1 bytes of data after the good ones:
  // LCM's reader would allocate that much; it is never read.
  const std::string lying = testing::TempDir() + "/log_fusion_test_lying.lcmlog";
  std::filesystem::copy_file(good, lying, std::filesystem::copy_options::overwrite_existing);
  {
    std::ofstream out(lying, std::ios::binary | std::ios::app);
    const unsigned char header[] = {0xED, 0xA1, 0xDA, 0x01, 0, 0, 0, 0, 0, 0, 0, 99, 0, 0, 0, 0, 0, 0, 0, 1,
                                    0, 0, 0, 11, 0x7f, 0xff, 0xff, 0xff};
    out.write(reinterpret_cast<const char*>(header), sizeof(header));
    out << "DEPTH_FRAME" << std::string(100, 'x');
  }
  EXPECT_EQ(CountWholeLogEvents(lying, &problem), static_cast<int64_t>(events.size()));
  EXPECT_NE(problem.find("claims 11 + 2147483647 bytes"), std::string::npos) << problem;
  const LogFusionResult r = FuseLog(lying, SmallOptions());
  EXPECT_EQ(r.events, static_cast<int64_t>(events.size()));
  EXPECT_EQ(r.frames_fused, 3);
  EXPECT_EQ(r.log_problem, problem);
  // A last event cut short, as a killed logger leaves it.
  const std::string cut = testing::TempDir() + "/log_fusion_test_cut.lcmlog";
  std::filesystem::copy_file(good, cut, std::filesystem::copy_options::overwrite_existing);
  std::filesystem::resize_file(cut, std::filesystem::file_size(good) - 10);
  EXPECT_EQ(CountWholeLogEvents(cut, &problem), static_cast<int64_t>(events.size()) - 1);
  EXPECT_NE(problem.find("event " + std::to_string(events.size() - 1)), std::string::npos) << problem;
  EXPECT_EQ(FuseLog(cut, SmallOptions()).frames_fused, 3);  // the last frame was idle anyway
}

TEST(LogFusion, AnObserveShortOfFramesTimesOutOnTheLogClock) {
  const ChannelNames ch;
  std::vector<Event> events{Encoded(kT0, ch.poi_init, PoiInit()), Encoded(kT0 + 1000, ch.observe, Observe(21, kT0, 5))};
  for (int i = 1; i <= 2; ++i) {
    const int64_t t = kT0 + i * 33000;
    events.push_back(Encoded(t, ch.depth_frame, Frame(t, DownPose(), i, 0.5)));
  }
  // Any event 6 s later (past observe_timeout_s 5 in log time), however fast this runs.
  events.push_back(Encoded(kT0 + 6000000, ch.poi_init, PoiInit()));  // a retry: answered from the cache
  const LogFusionResult r = FuseLog(WriteLog("log_fusion_test_timeout", events), SmallOptions());
  EXPECT_EQ(r.frames_fused, 2);
  EXPECT_EQ(r.acks_failed, 1);
  EXPECT_EQ(r.acks_ok, 2);  // POI_INIT and its retry
  EXPECT_EQ(r.deltas, 1);   // only POI_INIT's: a failed OBSERVE extracts nothing
}

TEST(LogFusion, RefusesLogsWithoutFramesAndFilesThatAreNotLogs) {
  const ChannelNames ch;
  const std::string log = WriteLog("log_fusion_test_empty", {Encoded(kT0, ch.poi_init, PoiInit())});
  try {
    FuseLog(log, SmallOptions());
    ADD_FAILURE() << "a log without frames was fused";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no DEPTH_RAW messages"), std::string::npos) << e.what();
  }
  LogFusionOptions posed = SmallOptions();
  posed.source = LogFusionOptions::Source::kPosed;
  EXPECT_THROW(FuseLog(log, posed), std::invalid_argument);
  EXPECT_THROW(FuseLog(testing::TempDir() + "/no_such.lcmlog", SmallOptions()), std::runtime_error);
  const std::string text = testing::TempDir() + "/log_fusion_test.txt";
  std::ofstream(text) << "not a log\n";
  EXPECT_FALSE(IsLcmLog(text));
  EXPECT_FALSE(IsLcmLog(testing::TempDir()));
  EXPECT_FALSE(IsLcmLog(testing::TempDir() + "/no_such.lcmlog"));
}

}  // namespace
}  // namespace frontel::tsdf
