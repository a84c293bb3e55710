// frontel-map and frontel-tsdf as processes on udpm:// inside the private
// namespace: the deltas of POI_INIT and OBSERVE reach the map (MAP_STATUS
// lists their ids) and the map holds the observed surfels; frontel-tsdf
// announces its volume grid in TSDF_STATUS, and an OBSERVE re-centred where
// that grid predicts (as the executive does) puts the volume exactly there.

#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <optional>
#include <set>

#include "frontel/bus/bus.h"
#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/request.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/common/volume_grid.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map_status_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/tsdf_status_t.hpp"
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
  std::optional<tsdf_status_t> status;
  bus.Subscribe<tsdf_status_t>(ch.tsdf_status,
                               [&](const tsdf_status_t& s, const MessageInfo&) { status = s; });
  bus.Subscribe<heartbeat_t>(ch.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    if (h.process == "frontel-tsdf" && h.state == heartbeat_t::STATE_READY) tsdf_ready = true;
  });

  frontel::test::ChildProcess map_process(
      {frontel::test::BinaryDir() + "/bin/frontel-map", "--config", config});
  frontel::test::ChildProcess tsdf_process(
      {frontel::test::BinaryDir() + "/bin/frontel-tsdf", "run", "--config", config});
  ASSERT_TRUE(bus.SpinUntil([&] { return tsdf_ready && map_up; }, 20.0))
      << "tsdf " << tsdf_ready << " map " << map_up;
  // The grid of services.frontel-tsdf.volume, centred on initial_center_W (at 1 Hz).
  ASSERT_TRUE(bus.SpinUntil([&] { return status.has_value(); }, 5.0)) << "no TSDF_STATUS";
  EXPECT_EQ(status->resolution, 64);
  EXPECT_EQ(status->voxel_m, 0.01);
  EXPECT_EQ(status->snap_voxels, 8);
  EXPECT_EQ(Eigen::Vector3i(status->origin_k[0], status->origin_k[1], status->origin_k[2]),
            Eigen::Vector3i(-32, -32, 16));
  const VolumeGrid grid{status->resolution, status->voxel_m, status->snap_voxels};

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
  // Where the announced grid centres the volume on the POI: (0, 0, 0.32).
  const Eigen::Vector3d predicted = grid.SnappedCenter(Eigen::Vector3d(0, 0, kPlaneZ));
  observe.recenter = true;
  for (int i = 0; i < 3; ++i) observe.volume_center_W[i] = predicted[i];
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
  // Announced on the move: the volume is where the prediction put it.
  ASSERT_TRUE(bus.SpinUntil(
      [&] {
        return Eigen::Vector3i(status->origin_k[0], status->origin_k[1], status->origin_k[2]) !=
               Eigen::Vector3i(-32, -32, 16);
      },
      5.0));
  EXPECT_EQ(Eigen::Vector3i(status->origin_k[0], status->origin_k[1], status->origin_k[2]),
            grid.OriginFor(predicted));
  EXPECT_EQ(Eigen::Vector3d(status->center_W[0], status->center_W[1], status->center_W[2]), predicted);
  EXPECT_EQ(status->moves, 1);

  tsdf_process.Signal(SIGTERM);
  map_process.Signal(SIGTERM);
  EXPECT_EQ(tsdf_process.Wait(10.0), 0);
  EXPECT_EQ(map_process.Wait(10.0), 0);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace frontel::tsdf
