// frontel-mcap on a recorded run, read back by @mcap/core under node
// (mcap_check.js): an lcm log written here (no bus) with what a run records
// -- the map server's sync replies (two versions of a block, another
// block, a deletion), TASK_STATUS, TSDF_STATUS, SCORE_REQUEST/RESULT,
// JOINT_STATE, ARM_TRAJECTORY, HEARTBEATs -- at known times. The file must
// pass the stream reader's CRC checks and the indexed reader's summary, with
// the known counts per topic, the known time range, the schemas, and every
// message valid against its schema and @foxglove/schemas.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>

#include "frontel/bus/map_codec.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/robot/robot_model.h"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/sim_world/scene_loader.h"
#include "frontel/task_status_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "support/paths.h"
#include "support/test_support.h"

namespace frontel::foxglove {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int64_t kStartUtime = 1700000000000000;  // µs

class LogWriter {
 public:
  explicit LogWriter(const std::string& path) : log_(path, "w") {}
  template <class Msg>
  void Write(int64_t utime, const std::string& channel, const Msg& msg) {
    std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
    msg.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
    lcm::LogEvent e;
    e.eventnum = n_++;
    e.timestamp = utime;
    e.channel = channel;
    e.datalen = static_cast<int32_t>(bytes.size());
    e.data = bytes.data();
    ASSERT_EQ(log_.writeEvent(&e), 0);
  }

 private:
  lcm::LogFile log_;
  int64_t n_ = 0;
};

map_block_t Block(int32_t i, int64_t version, int n_surfels, int n_frontels) {
  map::Block b;
  b.version = version;
  for (int k = 0; k < n_surfels + n_frontels; ++k) {
    map::Element e;
    e.position_W = Eigen::Vector3f(0.25f * i + 0.01f * k + 0.005f, 0.1f, 0.1f);
    e.radius_m = 0.005f;
    (k < n_surfels ? b.surfels : b.frontels).push_back(e);
  }
  return map::EncodeBlock({i, 0, 0}, b, map_block_t::LAYOUT_FLOAT32);
}

map_sync_reply_t Reply(const std::string& client, int64_t version, std::vector<map_block_t> blocks) {
  map_sync_reply_t r{};
  r.client_id = client;
  r.map_version = version;
  r.block_size_m = 0.25f;
  r.num_chunks = 1;
  r.num_blocks = static_cast<int32_t>(blocks.size());
  r.blocks = std::move(blocks);
  return r;
}

TEST(McapExport, McapCoreReadsTheRecordedRun) {
  const std::string src = test::SourceDir(), node_modules = src + "/test/node/node_modules";
  ASSERT_TRUE(fs::exists(node_modules + "/@mcap/core"))
      << node_modules << " lacks @mcap/core: run scripts/setup.sh (it installs the test's npm packages)";
  const fs::path dir = fs::path(test::BinaryDir()) / "test" / "foxglove" / "mcap";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string log_file = (dir / "run.lcmlog").string(), mcap = (dir / "run.mcap").string();
  const auto robot =
      robot::RobotModel::FromUrdfFile(src + "/config/robots/comau_smart_six.urdf", "base_link", "link_6");
  {
    LogWriter log(log_file);
    const int64_t t0 = kStartUtime;
    heartbeat_t beat{};
    beat.process = "frontel-map";
    beat.instance = "frontel-map@h:1";
    beat.state = heartbeat_t::STATE_READY;
    beat.utime = t0;
    log.Write(t0, "HEARTBEAT", beat);
    task_status_t status{};
    status.utime = t0 + 1000;
    status.state = task_status_t::STATE_SCORING;
    status.num_pois = 1;
    status.pois.resize(1);
    status.pois[0].name = "mug";
    status.pois[0].radius_m = 0.2;
    log.Write(t0 + 1000, "TASK_STATUS", status);
    tsdf_status_t tsdf{};
    tsdf.utime = t0 + 2000;
    tsdf.resolution = 64;
    tsdf.voxel_m = 0.01;
    log.Write(t0 + 2000, "TSDF_STATUS", tsdf);
    // Two replicas' replies: block 0 at version 1 (twice: the second copy is no update), block 1.
    log.Write(t0 + 100000, "MAP_SYNC_REPLY", Reply("scorer", 1, {Block(0, 1, 3, 2), Block(1, 1, 1, 0)}));
    log.Write(t0 + 110000, "MAP_SYNC_REPLY", Reply("renders", 1, {Block(0, 1, 3, 2)}));
    joint_state_t joints{};
    joints.num_joints = robot.num_joints();
    joints.names = robot.joint_names();
    joints.position.assign(static_cast<size_t>(robot.num_joints()), 0.2);
    joints.velocity.assign(static_cast<size_t>(robot.num_joints()), 0.0);
    for (int i = 0; i < 10; ++i) {  // 100 Hz for 0.1 s: /tf at 20 Hz shows 2 of them
      joints.utime = t0 + 200000 + 10000 * i;
      log.Write(joints.utime, "JOINT_STATE", joints);
    }
    joint_trajectory_t trajectory{};
    trajectory.utime = t0 + 300000;
    trajectory.num_joints = joints.num_joints;
    trajectory.joint_names = joints.names;
    trajectory.num_points = 3;
    for (int k = 0; k < 3; ++k) {
      joint_trajectory_point_t p{};
      p.time_from_start_s = k;
      p.num_joints = joints.num_joints;
      p.positions.assign(static_cast<size_t>(joints.num_joints), 0.1 * k);
      p.velocities.assign(static_cast<size_t>(joints.num_joints), 0.0);
      trajectory.points.push_back(p);
    }
    log.Write(t0 + 300000, "ARM_TRAJECTORY", trajectory);
    score_request_t request{};
    request.utime = t0 + 400000;
    request.request_id = 5;
    request.method = score_request_t::METHOD_SRP;
    request.intrinsics.width = 56;
    request.intrinsics.height = 54;
    request.intrinsics.fx = request.intrinsics.fy = 52.8;
    request.num_views = 3;
    for (int i = 0; i < 3; ++i) {
      pose_t p{};
      p.position[0] = 0.8;
      p.position[1] = 0.1 * i;
      p.orientation[0] = 1;
      request.X_WC.push_back(p);
      request.volume_center_W.push_back({0, 0, 0});
      request.volume_size_m.push_back(1.5f);
    }
    log.Write(t0 + 400000, "SCORE_REQUEST", request);
    score_result_t result{};
    result.utime = t0 + 500000;
    result.request_id = 5;
    result.status = score_result_t::STATUS_OK;
    result.num_shards = 1;
    result.num_views = 3;
    result.view_indices = {0, 1, 2};
    result.gains = {0.1f, 0.3f, 0.2f};
    log.Write(t0 + 500000, "SCORE_RESULT", result);
    // Version 2: block 0 changed, block 1 emptied (a deletion).
    log.Write(t0 + 600000, "MAP_SYNC_REPLY", Reply("scorer", 2, {Block(0, 2, 4, 1), Block(1, 2, 0, 0)}));
    beat.utime = t0 + 1000000;
    beat.state = heartbeat_t::STATE_DEGRADED;
    beat.last_error = "snapshot failed";
    log.Write(t0 + 1000000, "HEARTBEAT", beat);
  }
  test::ChildProcess exporter({test::BinaryDir() + "/bin/frontel-mcap", log_file, "--out", mcap, "--config",
                               src + "/config/system.yaml"});
  ASSERT_EQ(exporter.Wait(60), 0);
  const std::string summary_file = (dir / "mcap.json").string();
  test::ChildProcess reader(
      {"env", "NODE_PATH=" + node_modules, "node", src + "/test/foxglove/mcap_check.js", mcap, summary_file});
  const int rc = reader.Wait(60);
  std::ifstream in(summary_file);
  ASSERT_TRUE(in) << "no summary at " << summary_file;
  const json s = json::parse(in);
  ASSERT_EQ(rc, 0) << s["errors"].dump(1);
  EXPECT_EQ(s["library"], "frontel");

  // Counts per topic: the generic channels one message per event; the scene topics what changed.
  const json& t = s["topics"];
  EXPECT_EQ(t["HEARTBEAT"]["count"], 2);
  EXPECT_EQ(t["JOINT_STATE"]["count"], 10);
  EXPECT_EQ(t["MAP_SYNC_REPLY"]["count"], 3);
  EXPECT_EQ(t["SCORE_RESULT"]["count"], 1);
  EXPECT_EQ(t["/map"]["count"], 4);  // block 0 v1, block 1 v1, block 0 v2, block 1 deleted
  EXPECT_EQ(t["/tf"]["count"], 2);
  EXPECT_EQ(t["/robot"]["count"], 1);
  EXPECT_EQ(t["/pois"]["count"], 1);
  EXPECT_EQ(t["/tsdf_volume"]["count"], 1);
  EXPECT_EQ(t["/views"]["count"], 1);
  EXPECT_EQ(t["/camera_path"]["count"], 1);
  EXPECT_EQ(t["/log"]["count"], 1);
  // What a viewer scrubbed to the end holds: block 0 at version 2 (4 surfels, 1 frontel), no block 1.
  const json& blocks = t["/map"]["entities"];
  ASSERT_EQ(blocks.size(), 1u) << blocks.dump();
  EXPECT_EQ(blocks["block/0_0_0"]["triangles"], (json{12, 3}));
  EXPECT_EQ(t["/camera_path"]["entities"]["camera_path"]["lines"], (json{3}));
  EXPECT_EQ(t["/views"]["entities"]["candidates"]["lines"], (json{3 * 16}));

  const json& st = s["statistics"];
  int64_t total = 0;
  for (const auto& [topic, v] : t.items()) total += v["count"].get<int64_t>();
  EXPECT_EQ(st["messageCount"], total);
  EXPECT_EQ(s["stream"]["messages"], total);
  EXPECT_GE(st["chunkCount"], 1);
  EXPECT_EQ(s["chunkIndexes"], st["chunkCount"]);
  EXPECT_EQ(st["messageStartTime"], std::to_string(kStartUtime * 1000));
  EXPECT_EQ(st["messageEndTime"], std::to_string((kStartUtime + 1000000) * 1000));
  EXPECT_EQ(s["schemas"]["/map"]["name"], "foxglove.SceneUpdate");
  EXPECT_EQ(s["schemas"]["/map"]["encoding"], "jsonschema");
  EXPECT_EQ(s["schemas"]["/map"]["messageEncoding"], "json");
  EXPECT_EQ(s["schemas"]["/tf"]["name"], "foxglove.FrameTransforms");
  EXPECT_EQ(s["schemas"]["TASK_STATUS"]["name"], "frontel.task_status_t");
  EXPECT_FALSE(t.contains("/scene")) << "no --scene: no scene topic";

  // --scene: the simulated world's objects on /scene, once, every triangle of every object.
  const std::string scene_file = src + "/config/scenes/scenario1.yaml";
  const std::string with_scene = (dir / "scene.mcap").string(), scene_summary = (dir / "scene.json").string();
  test::ChildProcess scene_exporter({test::BinaryDir() + "/bin/frontel-mcap", log_file, "--out", with_scene,
                                     "--config", src + "/config/system.yaml", "--scene", scene_file});
  ASSERT_EQ(scene_exporter.Wait(60), 0);
  test::ChildProcess scene_reader(
      {"env", "NODE_PATH=" + node_modules, "node", src + "/test/foxglove/mcap_check.js", with_scene, scene_summary});
  const int scene_rc = scene_reader.Wait(60);
  const json ss = json::parse(std::ifstream(scene_summary));
  ASSERT_EQ(scene_rc, 0) << ss["errors"].dump(1);
  ASSERT_TRUE(ss["topics"].contains("/scene"));
  EXPECT_EQ(ss["topics"]["/scene"]["count"], 1);
  EXPECT_EQ(ss["schemas"]["/scene"]["name"], "foxglove.SceneUpdate");
  const sim::Scene scene = sim::LoadScene(scene_file);
  const json& objects = ss["topics"]["/scene"]["entities"];
  ASSERT_EQ(objects.size(), scene.objects.size());
  for (const auto& object : scene.objects) {
    ASSERT_TRUE(objects.contains("scene/" + object.name)) << object.name;
    EXPECT_EQ(objects["scene/" + object.name]["triangles"], (json{3 * object.mesh.triangles.size()})) << object.name;
  }
  EXPECT_EQ(ss["topics"]["/map"]["count"], 4) << "the rest as without --scene";
}

}  // namespace
}  // namespace frontel::foxglove
