// A replay reproduces a run (issue 22), on a real bus inside the private
// namespace. A short simulated run (frontel-sim, -sensor, -tsdf, -map, with
// POI_INIT and three OBSERVEs, two of them after arm motions) is recorded
// with lcm-logger (every channel, what `./frontel demo --record all` keeps).
// Its DEPTH_RAW, JOINT_STATE, POI_INIT and OBSERVE are then replayed through
// config/procman/replay.cfg's script "replay" (sensor, tsdf, map, the
// replay check), its DEPTH_FRAME, POI_INIT and OBSERVE through script
// "replay-posed", and the same log is fused offline by `frontel-tsdf fuse
// LOG --source raw`. Both replayed maps equal the live one and the offline
// map equals the replayed one: the map digest (blocks, versions and element checksums) is
// equal, and, to say how far apart they are when it is not, at least 99 % of
// the surfels and of the frontels match within 1 mm and the counts agree
// within 1 %. The default recording (`frontel-bustool record`, what the
// demo keeps) holds only the frames each OBSERVE counts and replays through
// script "replay-posed" to the map its offline fusion gives; a replay of a
// log without frames fails its check.
//
// Why the digest can be equal: every frame is fused (fuse_idle_frames on,
// a queue that never drops at this size), the POI_INIT goes out before the
// simulator starts, each OBSERVE counts frames exposed after it was sent, so
// which frames are fused and after which frame each extraction runs follow
// from the frames alone, not from the bus's timing; and the sensor poses a
// frame from the joint states around its exposure time, whenever they come.

#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <unordered_map>

#include "frontel/arm_status_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/request.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/map_model/map_store.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/robot/robot_model.h"
#include "support/cosine_move.h"
#include "support/test_support.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;

constexpr double kMatchDistanceM = 0.001;  // the 1 mm
constexpr double kMinMatchedFraction = 0.99;
constexpr double kMaxCountDifference = 0.01;
constexpr int kObserveFrames = 3;

/// The repository's system.yaml with the small scene, a small 10 Hz camera,
/// a 128^3 volume that fuses every frame and keeps up, absolute paths.
std::string WriteConfig(const std::string& dir) {
  const std::string src = test::SourceDir();
  YAML::Node root = YAML::LoadFile(src + "/config/system.yaml");
  root["robot"]["urdf"] = src + "/config/robots/comau_smart_six.urdf";
  YAML::Node sim = root["services"]["frontel-sim"];
  sim["scene"] = src + "/config/scenes/test_small.yaml";
  sim["camera"]["width"] = 320;
  sim["camera"]["height"] = 240;
  sim["camera"]["fx"] = 264.0;
  sim["camera"]["fy"] = 264.0;
  sim["camera"]["cx"] = 159.5;
  sim["camera"]["cy"] = 119.5;
  sim["camera"]["rate_hz"] = 10.0;
  sim["camera"]["renderer"]["shader_dir"] = src + "/shaders";
  YAML::Node tsdf = root["services"]["frontel-tsdf"];
  tsdf["volume"]["resolution"] = 128;
  tsdf["volume"]["voxel_m"] = 0.0117;
  tsdf["max_pending_frames"] = 64;
  tsdf["fuse_idle_frames"] = true;
  std::ofstream(dir + "/system.yaml") << root;
  return dir + "/system.yaml";
}

joint_trajectory_t Move(const robot::RobotModel& robot, const Eigen::VectorXd& from, const Eigen::VectorXd& to,
                        int64_t id) {
  // Cosine profile, peak speed 0.5 rad/s: under the sensor's 1 rad/s, so frames are posed while moving.
  const double duration = std::max(1.0, (to - from).cwiseAbs().maxCoeff() * M_PI / 2 / 0.5);
  return test::CosineMove(robot, from, to, duration, id);
}

map::MapStore NewestSnapshot(const std::string& dir) {
  auto loaded = map::SnapshotDirectory(dir, 3).LoadNewest();
  if (!loaded.store) {
    ADD_FAILURE() << "no readable map snapshot in " << dir;
    return map::MapStore(0.25);
  }
  return std::move(*loaded.store);
}

struct Match {
  size_t a = 0, b = 0;          // counts
  size_t a_in_b = 0, b_in_a = 0;  // elements with one of the other within kMatchDistanceM
};

/// Elements of `a` that have one of `b` within kMatchDistanceM, both ways.
Match MatchElements(const std::vector<map::Element>& a, const std::vector<map::Element>& b) {
  const auto cell = [](const Eigen::Vector3f& p) {
    return Eigen::Vector3i((p / static_cast<float>(kMatchDistanceM)).array().floor().cast<int>());
  };
  const auto key = [](const Eigen::Vector3i& c) {
    return (static_cast<int64_t>(c.x()) * 73856093) ^ (static_cast<int64_t>(c.y()) * 19349663) ^
           (static_cast<int64_t>(c.z()) * 83492791);
  };
  const auto matched = [&](const std::vector<map::Element>& from, const std::vector<map::Element>& to) {
    std::unordered_multimap<int64_t, Eigen::Vector3f> grid;
    for (const auto& e : to) grid.emplace(key(cell(e.position_W)), e.position_W);
    size_t n = 0;
    for (const auto& e : from) {
      const Eigen::Vector3i c = cell(e.position_W);
      bool found = false;
      for (int dx = -1; dx <= 1 && !found; ++dx)
        for (int dy = -1; dy <= 1 && !found; ++dy)
          for (int dz = -1; dz <= 1 && !found; ++dz) {
            const auto range = grid.equal_range(key(c + Eigen::Vector3i(dx, dy, dz)));
            for (auto it = range.first; it != range.second && !found; ++it)
              found = (it->second - e.position_W).norm() <= kMatchDistanceM;
          }
      n += found ? 1 : 0;
    }
    return n;
  };
  return {a.size(), b.size(), matched(a, b), matched(b, a)};
}

std::pair<std::vector<map::Element>, std::vector<map::Element>> Elements(const map::MapStore& store) {
  std::vector<map::Element> surfels, frontels;
  for (const auto& [key, block] : store.blocks()) {
    surfels.insert(surfels.end(), block.surfels.begin(), block.surfels.end());
    frontels.insert(frontels.end(), block.frontels.begin(), block.frontels.end());
  }
  return {surfels, frontels};
}

/// The equality: digest equal (reported), and within 1 mm for >= 99 % with counts within 1 %.
void ExpectSameMap(const map::MapStore& expected, const map::MapStore& actual, const std::string& what) {
  const uint64_t expected_digest = map::DigestHash(expected.blocks());
  const uint64_t actual_digest = map::DigestHash(actual.blocks());
  const auto [es, ef] = Elements(expected);
  const auto [as, af] = Elements(actual);
  EXPECT_GT(es.size(), 1000u) << what << ": the expected map should hold the scene";
  const std::pair<const char*, Match> parts[] = {{"surfels", MatchElements(es, as)},
                                                 {"frontels", MatchElements(ef, af)}};
  for (const auto& [name, m] : parts) {
    std::printf("%s: %s %zu vs %zu, %.4f of the first within 1 mm of the second, %.4f the other way\n",
                what.c_str(), name, m.a, m.b, m.a ? double(m.a_in_b) / m.a : 1.0,
                m.b ? double(m.b_in_a) / m.b : 1.0);
    ASSERT_GT(m.a, 0u) << what << ": no " << name;
    EXPECT_GE(double(m.a_in_b) / m.a, kMinMatchedFraction) << what << ": " << name;
    EXPECT_GE(double(m.b_in_a) / std::max<size_t>(m.b, 1), kMinMatchedFraction) << what << ": " << name;
    EXPECT_LE(std::abs(double(m.a) - double(m.b)) / m.a, kMaxCountDifference) << what << ": " << name;
  }
  std::printf("%s: map version %lld vs %lld, digest %016llx vs %016llx (%s)\n", what.c_str(),
              static_cast<long long>(expected.version()), static_cast<long long>(actual.version()),
              static_cast<unsigned long long>(expected_digest), static_cast<unsigned long long>(actual_digest),
              expected_digest == actual_digest ? "equal" : "different");
  EXPECT_EQ(expected.version(), actual.version()) << what;
  EXPECT_EQ(expected_digest, actual_digest) << what << ": the same frames should give the same map";
}

std::optional<int64_t> Counter(const heartbeat_t& beat, const std::string& name) {
  for (size_t i = 0; i < beat.counter_names.size(); ++i)
    if (beat.counter_names[i] == name) return beat.counter_values[i];
  return std::nullopt;
}

TEST(Replay, ReplayedAndOfflineMapsEqualTheLiveOne) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string dir = testing::TempDir() + "/replay_bus_test";
  fs::remove_all(dir);
  for (const char* sub : {"live/map", "live/tsdf", "replay", "offline"}) fs::create_directories(dir + "/" + sub);
  const std::string config = WriteConfig(dir);
  const std::string log = dir + "/live/run.lcmlog";
  const SystemConfig system = SystemConfig::LoadFile(config);
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot =
      robot::RobotModel::FromUrdfFile(robot_params.urdf, robot_params.base_link, robot_params.flange_link);
  const ChannelNames& ch = system.channels;
  const std::string url = system.EffectiveLcmUrl();
  const std::string bin = test::BinaryDir() + "/bin/";
  Bus bus(url);

  std::map<std::string, heartbeat_t> beats;
  std::optional<joint_state_t> joints;
  std::map<int64_t, arm_status_t> arm;
  std::set<int64_t> applied;
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& m, const MessageInfo&) { beats[m.process] = m; });
  bus.Subscribe<joint_state_t>(ch.joint_state, [&](const joint_state_t& m, const MessageInfo&) { joints = m; });
  bus.Subscribe<arm_status_t>(ch.arm_status,
                              [&](const arm_status_t& m, const MessageInfo&) { arm[m.trajectory_id] = m; });
  bus.Subscribe<map_status_t>(ch.map_status, [&](const map_status_t& m, const MessageInfo&) {
    applied.insert(m.applied_delta_ids.begin(), m.applied_delta_ids.end());
  });
  const auto ready = [&](const char* process) {
    return beats.count(process) && beats[process].state == heartbeat_t::STATE_READY;
  };

  // --- the live run, recorded
  auto map = std::make_unique<test::ChildProcess>(std::vector<std::string>{
      bin + "frontel-map", "--config", config, "--snapshot-dir", dir + "/live/map"});
  auto tsdf = std::make_unique<test::ChildProcess>(std::vector<std::string>{
      bin + "frontel-tsdf", "run", "--config", config, "--checkpoint-dir", dir + "/live/tsdf"});
  auto sensor =
      std::make_unique<test::ChildProcess>(std::vector<std::string>{bin + "frontel-sensor", "--config", config});
  auto logger = std::make_unique<test::ChildProcess>(
      std::vector<std::string>{"lcm-logger", "--quiet", "--force", "--lcm-url=" + url, log});
  // What the demo records by default: the frames each OBSERVE counts, no other depth images.
  const std::string observes_log = dir + "/live/observes.lcmlog";
  auto recorder = std::make_unique<test::ChildProcess>(
      std::vector<std::string>{bin + "frontel-bustool", "record", observes_log, "--config", config});
  ASSERT_TRUE(bus.SpinUntil([&] { return ready("frontel-map") && ready("frontel-tsdf") && ready("frontel-sensor"); },
                            30.0))
      << "map, tsdf and sensor did not come up";
  bus.SpinFor(1.0);  // lcm-logger has subscribed

  RetryPolicy policy;
  policy.timeout_s = 15.0;
  policy.max_attempts = 2;
  poi_init_t init{};
  init.utime = NowUtime();
  init.request_id = NewRequestId();
  poi_t poi{};
  poi.name = "objects";  // config/scenes/test_small.yaml's POI
  poi.center_W[0] = 0.85;
  poi.center_W[2] = 0.80;
  poi.radius_m = 0.2;
  init.pois = {poi};
  init.num_pois = 1;
  const auto init_ack = Call<request_ack_t>(bus, ch.poi_init, init, ch.tsdf_ack, policy);
  ASSERT_TRUE(init_ack.reply.has_value());
  ASSERT_EQ(init_ack.reply->status, request_ack_t::STATUS_OK) << init_ack.reply->error;

  // The simulator after the POI_INIT: no frame races it.
  auto sim = std::make_unique<test::ChildProcess>(std::vector<std::string>{bin + "frontel-sim", "--config", config});
  ASSERT_TRUE(bus.SpinUntil([&] { return ready("frontel-sim") && joints.has_value(); }, 30.0))
      << "frontel-sim did not come up";
  Eigen::VectorXd q(6);
  for (int i = 0; i < 6; ++i) q[i] = joints->position[i];
  // Where the camera looks at the table (task_small.yaml's initial scan).
  const std::vector<std::vector<double>> goals = {{0.4, -0.6, -0.6, 0.0, 1.9, 0.0}, {-0.4, -0.6, -0.6, 0.0, 1.9, 0.0}};
  int64_t last_delta = 0;
  for (size_t view = 0; view <= goals.size(); ++view) {
    if (view > 0) {
      const Eigen::VectorXd goal = Eigen::Map<const Eigen::VectorXd>(goals[view - 1].data(), 6);
      const int64_t id = 100 + static_cast<int64_t>(view);
      bus.Publish(ch.arm_trajectory, Move(robot, q, goal, id));
      ASSERT_TRUE(bus.SpinUntil(
          [&] { return arm.count(id) && arm[id].state == arm_status_t::STATE_DONE; }, 30.0))
          << "trajectory " << id << " did not finish";
      q = goal;
    }
    observe_t observe{};
    observe.utime = NowUtime();
    observe.request_id = NewRequestId();
    observe.num_frames = kObserveFrames;
    observe.after_utime = NowUtime();
    const auto ack = Call<request_ack_t>(bus, ch.observe, observe, ch.tsdf_ack, policy);
    ASSERT_TRUE(ack.reply.has_value()) << "OBSERVE " << view;
    ASSERT_EQ(ack.reply->status, request_ack_t::STATUS_OK) << ack.reply->error;
    EXPECT_EQ(ack.reply->frames_integrated, kObserveFrames);
    last_delta = ack.reply->delta_id;
  }
  ASSERT_TRUE(bus.SpinUntil([&] { return applied.count(last_delta) > 0; }, 10.0)) << "the last delta";
  sim->Signal(SIGTERM);
  EXPECT_EQ(sim->Wait(10.0), 0);
  const int64_t stopped = NowUtime();
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return beats["frontel-tsdf"].utime > stopped + 1500000 &&
               Counter(beats["frontel-tsdf"], "frames_pending").value_or(1) == 0;
      },
      10.0));
  const heartbeat_t live_tsdf = beats["frontel-tsdf"];
  EXPECT_EQ(Counter(live_tsdf, "frames_dropped_stale"), 0) << "the live tsdf fell behind";
  const int64_t live_fused = Counter(live_tsdf, "frames_fused").value_or(-1);
  std::printf("live: %lld frames fused, sensor published %lld\n", static_cast<long long>(live_fused),
              static_cast<long long>(Counter(beats["frontel-sensor"], "frames_published").value_or(-1)));
  for (auto* p : {logger.get(), recorder.get(), sensor.get(), tsdf.get(), map.get()})
    p->Signal(p == logger.get() ? SIGINT : SIGTERM);
  for (auto* p : {logger.get(), recorder.get(), sensor.get(), tsdf.get(), map.get()}) EXPECT_EQ(p->Wait(20.0), 0);
  const map::MapStore live = NewestSnapshot(dir + "/live/map");

  // --- the replay, through config/procman/replay.cfg as a user runs it
  setenv("FRONTEL_CONFIG", config.c_str(), 1);
  setenv("FRONTEL_LCM_URL", url.c_str(), 1);
  setenv("FRONTEL_LOG", log.c_str(), 1);
  setenv("FRONTEL_REPLAY_DIR", (dir + "/replay").c_str(), 1);
  setenv("FRONTEL_REPLAY_SPEED", "1", 1);
  test::ChildProcess sheriff({bin + "frontel-sheriff", test::SourceDir() + "/config/procman/replay.cfg", "--lone",
                              "--script", "replay", "--exit-when-done", "--script-timeout", "200", "--no-table",
                              "--output", "check"});
  EXPECT_EQ(sheriff.Wait(220.0), 0) << "the replay script failed (its check above says why)";
  const map::MapStore replayed = NewestSnapshot(dir + "/replay/map");
  ExpectSameMap(live, replayed, "live vs replay");

  // --- the live run's posed frames (DEPTH_FRAME) straight to the tsdf: script "replay-posed"
  setenv("FRONTEL_REPLAY_DIR", (dir + "/replay_posed").c_str(), 1);
  test::ChildProcess posed_sheriff({bin + "frontel-sheriff", test::SourceDir() + "/config/procman/replay.cfg",
                                    "--lone", "--script", "replay-posed", "--exit-when-done", "--script-timeout",
                                    "200", "--no-table", "--output", "check-posed"});
  EXPECT_EQ(posed_sheriff.Wait(220.0), 0) << "the replay-posed script failed (its check above says why)";
  ExpectSameMap(live, NewestSnapshot(dir + "/replay_posed/map"), "live vs replay-posed");

  // --- the same log fused offline
  const std::string offline = dir + "/offline";
  const std::string command = bin + "frontel-tsdf fuse " + log + " --source raw --config " + config + " --out " +
                              offline + " --snapshot " + offline + "/map.fmap";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const map::MapStore fused = map::ReadSnapshot(offline + "/map.fmap");
  ExpectSameMap(replayed, fused, "replay vs offline");

  // --- the default recording: the frames each OBSERVE counted and MAP_DELTA, no DEPTH_RAW, no sync traffic
  {
    std::map<std::string, int64_t> counts;
    lcm::LogFile in(observes_log, "r");
    ASSERT_TRUE(in.good()) << observes_log;
    for (const lcm::LogEvent* e = in.readNextEvent(); e != nullptr; e = in.readNextEvent()) ++counts[e->channel];
    const int64_t observes = static_cast<int64_t>(goals.size()) + 1;
    EXPECT_EQ(counts[ch.depth_frame], observes * kObserveFrames);
    EXPECT_EQ(counts[ch.observe], observes);
    EXPECT_EQ(counts[ch.poi_init], 1);
    EXPECT_GT(counts[ch.joint_state], 100);
    // MAP_DELTA stays (every replica state can be rebuilt from it); the replicas' sync does not.
    EXPECT_GT(counts[ch.map_delta], 0);
    for (const std::string& out : {ch.depth_raw, ch.map_sync_reply, ch.map_digest}) EXPECT_EQ(counts[out], 0) << out;
    std::printf("default recording: %lld DEPTH_FRAMEs of %lld OBSERVEs, %lld bytes (every channel: %lld bytes)\n",
                static_cast<long long>(counts[ch.depth_frame]), static_cast<long long>(observes),
                static_cast<long long>(fs::file_size(observes_log)), static_cast<long long>(fs::file_size(log)));
  }
  // ... replays through script replay-posed and passes its check.
  setenv("FRONTEL_LOG", observes_log.c_str(), 1);
  setenv("FRONTEL_REPLAY_DIR", (dir + "/replay_observes").c_str(), 1);
  test::ChildProcess observes_sheriff({bin + "frontel-sheriff", test::SourceDir() + "/config/procman/replay.cfg",
                                       "--lone", "--script", "replay-posed", "--exit-when-done", "--script-timeout",
                                       "200", "--no-table", "--output", "check-posed"});
  EXPECT_EQ(observes_sheriff.Wait(220.0), 0) << "the default recording's replay failed its check";
  const std::string offline_observes = dir + "/offline_observes";
  const std::string fuse_observes = bin + "frontel-tsdf fuse " + observes_log + " --config " + config + " --out " +
                                    offline_observes + " --snapshot " + offline_observes + "/map.fmap";
  ASSERT_EQ(std::system(fuse_observes.c_str()), 0) << fuse_observes;
  ExpectSameMap(NewestSnapshot(dir + "/replay_observes/map"), map::ReadSnapshot(offline_observes + "/map.fmap"),
                "default recording: replay-posed vs offline");

  // --- a replay that produces nothing fails: the run's joint states without its frames
  const std::string joints_only = dir + "/joints_only.lcmlog";
  {
    lcm::LogFile in(log, "r"), out(joints_only, "w");
    ASSERT_TRUE(in.good() && out.good());
    for (const lcm::LogEvent* e = in.readNextEvent(); e != nullptr; e = in.readNextEvent()) {
      if (e->channel != ch.joint_state) continue;
      lcm::LogEvent copy = *e;
      ASSERT_EQ(out.writeEvent(&copy), 0);
    }
  }
  setenv("FRONTEL_LOG", joints_only.c_str(), 1);
  setenv("FRONTEL_REPLAY_DIR", (dir + "/replay_empty").c_str(), 1);
  setenv("FRONTEL_REPLAY_SPEED", "4", 1);
  test::ChildProcess empty({bin + "frontel-sheriff", test::SourceDir() + "/config/procman/replay.cfg", "--lone",
                            "--script", "replay", "--exit-when-done", "--script-timeout", "200", "--no-table",
                            "--output", "check"});
  EXPECT_EQ(empty.Wait(220.0), 1) << "a replay with no frames must fail";
  if (!HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace frontel
