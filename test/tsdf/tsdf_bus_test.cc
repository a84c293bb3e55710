// frontel-map and frontel-tsdf as processes on udpm:// inside the private
// namespace: the deltas of POI_INIT and OBSERVE reach the map (MAP_STATUS
// lists their ids) and the map holds the observed surfels.

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <set>

#include "frontel/common/bus.h"
#include "frontel/common/depth_image.h"
#include "frontel/common/lcm_conversions.h"
#include "frontel/common/request.h"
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

TEST(TsdfBus, DeltasReachTheMap) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const fs::path dir = fs::temp_directory_path() / ("frontel_tsdf_bus_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir / "snapshots");
  const std::string config = (dir / "system.yaml").string();
  {
    std::ofstream out(config);
    out << "services:\n"
           "  frontel-map:\n"
           "    block_size_m: 0.25\n"
           "    snapshot_dir: \""
        << (dir / "snapshots").string()
        << "\"\n"
           "  frontel-tsdf:\n"
           "    volume: {resolution: 64, voxel_m: 0.01, truncation_m: 0.03, threads: 2}\n"
           "    initial_center_W: [0.0, 0.0, 0.48]\n"
           "    collision: {workspace_min_W: [-0.5, -0.5, 0.0], workspace_max_W: [0.5, 0.5, 1.0]}\n";
  }
  const SystemConfig system = SystemConfig::LoadFile(config);
  const ChannelNames& ch = system.channels;
  Bus bus(system.EffectiveLcmUrl());
  std::set<int64_t> applied;
  int64_t surfels = 0;
  bool tsdf_ready = false, map_up = false;
  bus.Subscribe<map_status_t>(ch.map_status, [&](const map_status_t& s, const MessageInfo&) {
    map_up = true;
    surfels = s.num_surfels;
    applied.insert(s.applied_delta_ids.begin(), s.applied_delta_ids.end());
  });
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    if (h.process == "frontel-tsdf" && h.state == heartbeat_t::STATE_READY) tsdf_ready = true;
  });

  frontel::test::ChildProcess map_process(
      {frontel::test::BinaryDir() + "/bin/frontel-map", "--config", config});
  frontel::test::ChildProcess tsdf_process(
      {frontel::test::BinaryDir() + "/bin/frontel-tsdf", "run", "--config", config});
  ASSERT_TRUE(bus.SpinUntil([&] { return tsdf_ready && map_up; }, 20.0))
      << "tsdf " << tsdf_ready << " map " << map_up;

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
  const int64_t init_delta = init_ack.reply->delta_id;
  EXPECT_TRUE(bus.SpinUntil([&] { return applied.count(init_delta) > 0; }, 10.0))
      << "POI_INIT delta " << init_delta;

  observe_t observe{};
  observe.utime = NowUtime();
  observe.request_id = NewRequestId();
  observe.num_frames = 3;
  int64_t frame_id = 0;
  const auto timer = bus.AddTimer(
      0.1, [&] { bus.Publish(ch.depth_frame, PlaneFrame(++frame_id)); }, 0.2);
  const auto observe_ack = Call<request_ack_t>(bus, ch.observe, observe, ch.tsdf_ack, policy);
  bus.CancelTimer(timer);
  ASSERT_TRUE(observe_ack.reply.has_value());
  ASSERT_EQ(observe_ack.reply->status, request_ack_t::STATUS_OK) << observe_ack.reply->error;
  EXPECT_GE(observe_ack.reply->frames_integrated, 3);
  const int64_t observe_delta = observe_ack.reply->delta_id;
  EXPECT_TRUE(bus.SpinUntil([&] { return applied.count(observe_delta) > 0; }, 10.0))
      << "OBSERVE delta " << observe_delta;
  EXPECT_GT(surfels, 500);

  tsdf_process.Signal(SIGTERM);
  map_process.Signal(SIGTERM);
  EXPECT_EQ(tsdf_process.Wait(10.0), 0);
  EXPECT_EQ(map_process.Wait(10.0), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace frontel::tsdf
