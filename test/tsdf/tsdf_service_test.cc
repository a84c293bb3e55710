// TsdfService on memq://: POI_INIT, DEPTH_FRAME + OBSERVE, idempotent
// requests, bad frames, stale-frame dropping, RCP scoring and the volume
// announced in TSDF_STATUS, with a 64³ volume and a synthetic plane.

#include "frontel/bus/map_codec.h"
#include "frontel/tsdf/map_delta.h"
#include "services/tsdf/service/tsdf_service.h"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <unistd.h>

#include <array>
#include <climits>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/time.h"
#include "frontel/common/volume_grid.h"
#include "frontel/map_model/map_store.h"

namespace frontel::tsdf {
namespace {

constexpr double kPlaneZ = 0.3;
constexpr double kCameraZ = 0.8;

TsdfParams SmallParams() {
  TsdfParams p;
  p.volume.resolution = 64;
  p.volume.voxel_m = 0.01;
  p.volume.truncation_m = 0.03;
  p.volume.threads = 2;
  p.initial_center_W = Eigen::Vector3d(0, 0, kCameraZ - 0.32);  // E/2 ahead of the camera: no shift
  p.max_pending_frames = 2;
  p.observe_timeout_s = 5.0;
  p.collision.workspace_min_W = Eigen::Vector3d(-0.5, -0.5, 0.0);
  p.collision.workspace_max_W = Eigen::Vector3d(0.5, 0.5, 1.0);
  return p;
}

PinholeCamera SmallCamera(int w = 80, int h = 60) {
  PinholeCamera c;
  c.width = w;
  c.height = h;
  c.fx = c.fy = 0.75 * w;
  c.cx = (w - 1) / 2.0;
  c.cy = (h - 1) / 2.0;
  c.min_range_m = 0.1;
  c.max_range_m = 3.0;
  return c;
}

// Camera at (0, 0, kCameraZ) looking straight down (z_C = -z_W).
Isometry3 DownPose() { return MakePose(Eigen::Vector3d(0, 0, kCameraZ), Eigen::Vector4d(0, 1, 0, 0)); }

depth_frame_t PlaneFrame(int64_t id, double camera_x = 0.0) {
  const PinholeCamera camera = SmallCamera();
  cv::Mat depth(camera.height, camera.width, CV_16UC1,
                cv::Scalar(static_cast<int>(std::lround((kCameraZ - kPlaneZ) * 1000))));
  depth_frame_t f{};
  f.image = EncodeDepth(depth, camera, depth_image_t::ENCODING_RAW_U16, 0.001f);
  f.utime = f.image.utime = f.image.sensor_utime = NowUtime();
  f.image.camera_id = "test";
  f.image.sequence = id;
  f.frame_id = id;
  Isometry3 X_WC = DownPose();
  X_WC.translation().x() = camera_x;
  f.X_WC = PoseToLcm(X_WC);
  f.pose_source = depth_frame_t::POSE_SOURCE_GROUND_TRUTH;
  f.arm_at_rest = true;
  return f;
}

// Handles what waits on the bus and pumps `service` until done().
bool SpinAndPump(Bus& bus, TsdfService& service, const std::function<bool()>& done, double timeout_s = 10.0) {
  const double end = MonotonicSeconds() + timeout_s;
  while (MonotonicSeconds() < end) {
    while (bus.SpinOnce(0.0)) {
    }
    service.Pump();
    while (bus.SpinOnce(0.0)) {  // what the pump published
    }
    if (done()) return true;
  }
  return false;
}

class TsdfServiceTest : public ::testing::Test {
 protected:
  explicit TsdfServiceTest(const TsdfParams& params = SmallParams())
      : bus_("memq://"),
        heartbeat_(bus_, channels_.heartbeat, "frontel-tsdf", 1.0),
        service_(bus_, channels_, params, heartbeat_) {
    bus_.Subscribe<request_ack_t>(channels_.tsdf_ack,
                                  [this](const request_ack_t& m, const MessageInfo&) { acks_.push_back(m); });
    bus_.Subscribe<map_delta_t>(channels_.map_delta, [this](const map_delta_t& m, const MessageInfo&) {
      deltas_[m.delta_id].push_back(m);
    });
    bus_.Subscribe<collision_map_t>(
        channels_.collision_map,
        [this](const collision_map_t& m, const MessageInfo&) { collision_.push_back(m); });
    bus_.Subscribe<score_result_t>(
        channels_.score_result,
        [this](const score_result_t& m, const MessageInfo&) { scores_.push_back(m); });
  }

  bool SpinUntil(const std::function<bool()>& done, double timeout_s = 10.0) {
    return SpinAndPump(bus_, service_, done, timeout_s);
  }
  void Settle() {
    SpinUntil([this] { return service_.pending_frames() == 0; }, 10.0);
  }

  /// OBSERVE `request_id` of 3 frames, plane frames first_frame, +1, +2, each
  /// fused before the next: the delta id of its ack, or -1 with no ack.
  int64_t ObservePlaneFrames(int64_t request_id, int64_t first_frame) {
    bus_.Publish(channels_.observe, Observe(request_id, 3));
    for (int i = 0; i < 3; ++i) {
      bus_.Publish(channels_.depth_frame, PlaneFrame(first_frame + i));
      Settle();
    }
    if (!SpinUntil([&] { return AckFor(request_id) != nullptr; })) return -1;
    return AckFor(request_id)->delta_id;
  }

  map::MapDelta DeltaOf(int64_t id) {
    // Re-sends repeat the chunks: keep one of each index.
    std::map<int32_t, map_delta_t> unique;
    for (const auto& c : deltas_[id]) unique.emplace(c.chunk_index, c);
    std::vector<map_delta_t> chunks;
    for (auto& [i, c] : unique) chunks.push_back(c);
    return map::DecodeDelta(chunks);
  }

  const request_ack_t* AckFor(int64_t request_id) const {
    for (auto it = acks_.rbegin(); it != acks_.rend(); ++it) {
      if (it->request_id == request_id) return &*it;
    }
    return nullptr;
  }

  int64_t Counter(const std::string& name) const {
    const heartbeat_t hb = heartbeat_.Make();
    for (int i = 0; i < hb.num_counters; ++i) {
      if (hb.counter_names[i] == name) return hb.counter_values[i];
    }
    ADD_FAILURE() << "no counter " << name;
    return -1;
  }

  poi_init_t PoiInit(int64_t id) {
    poi_init_t m{};
    m.utime = NowUtime();
    m.request_id = id;
    poi_t poi{};
    poi.name = "box";
    poi.center_W[0] = 0;
    poi.center_W[1] = 0;
    poi.center_W[2] = kPlaneZ;
    poi.radius_m = 0.1;
    m.pois.push_back(poi);
    m.num_pois = 1;
    return m;
  }

  observe_t Observe(int64_t id, int frames) {
    observe_t m{};
    m.utime = NowUtime();
    m.request_id = id;
    m.num_frames = frames;
    m.after_utime = 0;
    return m;
  }

  ChannelNames channels_;
  Bus bus_;
  Heartbeat heartbeat_;
  TsdfService service_;
  std::vector<request_ack_t> acks_;
  std::map<int64_t, std::vector<map_delta_t>> deltas_;
  std::vector<collision_map_t> collision_;
  std::vector<score_result_t> scores_;
};

// The deltas as regions and all their elements (delta_changes_only off):
// what the map server and frontel-tsdf fuse still accept.
class TsdfServiceRegionDeltas : public TsdfServiceTest {
 protected:
  TsdfServiceRegionDeltas() : TsdfServiceTest(Regions()) {}
  static TsdfParams Regions() {
    TsdfParams p = SmallParams();
    p.delta_changes_only = false;
    return p;
  }
};

TEST_F(TsdfServiceRegionDeltas, PoiInitAcksWithItsDelta) {
  bus_.Publish(channels_.poi_init, PoiInit(11));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(11) != nullptr; }));
  const request_ack_t ack = *AckFor(11);
  EXPECT_EQ(ack.status, request_ack_t::STATUS_OK) << ack.error;
  EXPECT_EQ(ack.request_type, request_ack_t::REQUEST_POI_INIT);
  EXPECT_NE(ack.delta_id, 0);
  EXPECT_GT(ack.unknown_voxels_in_pois, 0);
  ASSERT_TRUE(deltas_.count(ack.delta_id));
  const map::MapDelta delta = DeltaOf(ack.delta_id);
  ASSERT_EQ(delta.clear_regions.size(), 1u);
  EXPECT_EQ(delta.clear_regions[0].shape, map::ClearRegion::Shape::kSphere);
  EXPECT_NEAR(delta.clear_regions[0].radius_m, 0.1, 1e-9);
  for (const auto& chunk : deltas_[ack.delta_id]) {
    EXPECT_FLOAT_EQ(chunk.block_size_m, 0.25f);
    EXPECT_LT(chunk.getEncodedSize(), 1000000);
  }

  // The same request again: the cached ack, no second clearing.
  const size_t deltas_before = deltas_.size();
  bus_.Publish(channels_.poi_init, PoiInit(11));
  ASSERT_TRUE(SpinUntil([&] { return acks_.size() == 2; }));
  EXPECT_EQ(acks_[1].delta_id, ack.delta_id);
  EXPECT_EQ(deltas_.size(), deltas_before);

  // A POI with a negative radius is rejected with a reason.
  poi_init_t bad = PoiInit(12);
  bad.pois[0].radius_m = -1;
  bus_.Publish(channels_.poi_init, bad);
  ASSERT_TRUE(SpinUntil([&] { return AckFor(12) != nullptr; }));
  EXPECT_EQ(AckFor(12)->status, request_ack_t::STATUS_REJECTED);
  EXPECT_NE(AckFor(12)->error.find("radius"), std::string::npos);
}

class TsdfServiceResendTest : public TsdfServiceTest {
 protected:
  TsdfServiceResendTest() : TsdfServiceTest(FastResends()) {}
  static TsdfParams FastResends() {
    TsdfParams p = SmallParams();
    p.delta_resend_period_s = 0.02;  // the default delta_max_resends: until confirmed
    return p;
  }
};

// A delta no MAP_STATUS lists (the map server down, or every send of it
// short of a chunk on a lossy bus) is sent again and again, not given up
// after a few sends (that lost deltas in the chaos run); once listed, no more.
TEST_F(TsdfServiceResendTest, ADeltaIsResentUntilMapStatusListsIt) {
  bus_.Publish(channels_.poi_init, PoiInit(21));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(21) != nullptr; }));
  const int64_t id = AckFor(21)->delta_id;
  auto sends = [&] {
    size_t n = 0;
    for (const auto& c : deltas_[id]) n += c.chunk_index == 0;
    return n;
  };
  constexpr size_t kSends = 20;  // well past any small give-up count
  EXPECT_TRUE(SpinUntil([&] { return sends() >= kSends; }, 10.0)) << "sent " << sends() << " times, then given up";
  EXPECT_EQ(Counter("deltas_abandoned"), 0);
  EXPECT_EQ(Counter("deltas_unconfirmed"), 1);

  map_status_t status{};
  status.utime = NowUtime();
  status.server_id = "map";
  status.map_version = 1;
  status.applied_delta_ids = {id};
  status.applied_versions = {1};
  status.num_applied = 1;
  bus_.Publish(channels_.map_status, status);
  ASSERT_TRUE(SpinUntil([&] { return Counter("deltas_confirmed") == 1; }));
  const size_t confirmed_at = sends();
  SpinUntil([] { return false; }, 0.2);  // ten resend periods
  EXPECT_EQ(sends(), confirmed_at) << "re-sent after MAP_STATUS listed it";
  EXPECT_EQ(Counter("deltas_unconfirmed"), 0);
  EXPECT_EQ(Counter("deltas_abandoned"), 0);
}

TEST_F(TsdfServiceRegionDeltas, ObserveIntegratesExtractsAndPublishesCollisionMap) {
  bus_.Publish(channels_.poi_init, PoiInit(1));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(1) != nullptr; }));
  const int64_t unknown_before = AckFor(1)->unknown_voxels_in_pois;

  bus_.Publish(channels_.observe, Observe(2, 3));
  for (int i = 0; i < 3; ++i) {
    bus_.Publish(channels_.depth_frame, PlaneFrame(i + 1));
    Settle();
    if (i < 2) {
      EXPECT_EQ(AckFor(2), nullptr) << "acked before its frames";
    }
  }
  ASSERT_TRUE(SpinUntil([&] { return AckFor(2) != nullptr; }));
  const request_ack_t ack = *AckFor(2);
  EXPECT_EQ(ack.status, request_ack_t::STATUS_OK) << ack.error;
  EXPECT_EQ(ack.request_type, request_ack_t::REQUEST_OBSERVE);
  EXPECT_EQ(ack.frames_integrated, 3);
  EXPECT_LT(ack.unknown_voxels_in_pois, unknown_before);
  EXPECT_GT(ack.unknown_voxels_in_pois, 0);  // below the plane stays unknown
  ASSERT_TRUE(deltas_.count(ack.delta_id));
  const map::MapDelta delta = DeltaOf(ack.delta_id);
  ASSERT_EQ(delta.clear_regions.size(), 1u);
  EXPECT_EQ(delta.clear_regions[0].shape, map::ClearRegion::Shape::kBox);
  // The plane seen by 80x60 pixels at 0.5 m: about 0.53 x 0.4 m of surfels at 1 cm.
  EXPECT_GT(delta.surfels.size(), 500u);
  EXPECT_GT(delta.frontels.size(), 0u);
  for (const auto& s : delta.surfels) EXPECT_NEAR(s.position_W.z(), kPlaneZ, 0.03);

  ASSERT_EQ(collision_.size(), 1u);
  EXPECT_EQ(collision_[0].observe_request_id, 2);
  EXPECT_DOUBLE_EQ(collision_[0].resolution_m, 0.05);
  std::istringstream in(std::string(collision_[0].data.begin(), collision_[0].data.end()));
  octomap::OcTree tree(0.1);
  ASSERT_TRUE(tree.readBinary(in));
  EXPECT_DOUBLE_EQ(tree.getResolution(), 0.05);
  EXPECT_GT(tree.getNumLeafNodes(), 0u);
  EXPECT_EQ(service_.frames_fused(), 3);

  // Repeated OBSERVE id: the same ack, nothing integrated or extracted again.
  const size_t deltas_before = deltas_.size();
  bus_.Publish(channels_.observe, Observe(2, 3));
  bus_.Publish(channels_.depth_frame, PlaneFrame(10));
  Settle();
  ASSERT_TRUE(SpinUntil([&] { return acks_.size() == 3; }));
  EXPECT_EQ(acks_.back().request_id, 2);
  EXPECT_EQ(acks_.back().delta_id, ack.delta_id);
  EXPECT_EQ(acks_.back().frames_integrated, 3);
  EXPECT_EQ(acks_.back().unknown_voxels_in_pois, ack.unknown_voxels_in_pois);
  EXPECT_EQ(deltas_.size(), deltas_before);
  // The latest OBSERVE's collision map again (for an executive that lost it), the same bytes.
  ASSERT_EQ(collision_.size(), 2u);
  EXPECT_EQ(collision_[1].data, collision_[0].data);
  EXPECT_EQ(Counter("acks_repeated"), 1);

  // OBSERVE of 0 frames extracts at once.
  bus_.Publish(channels_.observe, Observe(3, 0));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(3) != nullptr; }));
  EXPECT_EQ(AckFor(3)->frames_integrated, 0);
  EXPECT_NE(AckFor(3)->delta_id, ack.delta_id);
}

// fuse_idle_frames false: frames at rest are fused only while an OBSERVE
// waits for them; frames in motion always.
class TsdfServiceIdleTest : public TsdfServiceTest {
 public:
  static TsdfParams IdleSkipping() {
    TsdfParams p = SmallParams();
    p.fuse_idle_frames = false;
    return p;
  }

 protected:
  TsdfServiceIdleTest() : TsdfServiceTest(IdleSkipping()) {}
};

// The executive re-sends an OBSERVE every observe.timeout_s until its
// TSDF_ACK comes (a lost request or reply costs one period): repeats that
// arrive while it waits for frames change nothing, and it is answered once.
TEST_F(TsdfServiceTest, RepeatsOfAnObserveInProgressAreAnsweredOnceWithItsFrames) {
  bus_.Publish(channels_.observe, Observe(7, 2));
  for (int repeat = 0; repeat < 5; ++repeat) bus_.Publish(channels_.observe, Observe(7, 2));
  ASSERT_TRUE(SpinUntil([&] { return service_.observing(); }));
  EXPECT_EQ(Counter("observes_pending"), 1) << "a repeat was queued as another OBSERVE";
  bus_.Publish(channels_.depth_frame, PlaneFrame(1));
  Settle();
  bus_.Publish(channels_.observe, Observe(7, 2));  // one more while it still needs a frame
  bus_.Publish(channels_.depth_frame, PlaneFrame(2));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(7) != nullptr; }));
  SpinUntil([] { return false; }, 0.2);  // anything more it would send
  ASSERT_EQ(acks_.size(), 1u);
  EXPECT_EQ(acks_[0].frames_integrated, 2);
  EXPECT_EQ(Counter("acks_sent"), 1);
  EXPECT_EQ(Counter("acks_repeated"), 0);
  EXPECT_FALSE(service_.observing());
  // A repeat after the ack (the ack was lost) gets the same ack from the cache.
  bus_.Publish(channels_.observe, Observe(7, 2));
  ASSERT_TRUE(SpinUntil([&] { return acks_.size() == 2; }));
  EXPECT_EQ(acks_[1].delta_id, acks_[0].delta_id);
  EXPECT_EQ(Counter("acks_repeated"), 1);
  EXPECT_EQ(service_.frames_fused(), 2);
}

// The COLLISION_MAP of an OBSERVE is several datagrams, often lost at 10 %
// loss, and a respawned executive has no earlier map to plan on: it repeats
// the OBSERVE, and the tsdf sends the latest OBSERVE's map again with the
// cached ack (an older OBSERVE's repeat gets only its ack).
TEST_F(TsdfServiceTest, ARepeatOfTheLatestObserveAlsoSendsItsCollisionMapAgain) {
  bus_.Publish(channels_.observe, Observe(3, 1));
  bus_.Publish(channels_.depth_frame, PlaneFrame(1));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(3) != nullptr; }));
  ASSERT_TRUE(SpinUntil([&] { return collision_.size() == 1; }));
  bus_.Publish(channels_.observe, Observe(3, 1));
  ASSERT_TRUE(SpinUntil([&] { return collision_.size() == 2; })) << "the map was not sent again";
  EXPECT_EQ(collision_[1].observe_request_id, 3);
  EXPECT_EQ(collision_[1].data, collision_[0].data);
  EXPECT_EQ(Counter("collision_maps_repeated"), 1);
  // A later OBSERVE's map is the latest: a repeat of OBSERVE 3 is answered with its ack only.
  bus_.Publish(channels_.observe, Observe(4, 1));
  bus_.Publish(channels_.depth_frame, PlaneFrame(2));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(4) != nullptr && collision_.size() == 3; }));
  const size_t acks_before = acks_.size();
  bus_.Publish(channels_.observe, Observe(3, 1));
  ASSERT_TRUE(SpinUntil([&] { return acks_.size() == acks_before + 1; }));
  SpinUntil([] { return false; }, 0.2);
  EXPECT_EQ(collision_.size(), 3u);
}

TEST_F(TsdfServiceIdleTest, FramesAtRestWaitForAnObserve) {
  for (int i = 0; i < 3; ++i) bus_.Publish(channels_.depth_frame, PlaneFrame(i + 1));
  Settle();
  EXPECT_EQ(service_.frames_fused(), 0);
  EXPECT_EQ(service_.frames_idle_skipped(), 3);
  EXPECT_EQ(Counter("frames_idle_skipped"), 3);
  EXPECT_EQ(service_.frames_dropped(), 0) << "skipped, not dropped";

  bus_.Publish(channels_.observe, Observe(5, 2));
  for (int i = 0; i < 2; ++i) {
    bus_.Publish(channels_.depth_frame, PlaneFrame(10 + i));
    Settle();
  }
  ASSERT_TRUE(SpinUntil([&] { return AckFor(5) != nullptr; }));
  EXPECT_EQ(AckFor(5)->status, request_ack_t::STATUS_OK) << AckFor(5)->error;
  EXPECT_EQ(AckFor(5)->frames_integrated, 2);
  EXPECT_EQ(service_.frames_fused(), 2);

  depth_frame_t moving = PlaneFrame(20);
  moving.arm_at_rest = false;
  bus_.Publish(channels_.depth_frame, moving);
  bus_.Publish(channels_.depth_frame, PlaneFrame(21));  // at rest again, no OBSERVE
  Settle();
  EXPECT_EQ(service_.frames_fused(), 3);
  EXPECT_EQ(service_.frames_idle_skipped(), 4);
}

// A deep queue (frames wait behind a shift): at-rest frames that queued
// while an OBSERVE waited, and are reached after it took its frames, are the
// same view again: skipped, as on arrival, not fused.
class TsdfServiceDeepQueueTest : public TsdfServiceTest {
 protected:
  TsdfServiceDeepQueueTest() : TsdfServiceTest(DeepQueue()) {}
  static TsdfParams DeepQueue() {
    TsdfParams p = TsdfServiceIdleTest::IdleSkipping();
    p.max_pending_frames = 12;
    return p;
  }
};

TEST_F(TsdfServiceDeepQueueTest, FramesAtRestQueuedBehindAFinishedObserveAreSkipped) {
  bus_.Publish(channels_.observe, Observe(5, 2));
  ASSERT_TRUE(SpinUntil([&] { return service_.observing(); }));
  // Six moving frames and six at rest arrive before any is fused (one
  // SpinOnce takes them all).
  for (int i = 0; i < 6; ++i) {
    depth_frame_t moving = PlaneFrame(i + 1);
    moving.arm_at_rest = false;
    bus_.Publish(channels_.depth_frame, moving);
  }
  for (int i = 0; i < 6; ++i) bus_.Publish(channels_.depth_frame, PlaneFrame(10 + i));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(5) != nullptr; }));
  Settle();
  EXPECT_EQ(AckFor(5)->frames_integrated, 2);
  EXPECT_EQ(service_.frames_dropped(), 0) << "the queue holds all twelve";
  EXPECT_EQ(service_.frames_fused(), 8) << "the six moving frames and the OBSERVE's two";
  EXPECT_EQ(service_.frames_idle_skipped(), 4);
  EXPECT_EQ(Counter("frames_idle_skipped"), 4);
}

TEST_F(TsdfServiceTest, MalformedFrameIsCountedNotFatal) {
  depth_frame_t bad = PlaneFrame(1);
  bad.image.data.resize(100);
  bad.image.data_size = 100;
  bus_.Publish(channels_.depth_frame, bad);
  depth_frame_t bad_pose = PlaneFrame(2);
  bad_pose.X_WC.orientation[0] = 3;
  bus_.Publish(channels_.depth_frame, bad_pose);
  Settle();
  EXPECT_EQ(service_.frames_bad(), 2);
  EXPECT_EQ(Counter("frames_bad"), 2);
  EXPECT_GE(bus_.counters().bad, 2);
  EXPECT_EQ(service_.frames_fused(), 0);
  bus_.Publish(channels_.depth_frame, PlaneFrame(3));
  Settle();
  EXPECT_EQ(service_.frames_fused(), 1);
}

TEST_F(TsdfServiceTest, StaleFramesAreDroppedAndCounted) {
  for (int i = 0; i < 6; ++i) bus_.Publish(channels_.depth_frame, PlaneFrame(i + 1));
  Settle();
  EXPECT_EQ(service_.frames_fused(), 2);  // max_pending_frames
  EXPECT_EQ(service_.frames_dropped(), 4);
  EXPECT_EQ(Counter("frames_dropped_stale"), 4);
  EXPECT_EQ(bus_.counters().dropped, 4);
}

// What the OBSERVE's log line reports: the frames of the cycle it ends, by
// motion and rest (issue 17: does the tsdf keep up with the camera?).
TEST_F(TsdfServiceTest, EachObserveTalliesItsCycleByMotionAndRest) {
  EXPECT_EQ(service_.last_frame_cycle().moving.received, 0);
  for (int i = 0; i < 6; ++i) {
    depth_frame_t moving = PlaneFrame(i + 1);
    moving.arm_at_rest = false;
    bus_.Publish(channels_.depth_frame, moving);
  }
  Settle();  // max_pending_frames 2: four of the six fall out
  bus_.Publish(channels_.observe, Observe(7, 2));
  for (int i = 0; i < 2; ++i) {
    bus_.Publish(channels_.depth_frame, PlaneFrame(10 + i));
    Settle();
  }
  ASSERT_TRUE(SpinUntil([&] { return AckFor(7) != nullptr; }));
  const TsdfService::FrameCycle& cycle = service_.last_frame_cycle();
  EXPECT_EQ(cycle.moving.received, 6);
  EXPECT_EQ(cycle.moving.fused, 2);
  EXPECT_EQ(cycle.moving.dropped, 4);
  EXPECT_EQ(cycle.at_rest.received, 2);
  EXPECT_EQ(cycle.at_rest.fused, 2);
  EXPECT_EQ(cycle.at_rest.dropped, 0);
  // The time the fused frames took: each fusion costs something, wall and CPU.
  EXPECT_GT(cycle.moving.fuse_wall_s, 0);
  EXPECT_GT(cycle.moving.fuse_cpu_s, 0);
  EXPECT_GT(cycle.at_rest.fuse_wall_s, 0);
  EXPECT_EQ(cycle.moving.shifts, 0);  // the plane frames keep the volume where it is

  // The next cycle starts empty.
  bus_.Publish(channels_.observe, Observe(8, 1));
  bus_.Publish(channels_.depth_frame, PlaneFrame(20));
  Settle();
  ASSERT_TRUE(SpinUntil([&] { return AckFor(8) != nullptr; }));
  EXPECT_EQ(service_.last_frame_cycle().moving.received, 0);
  EXPECT_EQ(service_.last_frame_cycle().at_rest.fused, 1);
  EXPECT_EQ(service_.last_frame_cycle().moving.fuse_wall_s, 0);
}

TEST_F(TsdfServiceRegionDeltas, ShiftPublishesThePreShiftExtraction) {
  bus_.Publish(channels_.depth_frame, PlaneFrame(1));
  Settle();
  EXPECT_TRUE(deltas_.empty());
  // 0.3 m sideways: farther than E/3 = 0.21 m from the centre, so the volume shifts.
  bus_.Publish(channels_.depth_frame, PlaneFrame(2, 0.3));
  Settle();
  EXPECT_EQ(service_.fusion().stats().shifts, 1);
  EXPECT_EQ(Counter("shifts"), 1);
  ASSERT_EQ(deltas_.size(), 1u);
  const map::MapDelta delta = DeltaOf(deltas_.begin()->first);
  ASSERT_EQ(delta.clear_regions.size(), 1u);
  EXPECT_EQ(delta.clear_regions[0].shape, map::ClearRegion::Shape::kBox);
  EXPECT_GT(delta.surfels.size(), 500u);  // the plane seen from the first pose
}

// Every delta applied in turn, as frontel-map applies them.
map::MapStore ApplyAll(const std::function<map::MapDelta(int64_t)>& delta_of,
                       const std::map<int64_t, std::vector<map_delta_t>>& deltas, int64_t up_to = INT64_MAX) {
  map::MapStore store(0.25);
  for (const auto& [id, chunks] : deltas) {
    if (id > up_to) break;
    const auto result = store.Apply(delta_of(id));
    EXPECT_TRUE(result.applied);
    EXPECT_TRUE(result.stale_blocks.empty());
  }
  return store;
}

size_t ElementsSent(const map::MapDelta& d) {
  size_t n = 0;
  for (const auto& e : d.edits) n += e.surfels.size() + e.frontels.size() + e.removed_surfels.size() + e.removed_frontels.size();
  return n;
}

// The default: only changed blocks travel, and the deltas applied in turn
// give the map exactly the fusion's elements.
TEST_F(TsdfServiceTest, ChangeOnlyDeltasGiveTheMapTheFusionsElements) {
  bus_.Publish(channels_.poi_init, PoiInit(1));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(1) != nullptr; }));
  auto observe = [&](int64_t id) {
    const int64_t delta_id = ObservePlaneFrames(id, 10 * id);
    EXPECT_GE(delta_id, 0) << "no ack for OBSERVE " << id;
    return delta_id;
  };
  const int64_t first = observe(2);
  const map::MapDelta delta = DeltaOf(first);
  EXPECT_TRUE(delta.clear_regions.empty() && delta.surfels.empty() && delta.frontels.empty());
  ASSERT_FALSE(delta.edits.empty());
  auto expect_fusion = [&](const map::MapStore& store) {
    const std::vector<map::Element> surfels = service_.fusion().store().Surfels();
    const std::vector<map::Element> frontels = service_.fusion().store().Frontels();
    std::set<std::array<float, 3>> want_s, want_f, got_s, got_f;
    for (const auto& e : surfels) want_s.insert({e.position_W.x(), e.position_W.y(), e.position_W.z()});
    for (const auto& e : frontels) want_f.insert({e.position_W.x(), e.position_W.y(), e.position_W.z()});
    for (const auto& [key, block] : store.blocks()) {
      for (const auto& e : block.surfels) got_s.insert({e.position_W.x(), e.position_W.y(), e.position_W.z()});
      for (const auto& e : block.frontels) got_f.insert({e.position_W.x(), e.position_W.y(), e.position_W.z()});
    }
    EXPECT_GT(want_s.size(), 500u);
    EXPECT_EQ(got_s, want_s);
    EXPECT_EQ(got_f, want_f);
    EXPECT_EQ(store.Counts().surfels, static_cast<int64_t>(surfels.size()));
    EXPECT_EQ(store.Counts().frontels, static_cast<int64_t>(frontels.size()));
  };
  expect_fusion(ApplyAll([&](int64_t id) { return DeltaOf(id); }, deltas_));
  // The same view again changes (almost) nothing: (almost) nothing travels.
  const int64_t second = observe(3);
  EXPECT_LT(ElementsSent(DeltaOf(second)) * 10, ElementsSent(delta));
  expect_fusion(ApplyAll([&](int64_t id) { return DeltaOf(id); }, deltas_));
  EXPECT_GT(Counter("delta_blocks_unchanged"), 0);
}

// MAP_STATUS lists an edit the map could not apply: that block goes whole
// in a repair delta, once.
TEST_F(TsdfServiceTest, BlocksTheMapCouldNotEditAreSentWhole) {
  const int64_t id = ObservePlaneFrames(2, 1);
  ASSERT_GE(id, 0) << "no ack for OBSERVE 2";
  const map::MapDelta delta = DeltaOf(id);
  ASSERT_FALSE(delta.edits.empty());
  const map::BlockKey key = delta.edits.back().key;
  map_status_t status{};
  status.utime = NowUtime();
  status.server_id = "map";
  status.map_version = 1;
  status.applied_delta_ids = {id};
  status.applied_versions = {1};
  status.num_applied = 1;
  status.stale_delta_ids = {id};
  status.stale_keys = {{key[0], key[1], key[2]}};
  status.num_stale = 1;
  bus_.Publish(channels_.map_status, status);
  ASSERT_TRUE(SpinUntil([&] { return deltas_.rbegin()->first > id; }));
  const map::MapDelta repair = DeltaOf(deltas_.rbegin()->first);
  ASSERT_EQ(repair.edits.size(), 1u);
  EXPECT_EQ(repair.edits[0].key, key);
  EXPECT_EQ(repair.edits[0].kind, map::BlockEdit::Kind::kFull);
  const map::MapStore store = ApplyAll([&](int64_t i) { return DeltaOf(i); }, deltas_, id);
  EXPECT_EQ(repair.edits[0].checksum, store.Find(key)->checksum);
  EXPECT_EQ(Counter("delta_blocks_repaired"), 1);
  // The same status again: repaired already, no second repair.
  const size_t deltas = deltas_.size();
  bus_.Publish(channels_.map_status, status);
  SpinUntil([] { return false; }, 0.2);
  EXPECT_EQ(deltas_.size(), deltas);
}

class TsdfServiceNackTest : public TsdfServiceTest {
 protected:
  TsdfServiceNackTest() : TsdfServiceTest(SmallChunks()) {}
  static TsdfParams SmallChunks() {
    TsdfParams p = SmallParams();
    p.max_delta_message_bytes = 4096;  // a block edit per chunk: many chunks
    p.delta_resend_period_s = 2.0;
    return p;
  }
};

// The map names the chunks it lacks of a delta it holds in part (MAP_STATUS
// partial_*): only those go again, and the whole delta is not re-sent while
// the map's statuses name what it lacks. A NACK that is lost costs a whole
// re-send a period later, as before; a NACK of another producer's delta, or a
// malformed one, sends nothing.
TEST_F(TsdfServiceNackTest, OnlyTheChunksMapStatusNamesMissingAreSentAgain) {
  const int64_t id = ObservePlaneFrames(2, 1);
  ASSERT_GE(id, 0) << "no ack for OBSERVE 2";
  ASSERT_TRUE(deltas_.count(id));
  const int32_t n = deltas_[id].front().num_chunks;
  ASSERT_GE(n, 3);
  const std::string source = deltas_[id].front().source;
  auto sends_of = [&](int32_t index) {
    int n_sent = 0;
    for (const auto& c : deltas_[id]) n_sent += c.chunk_index == index;
    return n_sent;
  };
  SpinUntil([] { return false; }, 0.15);  // the chunks' first send is past the NACK guard
  map_status_t status{};
  status.utime = NowUtime();
  status.server_id = "map";
  auto nack = [&](const std::string& from, std::vector<int32_t> missing) {
    status.partial_sources = {from};
    status.partial_delta_ids = {id};
    status.partial_num_missing = {static_cast<int32_t>(missing.size())};
    status.num_partial = 1;
    status.missing_chunks = std::move(missing);
    status.num_missing_chunks = static_cast<int32_t>(status.missing_chunks.size());
  };
  nack(source, {1, n - 1});
  bus_.Publish(channels_.map_status, status);
  ASSERT_TRUE(SpinUntil([&] { return sends_of(1) == 2 && sends_of(n - 1) == 2; }, 1.0));
  for (int32_t i = 0; i < n; ++i) {
    if (i != 1 && i != n - 1) {
      EXPECT_EQ(sends_of(i), 1) << "chunk " << i << " the map holds went again";
    }
  }
  EXPECT_EQ(Counter("delta_chunks_nacked"), 2);
  EXPECT_EQ(Counter("deltas_resent"), 0);

  // Another producer's delta of the same id, or counts that disagree: nothing goes.
  SpinUntil([] { return false; }, 0.15);
  nack("another-tsdf", {0});
  bus_.Publish(channels_.map_status, status);
  nack(source, {0});
  status.partial_num_missing = {5};
  bus_.Publish(channels_.map_status, status);
  SpinUntil([] { return false; }, 0.2);
  EXPECT_EQ(sends_of(0), 1);
  EXPECT_EQ(Counter("delta_chunks_nacked"), 2);

  // No status names it any more (NACKs lost): the whole delta goes again.
  ASSERT_TRUE(SpinUntil([&] { return sends_of(0) == 2; }, 10.0)) << "a lost NACK lost the delta";
  EXPECT_EQ(Counter("deltas_resent"), 1);
}

TEST_F(TsdfServiceTest, RcpScoreRequestAnswersWithGainsAndPhases) {
  bus_.Publish(channels_.poi_init, PoiInit(1));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(1) != nullptr; }));
  score_request_t request{};
  request.utime = NowUtime();
  request.request_id = 77;
  request.method = score_request_t::METHOD_RCP;
  request.intrinsics = CameraToLcm(SmallCamera(16, 12));
  request.X_WC = {PoseToLcm(DownPose()),
                  PoseToLcm(MakePose(Eigen::Vector3d(0, 0, kCameraZ - 0.1), Eigen::Vector4d(0, 1, 0, 0)))};
  request.num_views = 2;
  request.volume_center_W = {{0, 0, kPlaneZ}, {0, 0, kPlaneZ}};
  request.volume_size_m = {0.64f, 0.64f};
  bus_.Publish(channels_.score_request, request);
  ASSERT_TRUE(SpinUntil([&] { return !scores_.empty(); }));
  const score_result_t& r = scores_[0];
  EXPECT_EQ(r.request_id, 77);
  EXPECT_EQ(r.status, score_result_t::STATUS_OK) << r.error;
  EXPECT_EQ(r.method, score_request_t::METHOD_RCP);
  EXPECT_EQ(r.backend, "raycast");
  ASSERT_EQ(r.num_views, 2);
  EXPECT_EQ(r.view_indices, (std::vector<int32_t>{0, 1}));
  // Nothing observed yet: every ray meets unknown space, the frontier.
  for (float g : r.gains) EXPECT_GT(g, 0.0f);
  ASSERT_EQ(r.num_phases, 3);
  EXPECT_EQ(r.phase_names, (std::vector<std::string>{"shift", "raycast", "score"}));
  for (float s : r.phase_seconds) EXPECT_GE(s, 0.0f);

  // SRP is the scorer's: no answer from here.
  request.request_id = 78;
  request.method = score_request_t::METHOD_SRP;
  bus_.Publish(channels_.score_request, request);
  SpinUntil([] { return false; }, 0.2);
  EXPECT_EQ(scores_.size(), 1u);

  // A view with a bad pose: rejected with a reason.
  request.request_id = 79;
  request.method = score_request_t::METHOD_RCV;
  request.X_WC[1].orientation[0] = 5;
  bus_.Publish(channels_.score_request, request);
  ASSERT_TRUE(SpinUntil([&] { return scores_.size() == 2; }));
  EXPECT_EQ(scores_[1].status, score_result_t::STATUS_REJECTED);
  EXPECT_NE(scores_[1].error.find("view 1"), std::string::npos);
}

// The grid SmallParams announce: 64 voxels of 1 cm, origins on whole blocks.
const VolumeGrid kSmallGrid{64, 0.01, 8};

TEST_F(TsdfServiceTest, AnObserveOffTheAnnouncedGridIsRefusedNamingBothCentres) {
  observe_t observe = Observe(41, 1);
  observe.recenter = true;
  observe.volume_center_W[0] = 0.1;  // the grid's centres lie 8 cm apart: 0.08 is the one there
  observe.volume_center_W[2] = 0.48;
  bus_.Publish(channels_.observe, observe);
  ASSERT_TRUE(SpinUntil([&] { return AckFor(41) != nullptr; }, 2.0));
  EXPECT_EQ(AckFor(41)->status, request_ack_t::STATUS_REJECTED);
  EXPECT_EQ(
      AckFor(41)->error,
      "OBSERVE 41: volume_center_W [0.1 0 0.48] is not a centre of this volume's grid (64 voxels of 0.01 m "
      "(0.64 m), origin on multiples of 8 voxels, as TSDF_STATUS announces): centred there the volume is at "
      "[0.08 0 0.48]");
  EXPECT_EQ(service_.fusion().stats().shifts, 0);
  EXPECT_FALSE(service_.observing());

  // The centre the announced grid gives: the volume goes there.
  const Eigen::Vector3d center = kSmallGrid.SnappedCenter(Eigen::Vector3d(0.1, 0, 0.48));
  observe = Observe(42, 1);
  observe.recenter = true;
  for (int i = 0; i < 3; ++i) observe.volume_center_W[i] = center[i];
  bus_.Publish(channels_.observe, observe);
  bus_.Publish(channels_.depth_frame, PlaneFrame(1));
  ASSERT_TRUE(SpinUntil([&] { return AckFor(42) != nullptr; }));
  EXPECT_EQ(AckFor(42)->status, request_ack_t::STATUS_OK) << AckFor(42)->error;
  EXPECT_EQ(service_.fusion().stats().shifts, 1);
  EXPECT_EQ(service_.fusion().volume().origin_k(), Eigen::Vector3i(-24, -32, 16));
}

TEST_F(TsdfServiceTest, RayCastVolumeSizesAreTheGridsEdgeLessItsPredictionMargin) {
  score_request_t request{};
  request.utime = NowUtime();
  request.method = score_request_t::METHOD_RCV;
  request.intrinsics = CameraToLcm(SmallCamera(16, 12));
  request.X_WC = {PoseToLcm(DownPose())};
  request.num_views = 1;
  request.volume_center_W = {{0, 0, 0.48}};
  // The edge, the predicted edge (2 voxels off each face), and either side of them.
  const std::vector<std::pair<float, bool>> sizes = {{0.64f, true},  {0.60f, true},  {0.62f, true},
                                                     {0.59f, false}, {0.65f, false}, {0.0f, false}};
  for (size_t i = 0; i < sizes.size(); ++i) {
    request.request_id = 100 + static_cast<int64_t>(i);
    request.volume_size_m = {sizes[i].first};
    bus_.Publish(channels_.score_request, request);
    ASSERT_TRUE(SpinUntil([&] { return scores_.size() == i + 1; }, 5.0));
    const score_result_t& r = scores_.back();
    EXPECT_EQ(r.status == score_result_t::STATUS_OK, sizes[i].second) << sizes[i].first << ": " << r.error;
    if (sizes[i].first == 0.0f) {
      EXPECT_NE(r.error.find("view 0: volume_size_m must be finite and > 0"), std::string::npos) << r.error;
    } else if (!sizes[i].second) {
      EXPECT_NE(r.error.find("view 0: volume size " + std::string(sizes[i].first == 0.59f ? "0.59" : "0.65") +
                             " m is not this volume's: 0.6 m (2 voxels off each face) to 0.64 m (64 voxels of "
                             "0.01 m (0.64 m), origin on multiples of 8 voxels)"),
                std::string::npos)
          << r.error;
    }
  }
}

// TSDF_STATUS: the grid and where the volume stands, at start-up (also from
// a checkpoint), after each move, and every status_period_s.
TEST(TsdfServiceStatus, AnnouncesTheGridAtStartOnEveryMoveAndAfterARestart) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("frontel_tsdf_service_status_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ChannelNames channels;
  Bus bus("memq://");
  Heartbeat heartbeat(bus, channels.heartbeat, "frontel-tsdf", 1.0);
  std::vector<tsdf_status_t> statuses;
  std::vector<request_ack_t> acks;
  bus.Subscribe<tsdf_status_t>(channels.tsdf_status,
                               [&](const tsdf_status_t& m, const MessageInfo&) { statuses.push_back(m); });
  bus.Subscribe<request_ack_t>(channels.tsdf_ack,
                               [&](const request_ack_t& m, const MessageInfo&) { acks.push_back(m); });
  TsdfParams params = SmallParams();  // centred on (0, 0, 0.48)
  params.status_period_s = 1000;      // only the start and the moves
  params.checkpoint.dir = dir.string();
  auto service = std::make_unique<TsdfService>(bus, channels, params, heartbeat);
  // `service` is replaced when the test "kills" it: spin whichever is current.
  auto spin_until = [&](const std::function<bool()>& done) { return SpinAndPump(bus, *service, done); };
  auto expect_status = [&](const tsdf_status_t& s, const Eigen::Vector3i& origin, int64_t moves) {
    EXPECT_EQ(s.tsdf_id, heartbeat.instance());
    EXPECT_EQ(s.resolution, 64);
    EXPECT_EQ(s.voxel_m, 0.01);
    EXPECT_EQ(s.snap_voxels, 8);
    EXPECT_EQ(Eigen::Vector3i(s.origin_k[0], s.origin_k[1], s.origin_k[2]), origin);
    EXPECT_EQ(Eigen::Vector3d(s.center_W[0], s.center_W[1], s.center_W[2]), kSmallGrid.CenterOf(origin));
    EXPECT_EQ(s.moves, moves);
  };
  ASSERT_TRUE(spin_until([&] { return !statuses.empty(); }));
  ASSERT_EQ(statuses.size(), 1u);
  expect_status(statuses[0], Eigen::Vector3i(-32, -32, 16), 0);
  EXPECT_EQ(Eigen::Vector3d(statuses[0].center_W[0], statuses[0].center_W[1], statuses[0].center_W[2]),
            kSmallGrid.SnappedCenter(params.initial_center_W));

  // Re-centred by an OBSERVE on what the announced grid predicts.
  const VolumeGrid announced{statuses[0].resolution, statuses[0].voxel_m, statuses[0].snap_voxels};
  // Near enough to the point E/2 ahead of the camera that its frame does not shift the volume again.
  const Eigen::Vector3d predicted = announced.SnappedCenter(Eigen::Vector3d(0.1, 0, 0.45));
  observe_t observe{};
  observe.request_id = 51;
  observe.num_frames = 1;
  observe.recenter = true;
  for (int i = 0; i < 3; ++i) observe.volume_center_W[i] = predicted[i];
  bus.Publish(channels.observe, observe);
  bus.Publish(channels.depth_frame, PlaneFrame(1));
  ASSERT_TRUE(spin_until([&] { return !acks.empty(); }));
  ASSERT_EQ(acks[0].status, request_ack_t::STATUS_OK) << acks[0].error;
  ASSERT_EQ(statuses.size(), 2u);
  expect_status(statuses[1], Eigen::Vector3i(-24, -32, 16), 1);
  EXPECT_EQ(Eigen::Vector3d(statuses[1].center_W[0], statuses[1].center_W[1], statuses[1].center_W[2]),
            predicted);
  EXPECT_EQ(service->fusion().volume().origin_k(), Eigen::Vector3i(-24, -32, 16));

  // A respawn restores the checkpoint of that OBSERVE and announces where the volume is.
  service.reset();
  statuses.clear();
  service = std::make_unique<TsdfService>(bus, channels, params, heartbeat);
  ASSERT_TRUE(spin_until([&] { return !statuses.empty(); }));
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_EQ(Eigen::Vector3i(statuses[0].origin_k[0], statuses[0].origin_k[1], statuses[0].origin_k[2]),
            Eigen::Vector3i(-24, -32, 16));

  // A frame whose point E/2 ahead is farther than E/3 from the centre: KinFu's shift, announced.
  bus.Publish(channels.depth_frame, PlaneFrame(2, -0.3));
  ASSERT_TRUE(spin_until([&] { return statuses.size() == 2; }));
  EXPECT_EQ(Eigen::Vector3i(statuses[1].origin_k[0], statuses[1].origin_k[1], statuses[1].origin_k[2]),
            service->fusion().volume().origin_k());
  EXPECT_NE(service->fusion().volume().origin_k(), Eigen::Vector3i(-24, -32, 16));
  service.reset();
  fs::remove_all(dir);

  // Every status_period_s, the same volume again.
  params = SmallParams();
  params.status_period_s = 0.05;
  statuses.clear();
  service = std::make_unique<TsdfService>(bus, channels, params, heartbeat);
  spin_until([&] { return statuses.size() >= 4; });
  ASSERT_GE(statuses.size(), 4u);
  for (const auto& s : statuses) expect_status(s, Eigen::Vector3i(-32, -32, 16), 0);
}

// Voxel keys hold ±2^20 voxels per axis (about ±3 km at 2.9 mm): positions
// past the bound are refused with a reason before anything is cast to int.
TEST(TsdfPositionBound, IsOneKilometreOrHalfTheKeyRange) {
  VolumeParams paper;
  paper.resolution = 512;
  paper.voxel_m = 0.0029;
  EXPECT_DOUBLE_EQ(TsdfFusion::MaxAbsCoordinateM(paper), 1000.0);
  VolumeParams fine = paper;
  fine.voxel_m = 0.0005;
  EXPECT_DOUBLE_EQ(TsdfFusion::MaxAbsCoordinateM(fine), 0.5 * ((1 << 20) - 512) * 0.0005);
  EXPECT_NO_THROW(TsdfFusion::CheckPosition(paper, Eigen::Vector3d(-1000, 999, 0), "p"));
  try {
    TsdfFusion::CheckPosition(paper, Eigen::Vector3d(0, 3100, 0), "p");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_EQ(std::string(e.what()), "p [   0 3100    0] is beyond ±1000 m on some axis (the voxel key range)");
  }
  EXPECT_THROW(TsdfFusion(SmallParams().volume, Eigen::Vector3d(5000, 0, 0)), std::invalid_argument);
}

TEST_F(TsdfServiceTest, PositionsBeyondTheBoundAreRefused) {
  // OBSERVE re-centring 5 km away.
  observe_t observe = Observe(21, 1);
  observe.recenter = true;
  observe.volume_center_W[0] = 5000;
  bus_.Publish(channels_.observe, observe);
  ASSERT_TRUE(SpinUntil([&] { return AckFor(21) != nullptr; }, 2.0));
  EXPECT_EQ(AckFor(21)->status, request_ack_t::STATUS_REJECTED);
  EXPECT_NE(AckFor(21)->error.find("volume_center_W [5000    0    0] is beyond ±1000 m"), std::string::npos)
      << AckFor(21)->error;
  EXPECT_FALSE(service_.observing());

  // A POI 2 km away.
  poi_init_t far = PoiInit(22);
  far.pois[0].center_W[2] = -2000;
  bus_.Publish(channels_.poi_init, far);
  ASSERT_TRUE(SpinUntil([&] { return AckFor(22) != nullptr; }, 2.0));
  EXPECT_EQ(AckFor(22)->status, request_ack_t::STATUS_REJECTED);
  EXPECT_NE(AckFor(22)->error.find("poi 0 (box): centre"), std::string::npos) << AckFor(22)->error;

  // A depth frame taken from 4 km away: a bad frame, not fused.
  depth_frame_t frame = PlaneFrame(1, 4000.0);
  bus_.Publish(channels_.depth_frame, frame);
  Settle();
  EXPECT_EQ(service_.frames_bad(), 1);
  EXPECT_EQ(service_.frames_fused(), 0);
  EXPECT_NE(bus_.counters().last_error.find("camera position X_WC"), std::string::npos)
      << bus_.counters().last_error;
  EXPECT_EQ(service_.fusion().stats().shifts, 0);
}

TEST_F(TsdfServiceTest, RayCastRequestsAreBoundedInImageSizeAndPositions) {
  score_request_t request{};
  request.utime = NowUtime();
  request.request_id = 90;
  request.method = score_request_t::METHOD_RCV;
  request.intrinsics = CameraToLcm(SmallCamera(2000, 1100));  // 2.2 M pixels > 1920 x 1080
  request.X_WC = {PoseToLcm(DownPose())};
  request.num_views = 1;
  request.volume_center_W = {{0, 0, kPlaneZ}};
  request.volume_size_m = {0.64f};
  bus_.Publish(channels_.score_request, request);
  ASSERT_TRUE(SpinUntil([&] { return scores_.size() == 1; }, 2.0));
  EXPECT_EQ(scores_[0].status, score_result_t::STATUS_REJECTED);
  EXPECT_EQ(scores_[0].error,
            "SCORE_REQUEST 90: image 2000x1100 is over ray_cast.max_image_pixels (2073600)");

  request.request_id = 91;
  request.intrinsics = CameraToLcm(SmallCamera(16, 12));
  request.volume_center_W = {{0, 1500, kPlaneZ}};
  bus_.Publish(channels_.score_request, request);
  ASSERT_TRUE(SpinUntil([&] { return scores_.size() == 2; }, 2.0));
  EXPECT_EQ(scores_[1].status, score_result_t::STATUS_REJECTED);
  EXPECT_NE(scores_[1].error.find("view 0: volume centre"), std::string::npos) << scores_[1].error;

  request.request_id = 92;
  request.volume_center_W = {{0, 0, kPlaneZ}};
  request.X_WC[0].position[0] = -1e6;  // the camera 1000 km away
  bus_.Publish(channels_.score_request, request);
  ASSERT_TRUE(SpinUntil([&] { return scores_.size() == 3; }, 2.0));
  EXPECT_EQ(scores_[2].status, score_result_t::STATUS_REJECTED);
  EXPECT_NE(scores_[2].error.find("view 0: camera position"), std::string::npos) << scores_[2].error;

  TsdfParams params = SmallParams();
  params.ray_cast.max_image_pixels = 0;
  EXPECT_THROW(params.ray_cast.Validate(), std::invalid_argument);
}

TEST(TsdfServiceTimeout, ObserveShortOfFramesFails) {
  ChannelNames channels;
  Bus bus("memq://");
  Heartbeat heartbeat(bus, channels.heartbeat, "frontel-tsdf", 1.0);
  TsdfParams params = SmallParams();
  params.observe_timeout_s = 0.2;
  TsdfService service(bus, channels, params, heartbeat);
  std::vector<request_ack_t> acks;
  bus.Subscribe<request_ack_t>(channels.tsdf_ack,
                               [&](const request_ack_t& m, const MessageInfo&) { acks.push_back(m); });
  observe_t observe{};
  observe.request_id = 5;
  observe.num_frames = 2;
  bus.Publish(channels.observe, observe);
  const double end = MonotonicSeconds() + 3.0;
  while (acks.empty() && MonotonicSeconds() < end) {
    bus.SpinOnce(0.01);
    service.Pump();
  }
  ASSERT_EQ(acks.size(), 1u);
  EXPECT_EQ(acks[0].status, request_ack_t::STATUS_FAILED);
  EXPECT_EQ(acks[0].frames_integrated, 0);
  EXPECT_NE(acks[0].error.find("only 0 of 2"), std::string::npos) << acks[0].error;
  EXPECT_FALSE(service.observing());

  // A negative frame count is malformed.
  observe.request_id = 6;
  observe.num_frames = -1;
  bus.Publish(channels.observe, observe);
  while (acks.size() < 2 && bus.SpinOnce(0.1)) {
  }
  ASSERT_EQ(acks.size(), 2u);
  EXPECT_EQ(acks[1].status, request_ack_t::STATUS_REJECTED);
}

// A service restarted on its checkpoint folder (what a respawn after kill -9
// sees: the destructor writes nothing) holds the same volume, answers retries
// of requests it acked from the restored cache and re-sends the delta the map
// never confirmed.
TEST(TsdfServiceCheckpoint, RestartResumesTheStateAndAnswersRetries) {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("frontel_tsdf_service_ckpt_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ChannelNames channels;
  Bus bus("memq://");
  Heartbeat heartbeat(bus, channels.heartbeat, "frontel-tsdf", 1.0);
  TsdfParams params = SmallParams();
  params.checkpoint.dir = dir.string();
  std::vector<request_ack_t> acks;
  std::map<int64_t, int> delta_chunks;
  bus.Subscribe<request_ack_t>(channels.tsdf_ack,
                               [&](const request_ack_t& m, const MessageInfo&) { acks.push_back(m); });
  bus.Subscribe<map_delta_t>(channels.map_delta,
                             [&](const map_delta_t& m, const MessageInfo&) { ++delta_chunks[m.delta_id]; });
  auto service = std::make_unique<TsdfService>(bus, channels, params, heartbeat);
  EXPECT_EQ(service->checkpoint_files_restored(), 0);
  // `service` is replaced when the test "kills" it: spin whichever is current.
  auto spin_until = [&](const std::function<bool()>& done) { return SpinAndPump(bus, *service, done); };
  auto ack_for = [&](int64_t id) -> const request_ack_t* {
    for (auto it = acks.rbegin(); it != acks.rend(); ++it)
      if (it->request_id == id) return &*it;
    return nullptr;
  };
  poi_init_t init{};
  init.request_id = 21;
  poi_t poi{};
  poi.name = "box";
  poi.center_W[2] = kPlaneZ;
  poi.radius_m = 0.1;
  init.pois = {poi};
  init.num_pois = 1;
  bus.Publish(channels.poi_init, init);
  ASSERT_TRUE(spin_until([&] { return ack_for(21) != nullptr; }));
  observe_t observe{};
  observe.request_id = 22;
  observe.num_frames = 3;
  bus.Publish(channels.observe, observe);
  for (int i = 0; i < 3; ++i) {
    bus.Publish(channels.depth_frame, PlaneFrame(i + 1));
    spin_until([&] { return service->pending_frames() == 0; });
  }
  ASSERT_TRUE(spin_until([&] { return ack_for(22) != nullptr; }));
  const request_ack_t init_ack = *ack_for(21), observe_ack = *ack_for(22);
  ASSERT_EQ(observe_ack.status, request_ack_t::STATUS_OK) << observe_ack.error;
  EXPECT_EQ(service->checkpoints_written(), 2);
  const int64_t unknown = service->fusion().UnknownInPois({{"p", Eigen::Vector3d(0, 0, kPlaneZ), 0.1}});
  EXPECT_EQ(unknown, observe_ack.unknown_voxels_in_pois);
  const size_t surfels = service->fusion().store().surfel_count();
  std::vector<Voxel> voxels;
  const TsdfVolume& v = service->fusion().volume();
  for (int z = 0; z < v.resolution(); ++z)
    for (int y = 0; y < v.resolution(); ++y)
      for (int x = 0; x < v.resolution(); ++x) voxels.push_back(v.at(x, y, z));

  service.reset();  // no MAP_STATUS confirmed the deltas
  delta_chunks.clear();
  service = std::make_unique<TsdfService>(bus, channels, params, heartbeat);
  EXPECT_EQ(service->checkpoint_files_restored(), 2);
  EXPECT_EQ(service->fusion().UnknownInPois({{"p", Eigen::Vector3d(0, 0, kPlaneZ), 0.1}}), unknown);
  EXPECT_EQ(service->fusion().store().surfel_count(), surfels);
  const TsdfVolume& w = service->fusion().volume();
  int64_t differ = 0;
  size_t i = 0;
  for (int z = 0; z < w.resolution(); ++z)
    for (int y = 0; y < w.resolution(); ++y)
      for (int x = 0; x < w.resolution(); ++x, ++i)
        differ += w.at(x, y, z).v != voxels[i].v || w.at(x, y, z).w != voxels[i].w;
  EXPECT_EQ(differ, 0);

  // Retries of both requests: the cached acks, nothing applied again.
  acks.clear();
  bus.Publish(channels.poi_init, init);
  bus.Publish(channels.observe, observe);
  ASSERT_TRUE(spin_until([&] { return ack_for(21) && ack_for(22); }));
  EXPECT_EQ(ack_for(21)->delta_id, init_ack.delta_id);
  EXPECT_EQ(ack_for(22)->delta_id, observe_ack.delta_id);
  EXPECT_EQ(ack_for(22)->unknown_voxels_in_pois, observe_ack.unknown_voxels_in_pois);
  EXPECT_EQ(service->fusion().UnknownInPois({{"p", Eigen::Vector3d(0, 0, kPlaneZ), 0.1}}), unknown);
  // The unconfirmed deltas go out again, under their ids.
  ASSERT_TRUE(spin_until(
      [&] { return delta_chunks.count(init_ack.delta_id) && delta_chunks.count(observe_ack.delta_id); }));
  service.reset();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace frontel::tsdf
