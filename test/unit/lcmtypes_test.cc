// Round trip of every LCM type: encode, decode, re-encode gives the same
// bytes and the fields survive; and every .lcm file in lcmtypes/ is covered.

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "frontel/arm_status_t.hpp"
#include "frontel/arm_stop_t.hpp"
#include "frontel/base_move_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/bus_probe_t.hpp"
#include "frontel/camera_intrinsics_t.hpp"
#include "frontel/chunk_t.hpp"
#include "frontel/collision_map_t.hpp"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_point_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/map_block_edit_t.hpp"
#include "frontel/map_block_t.hpp"
#include "frontel/map_delta_t.hpp"
#include "frontel/map_digest_t.hpp"
#include "frontel/map_region_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/map_sync_request_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/poi_t.hpp"
#include "frontel/pose_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/candidate_views_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_command_t.hpp"
#include "frontel/task_status_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "support/test_support.h"

namespace frontel {
namespace {

std::set<std::string>& Tested() {
  static std::set<std::string> names;
  return names;
}

template <class T>
std::vector<uint8_t> Encode(const T& msg) {
  std::vector<uint8_t> bytes(static_cast<size_t>(msg.getEncodedSize()));
  EXPECT_EQ(msg.encode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  return bytes;
}

/// Encodes, decodes and re-encodes; returns the decoded copy.
template <class T>
T RoundTrip(const T& msg) {
  Tested().insert(T::getTypeName());
  const auto bytes = Encode(msg);
  T decoded;
  EXPECT_EQ(decoded.decode(bytes.data(), 0, static_cast<int>(bytes.size())), static_cast<int>(bytes.size()));
  EXPECT_EQ(Encode(decoded), bytes) << T::getTypeName();
  // A truncated copy must not decode.
  if (bytes.size() > 8) {
    T truncated;
    EXPECT_LT(truncated.decode(bytes.data(), 0, static_cast<int>(bytes.size()) - 1), 0) << T::getTypeName();
  }
  return decoded;
}

pose_t SamplePose() {
  pose_t p{};
  p.position[0] = 1.5;
  p.position[1] = -2.25;
  p.position[2] = 0.125;
  p.orientation[0] = 0.5;
  p.orientation[1] = 0.5;
  p.orientation[2] = -0.5;
  p.orientation[3] = 0.5;
  return p;
}

camera_intrinsics_t SampleIntrinsics() {
  camera_intrinsics_t k{};
  k.width = 560;
  k.height = 540;
  k.fx = k.fy = 528;
  k.cx = 279.5;
  k.cy = 269.5;
  k.min_range_m = 0.5f;
  k.max_range_m = 4.0f;
  return k;
}

depth_image_t SampleDepthImage() {
  depth_image_t d{};
  d.utime = 10;
  d.sensor_utime = 9;
  d.camera_id = "wrist";
  d.sequence = 77;
  d.intrinsics = SampleIntrinsics();
  d.depth_unit_m = 0.001f;
  d.encoding = depth_image_t::ENCODING_PNG16;
  d.data = {1, 2, 3, 4, 5};
  d.data_size = 5;
  return d;
}

map_block_t SampleBlock(int i) {
  map_block_t b{};
  b.key[0] = i;
  b.key[1] = -i;
  b.key[2] = 3;
  b.version = 40 + i;
  b.checksum = -1234567890123LL;
  b.layout = map_block_t::LAYOUT_FLOAT32;
  b.num_surfels = 1;
  b.num_frontels = 0;
  b.data.assign(28, static_cast<uint8_t>(i));
  b.data_size = 28;
  return b;
}

TEST(LcmTypes, Pose) { EXPECT_EQ(RoundTrip(SamplePose()).orientation[2], -0.5); }
TEST(LcmTypes, CameraIntrinsics) { EXPECT_EQ(RoundTrip(SampleIntrinsics()).width, 560); }

TEST(LcmTypes, Heartbeat) {
  heartbeat_t h{};
  h.utime = 1;
  h.process = "frontel-tsdf";
  h.instance = "frontel-tsdf@host:1";
  h.host = "host";
  h.pid = 42;
  h.state = heartbeat_t::STATE_DEGRADED;
  h.msgs_bad = 3;
  h.last_error = "oops";
  h.num_counters = 2;
  h.counter_names = {"frames", "drops"};
  h.counter_values = {100, 2};
  const auto back = RoundTrip(h);
  EXPECT_EQ(back.counter_names[1], "drops");
  EXPECT_EQ(back.counter_values[0], 100);
}

TEST(LcmTypes, JointStateAndTrajectory) {
  joint_state_t s{};
  s.utime = 5;
  s.num_joints = 2;
  s.names = {"joint_1", "joint_2"};
  s.position = {0.1, -0.2};
  s.velocity = {0.0, 1.0};
  EXPECT_EQ(RoundTrip(s).position[1], -0.2);

  joint_trajectory_point_t p{};
  p.time_from_start_s = 0.5;
  p.num_joints = 2;
  p.positions = {1, 2};
  p.velocities = {3, 4};
  RoundTrip(p);

  joint_trajectory_t t{};
  t.utime = 6;
  t.trajectory_id = 99;
  t.num_joints = 2;
  t.joint_names = s.names;
  t.num_points = 2;
  t.points = {p, p};
  t.points[1].time_from_start_s = 1.5;
  EXPECT_EQ(RoundTrip(t).points[1].time_from_start_s, 1.5);

  arm_status_t a{};
  a.utime = 7;
  a.trajectory_id = 99;
  a.state = arm_status_t::STATE_REJECTED;
  a.reason = "joint_2 velocity 3.1 rad/s over the limit 2.79 rad/s";
  a.contact = true;
  a.contact_description = "link_4 / table_1";
  EXPECT_EQ(RoundTrip(a).state, arm_status_t::STATE_REJECTED);
  arm_stop_t stop{};
  stop.utime = 3;
  stop.stop_id = 77;
  stop.trajectory_id = 9;
  stop.reason = "operator";
  const arm_stop_t stop_back = RoundTrip(stop);
  EXPECT_EQ(stop_back.stop_id, 77);
  EXPECT_EQ(stop_back.trajectory_id, 9);
  EXPECT_EQ(stop_back.reason, "operator");
}

TEST(LcmTypes, BaseMoveAndState) {
  base_move_t move{};
  move.utime = 5;
  move.move_id = 12;
  move.X_WB = SamplePose();
  const base_move_t move_back = RoundTrip(move);
  EXPECT_EQ(move_back.move_id, 12);
  EXPECT_EQ(move_back.X_WB.position[1], move.X_WB.position[1]);
  base_state_t state{};
  state.utime = 8;
  state.since_utime = 6;
  state.move_id = 12;
  state.state = base_state_t::STATE_REJECTED;
  state.reason = "the arm is moving";
  state.X_WB = SamplePose();
  const base_state_t state_back = RoundTrip(state);
  EXPECT_EQ(state_back.since_utime, 6);
  EXPECT_EQ(state_back.state, base_state_t::STATE_REJECTED);
  EXPECT_EQ(state_back.reason, "the arm is moving");
  EXPECT_EQ(state_back.X_WB.orientation[0], state.X_WB.orientation[0]);
}

TEST(LcmTypes, DepthImageAndFrame) {
  EXPECT_EQ(RoundTrip(SampleDepthImage()).data[4], 5);
  depth_frame_t f{};
  f.utime = 11;
  f.frame_id = 3;
  f.X_WC = SamplePose();
  f.pose_source = depth_frame_t::POSE_SOURCE_ARM_FK;
  f.arm_at_rest = true;
  f.image = SampleDepthImage();
  EXPECT_EQ(RoundTrip(f).image.camera_id, "wrist");
}

TEST(LcmTypes, PoiInitObserveAck) {
  poi_t poi{};
  poi.name = "mug";
  poi.center_W[0] = 1;
  poi.center_W[1] = 0.5;
  poi.center_W[2] = 0.8;
  poi.radius_m = 0.2;
  RoundTrip(poi);
  poi_init_t init{};
  init.utime = 1;
  init.request_id = 12;
  init.num_pois = 2;
  init.pois = {poi, poi};
  EXPECT_EQ(RoundTrip(init).pois[1].name, "mug");

  observe_t o{};
  o.utime = 2;
  o.request_id = 13;
  o.num_frames = 5;
  o.after_utime = 100;
  EXPECT_EQ(RoundTrip(o).num_frames, 5);

  request_ack_t ack{};
  ack.utime = 3;
  ack.request_id = 13;
  ack.request_type = request_ack_t::REQUEST_OBSERVE;
  ack.responder = "frontel-tsdf@h:1";
  ack.status = request_ack_t::STATUS_OK;
  ack.delta_id = 8;
  ack.frames_integrated = 5;
  ack.unknown_voxels_in_pois = 123456;
  EXPECT_EQ(RoundTrip(ack).unknown_voxels_in_pois, 123456);
}

TEST(LcmTypes, TsdfStatus) {
  tsdf_status_t s{};
  s.utime = 4;
  s.tsdf_id = "frontel-tsdf@h:1";
  s.resolution = 512;
  s.voxel_m = 0.0029;
  s.snap_voxels = 8;
  s.origin_k[0] = -256;
  s.origin_k[1] = -256;
  s.origin_k[2] = -16;
  s.center_W[2] = 0.696;
  s.moves = 3;
  const tsdf_status_t back = RoundTrip(s);
  EXPECT_EQ(back.origin_k[2], -16);
  EXPECT_EQ(back.center_W[2], 0.696);
  EXPECT_EQ(back.voxel_m, 0.0029);
  EXPECT_EQ(back.snap_voxels, 8);
}

TEST(LcmTypes, MapDeltaSyncDigestStatus) {
  map_region_t box{};
  box.shape = map_region_t::SHAPE_BOX;
  box.min_W[0] = -1;
  box.max_W[0] = 1;
  map_region_t sphere{};
  sphere.shape = map_region_t::SHAPE_SPHERE;
  sphere.center_W[2] = 0.8;
  sphere.radius_m = 0.2;
  RoundTrip(sphere);
  RoundTrip(SampleBlock(1));

  map_delta_t d{};
  d.utime = 1;
  d.delta_id = 5;
  d.source = "frontel-tsdf@h:1";
  d.block_size_m = 0.1f;
  d.chunk_index = 0;
  d.num_chunks = 2;
  d.num_clear_regions = 2;
  d.clear_regions = {box, sphere};
  d.num_blocks = 2;
  d.blocks = {SampleBlock(1), SampleBlock(2)};
  map_block_edit_t edit{};
  edit.kind = map_block_edit_t::EDIT_DIFF;
  edit.base_checksum = -7;
  edit.num_removed_surfels = 1;
  edit.num_removed_frontels = 1;
  edit.num_removed = 2;
  edit.removed_W = {{0.1f, 0.2f, 0.3f}, {-0.1f, 0.0f, 0.5f}};
  edit.block = SampleBlock(3);
  EXPECT_FLOAT_EQ(RoundTrip(edit).removed_W[1][2], 0.5f);
  d.num_edits = 1;
  d.edits = {edit};
  EXPECT_EQ(RoundTrip(d).blocks[1].key[1], -2);

  map_sync_request_t r{};
  r.utime = 1;
  r.request_id = 4;
  r.client_id = "scorer";
  r.since_version = 17;
  r.num_keys = 2;
  r.keys = {{1, 2, 3}, {-4, -5, -6}};
  EXPECT_EQ(RoundTrip(r).keys[1][2], -6);

  map_sync_reply_t reply{};
  reply.utime = 2;
  reply.request_id = 4;
  reply.client_id = "scorer";
  reply.map_version = 20;
  reply.block_size_m = 0.1f;
  reply.chunk_index = 1;
  reply.num_chunks = 3;
  reply.num_blocks = 1;
  reply.blocks = {SampleBlock(3)};
  EXPECT_EQ(RoundTrip(reply).blocks[0].version, 43);

  map_digest_t g{};
  g.utime = 3;
  g.request_id = 4;
  g.client_id = "scorer";
  g.map_version = 20;
  g.num_blocks = 2;
  g.keys = {{0, 0, 0}, {1, 1, 1}};
  g.versions = {3, 20};
  g.checksums = {-1, 1};
  EXPECT_EQ(RoundTrip(g).checksums[0], -1);

  map_status_t s{};
  s.utime = 4;
  s.server_id = "map";
  s.map_version = 20;
  s.num_blocks = 2;
  s.num_surfels = 1000;
  s.num_frontels = 50;
  s.bytes = 29400;
  s.num_applied = 2;
  s.applied_delta_ids = {5, 6};
  s.applied_versions = {19, 20};
  EXPECT_EQ(RoundTrip(s).applied_versions[1], 20);
}

TEST(LcmTypes, CandidateViews) {
  candidate_views_t v{};
  v.utime = 1;
  v.task_id = "scenario1";
  v.method = "random";
  v.num_views = 2;
  v.X_WC = {SamplePose(), SamplePose()};
  v.poi_index = {0, 2};
  const auto back = RoundTrip(v);
  EXPECT_EQ(back.poi_index[1], 2);
  EXPECT_EQ(back.method, "random");
}

TEST(LcmTypes, ScoreRequestAndResult) {
  score_request_t q{};
  q.utime = 1;
  q.request_id = 2;
  q.method = score_request_t::METHOD_SRP;
  q.min_map_version = 7;
  q.intrinsics = SampleIntrinsics();
  q.num_views = 2;
  q.X_WC = {SamplePose(), SamplePose()};
  q.volume_center_W = {{1, 2, 3}, {4, 5, 6}};
  q.volume_size_m = {1.5f, 1.5f};
  EXPECT_EQ(RoundTrip(q).volume_center_W[1][0], 4);

  score_result_t r{};
  r.utime = 2;
  r.request_id = 2;
  r.scorer_id = "scorer-0";
  r.method = score_request_t::METHOD_SRP;
  r.backend = "cpu";
  r.shard_index = 0;
  r.num_shards = 2;
  r.map_version = 7;
  r.status = score_result_t::STATUS_OK;
  r.num_views = 1;
  r.view_indices = {0};
  r.gains = {0.0125f};
  r.num_phases = 2;
  r.phase_names = {"render", "reduce"};
  r.phase_seconds = {0.5f, 0.01f};
  EXPECT_EQ(RoundTrip(r).phase_names[1], "reduce");
}

TEST(LcmTypes, CollisionMapTaskChunkProbe) {
  collision_map_t c{};
  c.utime = 1;
  c.observe_request_id = 3;
  c.resolution_m = 0.05;
  c.bounds_min_W[0] = -1.25;
  c.bounds_max_W[0] = 1.25;
  c.data = {9, 8, 7};
  c.data_size = 3;
  EXPECT_EQ(RoundTrip(c).resolution_m, 0.05);

  task_command_t cmd{};
  cmd.utime = 1;
  cmd.command_id = 2;
  cmd.command = task_command_t::COMMAND_START;
  cmd.task_file = "config/tasks/scenario1.yaml";
  RoundTrip(cmd);

  task_status_t ts{};
  ts.utime = 1;
  ts.task_id = "scenario1";
  ts.last_command_id = 2;
  ts.state = task_status_t::STATE_MOVING;
  ts.iteration = 3;
  ts.max_iterations = 10;
  ts.best_gain = 0.03f;
  ts.candidates_tried = 4;
  ts.planning_time_s = 1.25f;
  ts.unknown_voxels_in_pois = 5000;
  ts.message = "trying candidate 4";
  EXPECT_EQ(RoundTrip(ts).candidates_tried, 4);

  chunk_t k{};
  k.utime = 1;
  k.sender = "s";
  k.payload_id = 2;
  k.type_fingerprint = 3;
  k.payload_size = 10;
  k.chunk_index = 1;
  k.offset = 6;
  k.num_chunks = 2;
  k.data = {1, 2, 3, 4};
  k.data_size = 4;
  EXPECT_EQ(RoundTrip(k).offset, 6);

  bus_probe_t p{};
  p.utime = 1;
  p.request_id = 2;
  p.sender = "ping";
  p.kind = bus_probe_t::KIND_REQUEST;
  p.request_utime = 1;
  p.data_checksum = 77;
  p.data = {1};
  p.data_size = 1;
  RoundTrip(p);
}

TEST(LcmTypes, WrongFingerprintDoesNotDecode) {
  const auto bytes = Encode(SamplePose());
  camera_intrinsics_t other{};
  EXPECT_LT(other.decode(bytes.data(), 0, static_cast<int>(bytes.size())), 0);
}

// Runs last (gtest keeps declaration order within a file): every type in
// lcmtypes/ has been round-tripped above.
TEST(LcmTypes, ZzEveryLcmFileIsCovered) {
  std::set<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(test::SourceDir() + "/lcmtypes")) {
    if (entry.path().extension() == ".lcm") files.insert(entry.path().stem().string());
  }
  ASSERT_FALSE(files.empty()) << "no .lcm files found under " << test::SourceDir();
  for (const auto& f : files) EXPECT_TRUE(Tested().count(f)) << f << " has no round-trip test";
}

}  // namespace
}  // namespace frontel
