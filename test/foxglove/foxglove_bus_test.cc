// frontel-foxglove as a process on udpm:// inside the private namespace,
// with frontel-map beside it, and a real Foxglove client: @foxglove/ws-protocol
// under node (ws_client_check.js). The client receives serverInfo and the
// advertisements, every foxglove.* schema agrees with @foxglove/schemas',
// every message it receives validates against @foxglove/schemas and the
// advertised schema, and what it shows is what was published: the map's
// blocks (surfels and frontels, one triangle each), the POIs, the volume,
// the candidate views, the chosen view, the arm's transforms and links, a
// depth image, a heartbeat's error as a log, and TASK_STATUS as JSON.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/robot/robot_model.h"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_status_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "support/paths.h"
#include "support/test_support.h"

namespace frontel::foxglove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kPort = 18765;  // inside the test's own network namespace
constexpr double kTimeoutS = 60;
// The screenshot (960 x 640): pixels of the table top's surfels and of the
// frontel wall the map must show (measured: about 4 times as many), a
// colour tolerance, and the page's panel (top left), left out.
constexpr int kMinSurfelPixels = 4000;
constexpr int kMinFrontelPixels = 400;
constexpr int kColorTolerance = 14;
constexpr int kPanelW = 380, kPanelH = 140;

pose_t Pose(double x, double y, double z) {
  pose_t p{};
  p.position[0] = x;
  p.position[1] = y;
  p.position[2] = z;
  p.orientation[0] = 1;
  return p;
}

camera_intrinsics_t Intrinsics() {
  camera_intrinsics_t k{};
  k.width = 56;
  k.height = 54;
  k.fx = k.fy = 52.8;
  k.cx = 27.5;
  k.cy = 26.5;
  k.min_range_m = 0.1f;
  k.max_range_m = 3.0f;
  return k;
}

map::Element Disk(float x, float y, float z) {
  map::Element e;
  e.position_W = {x, y, z};
  e.normal_W = {0, 0, 1};
  e.radius_m = 0.006f;
  return e;
}

// Pixels of a screenshot (outside the page's panel, top left) near a colour.
int CountNear(const cv::Mat& bgr, const cv::Vec3b& color_bgr, int tolerance, int skip_w, int skip_h) {
  int n = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    for (int x = 0; x < bgr.cols; ++x) {
      if (x < skip_w && y < skip_h) continue;
      const cv::Vec3b p = bgr.at<cv::Vec3b>(y, x);
      bool near = true;
      for (int c = 0; c < 3; ++c) near = near && std::abs(int(p[c]) - int(color_bgr[c])) <= tolerance;
      n += near;
    }
  }
  return n;
}

TEST(FoxgloveBus, FoxgloveClientSeesTheRun) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string src = test::SourceDir(), bin = test::BinaryDir() + "/bin";
  const std::string node_modules = src + "/test/node/node_modules";
  ASSERT_TRUE(fs::exists(node_modules + "/@foxglove/ws-protocol"))
      << node_modules
      << " lacks @foxglove/ws-protocol: run scripts/setup.sh (it installs the test's npm packages)";
  const fs::path dir = fs::path(test::BinaryDir()) / "test" / "foxglove" / "bus";
  fs::remove_all(dir);
  fs::create_directories(dir / "snapshots");
  const std::string config = (dir / "system.yaml").string();
  {
    std::ofstream out(config);
    out << "robot:\n  urdf: " << src << "/config/robots/comau_smart_six.urdf\n"
        << "services:\n"
        << "  frontel-map:\n    block_size_m: 0.25\n    snapshot_dir: " << (dir / "snapshots").string()
        << "\n"
        << "  frontel-foxglove:\n    server: {port: " << kPort
        << "}\n";  // the page found above the executable
  }
  const SystemConfig system = SystemConfig::LoadFile(config);
  const ChannelNames& ch = system.channels;
  const auto robot =
      robot::RobotModel::FromUrdfFile(src + "/config/robots/comau_smart_six.urdf", "base_link", "link_6");

  Bus bus(system.EffectiveLcmUrl());
  std::set<int64_t> applied;
  bool bridge_ready = false;
  bus.Subscribe<map_status_t>(ch.map_status, [&](const map_status_t& s, const MessageInfo&) {
    for (int64_t id : s.applied_delta_ids) applied.insert(id);
  });
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    if (h.process == "frontel-foxglove" && h.state == heartbeat_t::STATE_READY) bridge_ready = true;
  });
  test::ChildProcess map_server(
      {bin + "/frontel-map", "--config", config, "--snapshot-dir", (dir / "snapshots").string()});
  test::ChildProcess bridge({bin + "/frontel-foxglove", "run", "--config", config});

  // The map: block (0,0,0) with 3 surfels and 2 frontels, block (4,0,0) with 1 surfel.
  map::MapDelta delta;
  delta.source = "foxglove_bus_test";
  delta.delta_id = 7;
  delta.surfels = {Disk(0.10f, 0.10f, 0.10f), Disk(0.12f, 0.10f, 0.10f), Disk(0.14f, 0.10f, 0.10f),
                   Disk(1.10f, 0.10f, 0.10f)};
  delta.frontels = {Disk(0.10f, 0.20f, 0.10f), Disk(0.12f, 0.20f, 0.10f)};
  // ... and, for the browser, a table top of surfels with a wall of frontels on it (other blocks).
  for (int i = 0; i <= 60; ++i)
    for (int j = 0; j <= 60; ++j) delta.surfels.push_back(Disk(0.3f + 0.01f * i, -0.3f + 0.01f * j, 0.4f));
  for (int j = 0; j <= 20; ++j) {
    for (int k = 0; k <= 20; ++k) {
      map::Element e = Disk(0.6f, -0.1f + 0.01f * j, 0.41f + 0.01f * k);
      e.normal_W = {-1, 0, 0};
      delta.frontels.push_back(e);
    }
  }
  const auto chunks = map::EncodeDelta(delta, 0.25, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime());
  const double deadline = MonotonicSeconds() + kTimeoutS;
  while (!(applied.count(7) && bridge_ready) && MonotonicSeconds() < deadline) {
    for (const auto& c : chunks) bus.Publish(ch.map_delta, c);
    bus.SpinFor(0.5);
  }
  ASSERT_TRUE(applied.count(7)) << "frontel-map never applied the delta";
  ASSERT_TRUE(bridge_ready) << "frontel-foxglove never reported READY";

  const std::string summary_file = (dir / "client.json").string();
  const std::string need =
      "/map,/pois,/tsdf_volume,/views,/tf,/robot,/depth,/log,TASK_STATUS,HEARTBEAT,JOINT_STATE";
  test::ChildProcess client({"env", "NODE_PATH=" + node_modules, "node",
                             src + "/test/foxglove/ws_client_check.js",
                             "ws://127.0.0.1:" + std::to_string(kPort), summary_file, need, "45"});

  // What a run publishes, again and again until the client has seen it all.
  task_status_t status{};
  status.task_id = "bus-test";
  status.state = task_status_t::STATE_MOVING;
  status.iteration = 3;
  status.max_iterations = 10;
  status.num_pois = 2;
  status.pois.resize(2);
  status.pois[0].name = "mug";
  status.pois[0].center_W[0] = 0.1;
  status.pois[0].radius_m = 0.2;
  status.pois[1].name = "box";
  status.pois[1].center_W[1] = 0.6;
  status.pois[1].radius_m = 0.1;
  status.map_version = 1;
  status.has_target = true;
  status.target_view = 2;
  status.target_poi = "mug";
  status.target_gain = 0.03f;
  status.target_X_WC = Pose(0.5, 0, 0.5);
  status.target_intrinsics = Intrinsics();
  tsdf_status_t tsdf{};
  tsdf.tsdf_id = "tsdf";
  tsdf.resolution = 64;
  tsdf.voxel_m = 0.01;
  tsdf.snap_voxels = 1;
  tsdf.center_W[2] = 0.3;
  score_request_t request{};
  request.request_id = 42;
  request.method = score_request_t::METHOD_SRP;
  request.intrinsics = Intrinsics();
  request.num_views = 4;
  for (int i = 0; i < 4; ++i) {
    request.X_WC.push_back(Pose(0.8, 0.1 * i, 0.4));
    request.volume_center_W.push_back({0, 0, 0});
    request.volume_size_m.push_back(1.5f);
  }
  score_result_t result{};
  result.request_id = 42;
  result.scorer_id = "scorer";
  result.method = score_request_t::METHOD_SRP;
  result.backend = "cpu";
  result.num_shards = 1;
  result.status = score_result_t::STATUS_OK;
  result.num_views = 4;
  result.view_indices = {0, 1, 2, 3};
  result.gains = {0.01f, 0.04f, 0.02f, 0.03f};
  joint_state_t joints{};
  joints.num_joints = robot.num_joints();
  joints.names = robot.joint_names();
  joints.position.assign(static_cast<size_t>(robot.num_joints()), 0.1);
  joints.velocity.assign(static_cast<size_t>(robot.num_joints()), 0.0);
  heartbeat_t beat{};
  beat.process = "frontel-test";
  beat.instance = "frontel-test@here:1";
  beat.host = "here";
  beat.state = heartbeat_t::STATE_DEGRADED;
  beat.last_error = "test: disk full";
  PinholeCamera camera;
  camera.width = 8;
  camera.height = 6;
  camera.fx = camera.fy = 8;
  camera.cx = 3.5;
  camera.cy = 2.5;
  cv::Mat depth(6, 8, CV_16UC1);
  for (int v = 0; v < 6; ++v)
    for (int u = 0; u < 8; ++u) depth.at<uint16_t>(v, u) = static_cast<uint16_t>(1000 + 10 * v + u);
  depth_frame_t frame{};
  frame.frame_id = 1;
  frame.X_WC = Pose(0.5, 0, 0.5);
  frame.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  frame.image = EncodeDepth(depth, camera, depth_image_t::ENCODING_RAW_U16);
  frame.image.camera_id = "wrist";

  int rc = -1;
  while ((rc = client.Wait(0)) == -1 && MonotonicSeconds() < deadline + kTimeoutS) {
    const int64_t now = NowUtime();
    status.utime = tsdf.utime = request.utime = result.utime = joints.utime = beat.utime = now;
    frame.utime = frame.image.utime = frame.image.sensor_utime = now;
    bus.Publish(ch.task_status, status);
    bus.Publish(ch.tsdf_status, tsdf);
    bus.Publish(ch.score_request, request);
    bus.Publish(ch.score_result, result);
    bus.Publish(ch.joint_state, joints);
    bus.Publish(ch.heartbeat, beat);
    bus.Publish(ch.depth_frame, frame);
    bus.SpinFor(0.3);
  }
  ASSERT_NE(rc, -1) << "the node client did not finish";
  std::ifstream in(summary_file);
  ASSERT_TRUE(in) << "no summary from the node client at " << summary_file;
  const json s = json::parse(in);
  EXPECT_EQ(rc, 0) << "node client: " << s["errors"].dump(1);
  EXPECT_EQ(s["errors"].size(), 0u) << s["errors"].dump(1);
  EXPECT_EQ(s["serverInfo"]["name"], "frontel-foxglove");

  std::map<std::string, std::string> schema_of;
  for (const auto& c : s["channels"]) schema_of[c["topic"]] = c["schemaName"];
  EXPECT_EQ(schema_of["/map"], "foxglove.SceneUpdate");
  EXPECT_EQ(schema_of["/tf"], "foxglove.FrameTransforms");
  EXPECT_EQ(schema_of["/depth"], "foxglove.RawImage");
  EXPECT_EQ(schema_of["/log"], "foxglove.Log");
  EXPECT_EQ(schema_of["TASK_STATUS"], "frontel.task_status_t");
  EXPECT_EQ(schema_of["HEARTBEAT"], "frontel.heartbeat_t");

  // The map: one entity per block, a triangle (3 points) per element, frontels apart.
  const json& blocks = s["entities"]["/map"];
  ASSERT_TRUE(blocks.contains("block/0_0_0")) << blocks.dump();
  ASSERT_TRUE(blocks.contains("block/4_0_0")) << blocks.dump();
  const json& b0 = blocks["block/0_0_0"]["triangles"];
  ASSERT_EQ(b0.size(), 2u);
  EXPECT_EQ(b0[0]["points"].size(), 9u);  // 3 surfels
  EXPECT_EQ(b0[1]["points"].size(), 6u);  // 2 frontels
  EXPECT_NE(b0[0]["color"], b0[1]["color"]);
  EXPECT_EQ(blocks["block/4_0_0"]["triangles"][0]["points"].size(), 3u);

  const json& pois = s["samples"]["/pois"]["entities"][0];
  ASSERT_EQ(pois["spheres"].size(), 2u);
  EXPECT_DOUBLE_EQ(pois["spheres"][0]["size"]["x"].get<double>(), 0.4);
  EXPECT_EQ(pois["texts"][1]["text"], "box");
  const json& volume = s["samples"]["/tsdf_volume"]["entities"][0]["lines"][0];
  EXPECT_EQ(volume["points"].size(), 24u);  // 12 edges
  const json& views = s["entities"]["/views"];
  ASSERT_TRUE(views.contains("candidates") && views.contains("chosen")) << views.dump();
  EXPECT_EQ(views["candidates"]["lines"][0]["points"].size(), 4u * 16u);  // 4 views, 8 segments each
  EXPECT_EQ(views["candidates"]["lines"][0]["colors"][0],
            (json{{"r", 1.0}, {"g", 0.0}, {"b", 0.0}, {"a", 1.0}}))
      << "the best view (gain 0.04) first, red";
  EXPECT_EQ(views["chosen"]["lines"][0]["points"].size(), 16u);
  EXPECT_EQ(s["samples"]["/tf"]["transforms"].size(), robot.links().size() + 1);  // every link and the camera
  EXPECT_EQ(s["samples"]["/robot"]["entities"].size(), robot.links().size());
  const json& image = s["samples"]["/depth"];
  EXPECT_EQ(image["width"], 8);
  EXPECT_EQ(image["height"], 6);
  EXPECT_EQ(image["encoding"], "16UC1");
  EXPECT_EQ(image["step"], 16);
  EXPECT_EQ(image["data"].get<std::string>().size(), 4u * ((8 * 6 * 2 + 2) / 3));
  EXPECT_EQ(s["samples"]["/log"]["message"], "test: disk full");
  EXPECT_EQ(s["samples"]["/log"]["level"], 4);
  EXPECT_EQ(s["samples"]["TASK_STATUS"]["iteration"], 3);
  EXPECT_EQ(s["samples"]["TASK_STATUS"]["pois"][1]["name"], "box");
  EXPECT_EQ(s["samples"]["TASK_STATUS"]["target_X_WC"]["position"][0], 0.5);

  // The built-in page (three.js from libjs-three, served by the bridge) in
  // headless Chromium: the screenshot, kept in the build folder, shows the map.
  const std::string shot = (dir / "view.png").string();
  fs::remove(shot);
  test::ChildProcess browser({"chromium", "--headless=new", "--no-sandbox", "--use-angle=swiftshader",
                              "--enable-unsafe-swiftshader", "--hide-scrollbars", "--window-size=960,640",
                              "--virtual-time-budget=20000", "--screenshot=" + shot,
                              "http://127.0.0.1:" + std::to_string(kPort) + "/"});
  const double browser_deadline = MonotonicSeconds() + 120;
  while ((rc = browser.Wait(0)) == -1 && MonotonicSeconds() < browser_deadline) {
    status.utime = joints.utime = NowUtime();
    bus.Publish(ch.task_status, status);
    bus.Publish(ch.joint_state, joints);
    bus.SpinFor(0.3);
  }
  ASSERT_EQ(rc, 0) << "chromium did not take the screenshot";
  const cv::Mat image_bgr = cv::imread(shot, cv::IMREAD_COLOR);
  ASSERT_FALSE(image_bgr.empty()) << "no screenshot at " << shot;
  const int background = CountNear(image_bgr, {0x2a, 0x23, 0x20}, 6, 0, 0);
  // The table top's surfels lit from above are (189, 195, 205) (Palette
  // surfel under the page's lights; the arm's links are darker), frontels
  // orange, the one orange thing in the scene.
  const int surfel_px = CountNear(image_bgr, {205, 195, 189}, kColorTolerance, kPanelW, kPanelH);
  int frontel_px = 0;
  for (int y = 0; y < image_bgr.rows; ++y) {
    for (int x = 0; x < image_bgr.cols; ++x) {
      if (x < kPanelW && y < kPanelH) continue;
      const cv::Vec3b p = image_bgr.at<cv::Vec3b>(y, x);
      const int b = p[0], g = p[1], r = p[2];
      frontel_px += r > 100 && r > g + 40 && g > b + 20;
    }
  }
  std::printf("screenshot %s: %d background, %d surfel and %d frontel pixels of %d\n", shot.c_str(),
              background, surfel_px, frontel_px, image_bgr.rows * image_bgr.cols);
  EXPECT_GT(surfel_px, kMinSurfelPixels) << "the map's surfels are not drawn in " << shot;
  EXPECT_GT(frontel_px, kMinFrontelPixels) << "the map's frontels are not drawn in " << shot;

  bridge.Signal(SIGTERM);
  EXPECT_EQ(bridge.Wait(10), 0);
  map_server.Signal(SIGTERM);
  map_server.Wait(10);
}

}  // namespace
}  // namespace frontel::foxglove
