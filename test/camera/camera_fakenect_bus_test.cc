// frontel-camera --driver freenect on Debian's fakenect, in the private
// network namespace, against the simulator's own camera. frontel-sim
// record-fakenect renders the wrist camera's view (arm at its initial
// position) as a Kinect recording (11-bit raw). Run A: frontel-sim publishes
// its own DEPTH_RAW; run B: frontel-sim --no-camera (joint states only) and
// frontel-camera replaying the recording through fakenect's libfreenect.
// Both go through frontel-sensor into a fresh frontel-tsdf, and one OBSERVE
// each extracts the surfels. The camera's frames match the simulator's within
// the 11-bit encoding's quantisation, pixel by pixel, and the two fusions
// give the same surface (the same surfel voxels but for a thin fringe).

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>

#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/map_codec.h"
#include "frontel/bus/request.h"
#include "frontel/common/kinect_depth.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map_delta_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "support/test_support.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;

constexpr double kVoxelM = 0.01;
constexpr int kObserveFrames = 5;
constexpr int kRecordedFrames = 80;  // 8 s at 10 Hz: the replay outlasts run B
// Element voxels of one run with no element voxel of the other within one
// voxel (26-neighbourhood), as a fraction: measured 0 (a table and two
// objects at 0.6 - 1.2 m, where a raw step is 1 - 4 mm).
constexpr double kMaxUnmatchedFraction = 0.005;
// Element voxels in one run and not the other (the TSDF's zero crossing
// moved by the quantisation into a neighbouring voxel), as a fraction of the
// union: measured 0.11% of 3793 surfels.
constexpr double kMaxSymmetricDifference = 0.02;

struct Dirs {
  fs::path root, recording;
  std::string config;
};

Dirs WriteConfig() {
  Dirs d;
  d.root = fs::path(testing::TempDir()) / ("camera_fakenect_bus_test_" + std::to_string(::getpid()));
  fs::remove_all(d.root);
  fs::create_directories(d.root);
  d.recording = d.root / "recording";
  std::ofstream(d.root / "scene.yaml")
      << "name: camera_fakenect_bus_test\n"
         "tables:\n"
         "  - {name: table_front, size: [0.5, 1.0, 0.75], pose: {xyz: [0.85, 0.0, 0.0]}}\n"
         "objects:\n"
         "  - name: mug\n"
         "    mesh: {mug: {radius_m: 0.045, height_m: 0.10}}\n"
         "    pose: {xyz: [0.80, -0.15, 0.75], rpy_deg: [0, 0, 135]}\n"
         "  - name: l_block\n"
         "    mesh: {l_block: {length_m: 0.16, height_m: 0.14, depth_m: 0.07, thickness_m: 0.03}}\n"
         "    pose: {xyz: [0.85, 0.15, 0.75], rpy_deg: [0, 0, 200]}\n"
         "pois:\n"
         "  - {name: table, center: [0.85, 0.0, 0.8], radius_m: 0.2}\n";
  YAML::Node root = YAML::LoadFile(test::SourceDir() + "/config/system.yaml");
  root["robot"]["urdf"] = test::SourceDir() + "/config/robots/comau_smart_six.urdf";
  const KinectDepthConstants kinect;
  YAML::Node sim;
  sim["scene"] = (d.root / "scene.yaml").string();
  // The Kinect's geometry, as frontel-camera reports it from the constants.
  YAML::Node camera;
  camera["width"] = 640;
  camera["height"] = 480;
  camera["fx"] = kinect.FocalLengthPx();
  camera["fy"] = kinect.FocalLengthPx();
  camera["cx"] = 320.0;
  camera["cy"] = 240.0;
  camera["rate_hz"] = 10.0;
  camera["noise"]["enabled"] = false;
  camera["renderer"]["shader_dir"] = test::SourceDir() + "/shaders";
  sim["camera"] = camera;
  root["services"]["frontel-sim"] = sim;
  YAML::Node tsdf = root["services"]["frontel-tsdf"];
  // 1.28 m, centred half its edge in front of the camera at the arm's
  // initial position (so it does not shift): the table top and both objects.
  tsdf["volume"]["resolution"] = 128;
  tsdf["volume"]["voxel_m"] = kVoxelM;
  tsdf["volume"]["threads"] = 2;
  tsdf["initial_center_W"] = std::vector<double>{0.82, 0.0, 0.90};
  tsdf["checkpoint"]["dir"] = "";
  tsdf["delta_layout"] = "float32";
  // The OBSERVE's delta holds every element extracted (the runs compare them), not only what changed.
  tsdf["delta_changes_only"] = false;
  root["services"]["frontel-tsdf"] = tsdf;
  root["services"]["frontel-camera"]["driver"] = "freenect";
  d.config = (d.root / "system.yaml").string();
  std::ofstream(d.config) << root;
  return d;
}

using VoxelKey = std::array<int, 3>;

struct RunResult {
  std::optional<depth_image_t> raw;  ///< the first DEPTH_RAW seen
  std::set<VoxelKey> surfels;        ///< voxels holding a surfel after the OBSERVE
  std::set<VoxelKey> frontels;       ///< ... and a frontel
  std::map<std::string, int64_t> camera_counters;
};

/// sensor + tsdf already running beside the depth source: waits for posed
/// frames, sends one OBSERVE, gathers its MAP_DELTA's surfels.
void Observe(Bus& bus, const SystemConfig& system, RunResult* run) {
  const ChannelNames& ch = system.channels;
  int64_t frames = 0;
  std::map<int64_t, std::map<int, map_delta_t>> chunks;
  auto s1 = bus.Subscribe<depth_image_t>(ch.depth_raw, [&](const depth_image_t& m, const MessageInfo&) {
    if (!run->raw) run->raw = m;
  });
  auto s2 = bus.Subscribe<depth_frame_t>(ch.depth_frame,
                                         [&](const depth_frame_t&, const MessageInfo&) { ++frames; });
  auto s3 = bus.Subscribe<map_delta_t>(
      ch.map_delta, [&](const map_delta_t& m, const MessageInfo&) { chunks[m.delta_id][m.chunk_index] = m; });
  ASSERT_TRUE(bus.SpinUntil([&] { return frames >= 2 && run->raw.has_value(); }, 30.0))
      << "no posed DEPTH_FRAME reached the bus (" << frames << ")";
  observe_t observe{};
  observe.utime = NowUtime();
  observe.request_id = NewRequestId();
  observe.num_frames = kObserveFrames;
  RetryPolicy policy;
  policy.timeout_s = 8.0;
  policy.max_attempts = 2;
  const auto ack = Call<request_ack_t>(bus, ch.observe, observe, ch.tsdf_ack, policy);
  ASSERT_TRUE(ack.reply.has_value()) << "no OBSERVE ack";
  ASSERT_EQ(ack.reply->status, request_ack_t::STATUS_OK) << ack.reply->error;
  EXPECT_GE(ack.reply->frames_integrated, kObserveFrames);
  const int64_t id = ack.reply->delta_id;
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return chunks.count(id) && !chunks[id].empty() &&
               chunks[id].size() == static_cast<size_t>(chunks[id].begin()->second.num_chunks);
      },
      10.0))
      << "MAP_DELTA " << id << " incomplete";
  std::vector<map_delta_t> parts;
  for (const auto& [index, chunk] : chunks[id]) parts.push_back(chunk);
  const map::MapDelta delta = map::DecodeDelta(parts);
  auto key = [](const map::Element& e) {
    return VoxelKey{static_cast<int>(std::floor(e.position_W.x() / kVoxelM)),
                    static_cast<int>(std::floor(e.position_W.y() / kVoxelM)),
                    static_cast<int>(std::floor(e.position_W.z() / kVoxelM))};
  };
  for (const auto& e : delta.surfels) run->surfels.insert(key(e));
  for (const auto& e : delta.frontels) run->frontels.insert(key(e));
  bus.Unsubscribe(s1);
  bus.Unsubscribe(s2);
  bus.Unsubscribe(s3);
}

bool WaitReady(Bus& bus, const SystemConfig& system, const std::vector<std::string>& processes) {
  std::map<std::string, int8_t> states;
  auto s = bus.Subscribe<heartbeat_t>(
      system.channels.heartbeat,
      [&](const heartbeat_t& h, const MessageInfo&) { states[h.process] = h.state; });
  const bool ok = bus.SpinUntil(
      [&] {
        for (const auto& p : processes)
          if (states[p] != heartbeat_t::STATE_READY) return false;
        return true;
      },
      30.0);
  bus.Unsubscribe(s);
  return ok;
}

void Stop(std::vector<std::unique_ptr<test::ChildProcess>>& processes) {
  for (auto& p : processes) p->Signal(SIGTERM);
  for (auto& p : processes) EXPECT_EQ(p->Wait(15.0), 0);
  processes.clear();
}

size_t Unmatched(const std::set<VoxelKey>& of, const std::set<VoxelKey>& in) {
  size_t unmatched = 0;
  for (const auto& k : of) {
    bool near = false;
    for (int dx = -1; dx <= 1 && !near; ++dx)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dz = -1; dz <= 1 && !near; ++dz) near = in.count({k[0] + dx, k[1] + dy, k[2] + dz}) > 0;
    unmatched += !near;
  }
  return unmatched;
}

/// The element voxels of the simulator's run (a) and the camera's (b).
void CompareVoxels(const char* what, const std::set<VoxelKey>& a, const std::set<VoxelKey>& b) {
  std::vector<VoxelKey> sym;
  std::set_symmetric_difference(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(sym));
  std::set<VoxelKey> all = a;
  all.insert(b.begin(), b.end());
  const size_t unmatched_b = Unmatched(b, a), unmatched_a = Unmatched(a, b);
  std::printf(
      "%s voxels: simulator %zu, fakenect %zu, in one only %zu (%.2f%%), unmatched within a voxel %zu / "
      "%zu\n",
      what, a.size(), b.size(), sym.size(), 100.0 * sym.size() / all.size(), unmatched_a, unmatched_b);
  EXPECT_LE(static_cast<double>(sym.size()), kMaxSymmetricDifference * all.size()) << what;
  EXPECT_LE(static_cast<double>(unmatched_b), kMaxUnmatchedFraction * b.size()) << what;
  EXPECT_LE(static_cast<double>(unmatched_a), kMaxUnmatchedFraction * a.size()) << what;
}

TEST(CameraFakenect, ReplayedKinectFramesFuseLikeTheSimulatorsOwn) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const Dirs d = WriteConfig();
  const SystemConfig system = SystemConfig::LoadFile(d.config);
  const std::string bin = test::BinaryDir() + "/bin/";
  {
    test::ChildProcess record({bin + "frontel-sim", "record-fakenect", d.recording.string(), "--config",
                               d.config, "--frames", std::to_string(kRecordedFrames), "--rate", "10"});
    ASSERT_EQ(record.Wait(120.0), 0) << "frontel-sim record-fakenect failed";
  }
  Bus bus(system.EffectiveLcmUrl());
  std::vector<std::unique_ptr<test::ChildProcess>> processes;
  auto start = [&](std::vector<std::string> argv) {
    argv[0] = bin + argv[0];
    processes.push_back(std::make_unique<test::ChildProcess>(argv));
  };

  // Run A: the simulator's own camera.
  RunResult a;
  start({"frontel-sim", "--config", d.config});
  start({"frontel-sensor", "--config", d.config});
  start({"frontel-tsdf", "run", "--config", d.config});
  ASSERT_TRUE(WaitReady(bus, system, {"frontel-sim", "frontel-sensor", "frontel-tsdf"}));
  Observe(bus, system, &a);
  Stop(processes);
  ASSERT_FALSE(HasFatalFailure());

  // Run B: joint states from the simulator, depth from fakenect.
  RunResult b;
  start({"frontel-sim", "--config", d.config, "--no-camera"});
  start({"frontel-sensor", "--config", d.config});
  start({"frontel-tsdf", "run", "--config", d.config});
  ASSERT_TRUE(WaitReady(bus, system, {"frontel-sim", "frontel-sensor", "frontel-tsdf"}));
  const std::string fakenect_dir = FRONTEL_FAKENECT_DIR;
  ASSERT_EQ(setenv("LD_LIBRARY_PATH", fakenect_dir.c_str(), 1), 0);
  ASSERT_EQ(setenv("FAKENECT_PATH", d.recording.c_str(), 1), 0);
  start({"frontel-camera", "--config", d.config, "--driver", "freenect"});
  unsetenv("LD_LIBRARY_PATH");
  unsetenv("FAKENECT_PATH");
  auto counters =
      bus.Subscribe<heartbeat_t>(system.channels.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
        if (h.process != "frontel-camera") return;
        for (int i = 0; i < h.num_counters; ++i) b.camera_counters[h.counter_names[i]] = h.counter_values[i];
      });
  Observe(bus, system, &b);
  // The recording starts 1 s before the Kinect's 32-bit counter wraps.
  ASSERT_TRUE(bus.SpinUntil([&] { return b.camera_counters["frames"] > 20; }, 10.0))
      << "frontel-camera published " << b.camera_counters["frames"] << " frames";
  bus.Unsubscribe(counters);
  Stop(processes);
  EXPECT_EQ(b.camera_counters["clock_resets"], 0) << "the counter's wrap restarted the clock estimate";
  EXPECT_EQ(b.camera_counters["device_lost"], 0);

  // The frames: the same geometry, depth within the quantisation.
  ASSERT_TRUE(a.raw && b.raw);
  EXPECT_EQ(b.raw->camera_id, a.raw->camera_id);
  EXPECT_EQ(b.raw->depth_unit_m, a.raw->depth_unit_m);
  EXPECT_NEAR(b.raw->intrinsics.fx, a.raw->intrinsics.fx, 1e-3);
  EXPECT_EQ(b.raw->intrinsics.cx, a.raw->intrinsics.cx);
  const cv::Mat depth_a = DecodeDepth(*a.raw), depth_b = DecodeDepth(*b.raw);
  const KinectDepthConstants k;
  int both = 0, only_one = 0, outside = 0;
  for (int v = 0; v < depth_a.rows; ++v) {
    for (int u = 0; u < depth_a.cols; ++u) {
      const int za = depth_a.at<uint16_t>(v, u), zb = depth_b.at<uint16_t>(v, u);
      if ((za == 0) != (zb == 0)) {
        ++only_one;
        continue;
      }
      if (za == 0) continue;
      ++both;
      // Half the raw step at this depth, plus the two roundings to whole mm.
      const uint16_t raw = KinectMillimetresToRaw(za, k);
      const double step = KinectRawToMillimetres(raw + 1, k) - KinectRawToMillimetres(raw, k);
      outside += std::abs(za - zb) > step / 2 + 1.0;
    }
  }
  EXPECT_GT(both, 100000) << "the camera should see the table";
  EXPECT_LT(only_one, both / 1000) << "pixels with a return in one image only";
  EXPECT_EQ(outside, 0) << "pixels off by more than the quantisation";

  // The fusions: the same surface, and the same frontier.
  ASSERT_GT(a.surfels.size(), 1000u);
  ASSERT_GT(a.frontels.size(), 1000u);
  CompareVoxels("surfel", a.surfels, b.surfels);
  CompareVoxels("frontel", a.frontels, b.frontels);
  fs::remove_all(d.root);
}

}  // namespace
}  // namespace frontel
