// kill -9 of frontel-tsdf between two OBSERVEs, on udpm:// inside the private
// namespace with frontel-map: the respawned process restores its checkpoint,
// so the unknown-voxel count in the POI is the pre-kill one, a retry of the
// last acked OBSERVE gets its cached ack, and the next OBSERVE completes.
// (The scripted DEPTH_FRAME/OBSERVE sequence stands for the task: a full NBV
// task with a kill takes minutes on the 2-core VM.)

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <set>

#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/request.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "plane_frame.h"
#include "support/test_support.h"

namespace frontel::tsdf {
namespace {

namespace fs = std::filesystem;

TEST(TsdfCheckpointBus, KillMinus9BetweenObservesLosesNothing) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const fs::path dir = fs::temp_directory_path() / ("frontel_tsdf_ckpt_bus_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "map");
  const std::string config = (dir / "system.yaml").string();
  {
    std::ofstream out(config);
    out << "services:\n"
           "  frontel-map:\n"
           "    block_size_m: 0.25\n"
           "    snapshot_dir: \""
        << (dir / "map").string()
        << "\"\n"
           "  frontel-tsdf:\n"
           "    volume: {resolution: 64, voxel_m: 0.01, truncation_m: 0.03, threads: 2}\n"
           "    initial_center_W: [0.0, 0.0, 0.48]\n"
           "    collision: {workspace_min_W: [-0.5, -0.5, 0.0], workspace_max_W: [0.5, 0.5, 1.0]}\n"
           "    checkpoint: {dir: \""
        << (dir / "tsdf").string() << "\", period_s: 1.0}\n";
  }
  const SystemConfig system = SystemConfig::LoadFile(config);
  const ChannelNames& ch = system.channels;
  Bus bus(system.EffectiveLcmUrl());
  std::set<int64_t> applied;
  int ready_pid = 0;
  bus.Subscribe<map_status_t>(ch.map_status, [&](const map_status_t& s, const MessageInfo&) {
    applied.insert(s.applied_delta_ids.begin(), s.applied_delta_ids.end());
  });
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    if (h.process == "frontel-tsdf" && h.state == heartbeat_t::STATE_READY) ready_pid = h.pid;
  });
  const std::vector<std::string> tsdf_argv = {frontel::test::BinaryDir() + "/bin/frontel-tsdf", "run",
                                              "--config", config};
  frontel::test::ChildProcess map_process(
      {frontel::test::BinaryDir() + "/bin/frontel-map", "--config", config});
  auto tsdf = std::make_unique<frontel::test::ChildProcess>(tsdf_argv);
  ASSERT_TRUE(bus.SpinUntil([&] { return ready_pid == tsdf->pid(); }, 20.0));

  RetryPolicy policy;
  policy.timeout_s = 3.0;
  policy.max_attempts = 5;
  poi_init_t init{};
  init.utime = NowUtime();
  init.request_id = NewRequestId();
  poi_t poi{};
  poi.name = "box";
  poi.center_W[2] = kPlaneZ;
  poi.radius_m = 0.1;
  init.pois = {poi};
  init.num_pois = 1;
  const auto init_ack = Call<request_ack_t>(bus, ch.poi_init, init, ch.tsdf_ack, policy);
  ASSERT_TRUE(init_ack.reply.has_value());
  ASSERT_EQ(init_ack.reply->status, request_ack_t::STATUS_OK) << init_ack.reply->error;

  // OBSERVE 1: frames from above the POI.
  int64_t frame_id = 0;
  double camera_x = 0.0;
  const auto timer = bus.AddTimer(
      0.1, [&] { bus.Publish(ch.depth_frame, PlaneFrame(++frame_id, camera_x)); }, 0.2);
  auto observe = [&](int32_t frames) {
    observe_t m{};
    m.utime = NowUtime();
    m.request_id = NewRequestId();
    m.num_frames = frames;
    m.after_utime = NowUtime();
    return m;
  };
  const observe_t first = observe(3);
  const auto first_ack = Call<request_ack_t>(bus, ch.observe, first, ch.tsdf_ack, policy);
  ASSERT_TRUE(first_ack.reply.has_value());
  ASSERT_EQ(first_ack.reply->status, request_ack_t::STATUS_OK) << first_ack.reply->error;
  const int64_t unknown_before_kill = first_ack.reply->unknown_voxels_in_pois;
  EXPECT_LT(unknown_before_kill, init_ack.reply->unknown_voxels_in_pois);
  EXPECT_GT(unknown_before_kill, 0);

  // kill -9, respawn (what the deputy's auto_respawn does).
  camera_x = 0.15;  // frames meanwhile come from elsewhere: nobody fuses them
  tsdf->Signal(SIGKILL);
  EXPECT_EQ(tsdf->Wait(10.0), 128 + SIGKILL);
  tsdf = std::make_unique<frontel::test::ChildProcess>(tsdf_argv);
  ASSERT_TRUE(bus.SpinUntil([&] { return ready_pid == tsdf->pid(); }, 20.0))
      << "no READY from the respawned tsdf";

  // A retry of the acked OBSERVE: its cached ack, nothing re-applied.
  const auto retry = Call<request_ack_t>(bus, ch.observe, first, ch.tsdf_ack, policy);
  ASSERT_TRUE(retry.reply.has_value());
  EXPECT_EQ(retry.reply->delta_id, first_ack.reply->delta_id);
  EXPECT_EQ(retry.reply->unknown_voxels_in_pois, unknown_before_kill);
  // OBSERVE of no frames: the restored volume's count (the bound is 0.1 %).
  const auto recount = Call<request_ack_t>(bus, ch.observe, observe(0), ch.tsdf_ack, policy);
  ASSERT_TRUE(recount.reply.has_value());
  ASSERT_EQ(recount.reply->status, request_ack_t::STATUS_OK) << recount.reply->error;
  EXPECT_NEAR(static_cast<double>(recount.reply->unknown_voxels_in_pois),
              static_cast<double>(unknown_before_kill), 0.001 * static_cast<double>(unknown_before_kill));
  EXPECT_EQ(recount.reply->unknown_voxels_in_pois, unknown_before_kill);

  // The task goes on: the next OBSERVE fuses new frames and completes.
  const auto second = Call<request_ack_t>(bus, ch.observe, observe(3), ch.tsdf_ack, policy);
  bus.CancelTimer(timer);
  ASSERT_TRUE(second.reply.has_value());
  ASSERT_EQ(second.reply->status, request_ack_t::STATUS_OK) << second.reply->error;
  EXPECT_GE(second.reply->frames_integrated, 3);
  EXPECT_LE(second.reply->unknown_voxels_in_pois, unknown_before_kill);
  EXPECT_TRUE(bus.SpinUntil([&] { return applied.count(second.reply->delta_id) > 0; }, 10.0))
      << "OBSERVE delta " << second.reply->delta_id;

  tsdf->Signal(SIGTERM);
  map_process.Signal(SIGTERM);
  EXPECT_EQ(tsdf->Wait(10.0), 0);
  EXPECT_EQ(map_process.Wait(10.0), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace frontel::tsdf
