// ScorerService on memq:// with an in-process frontel-map server: the gains
// of a SCORE_REQUEST equal the cpu splatter's on the same disks; two shards
// merge to the single scorer's answer exactly; a map version that never
// comes is STATUS_FAILED; malformed requests are STATUS_REJECTED with the
// reason; a repeated request id is answered without scoring again.

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <random>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/common/view_sampling.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "frontel/scorer/level_of_detail.h"
#include "frontel/scorer/map_disks.h"
#include "quarter_camera.h"
#include "services/scorer/service/scorer_service.h"
#include "support/test_support.h"

namespace frontel::scorer {
namespace {

constexpr double kTimeoutS = 10.0;
constexpr double kBlockSizeM = 0.25;

const Eigen::Vector3d kPoi(1, 0, 0.8);

// A frontel shell around the POI, a surfel floor, scattered elements over many blocks.
map::MapDelta SceneDelta() {
  map::MapDelta d;
  d.source = "scorer-test";
  d.delta_id = 1;
  const Eigen::Vector3f poi = kPoi.cast<float>();
  for (int i = 0; i < 800; ++i) {
    const double a = 2 * M_PI * i / 40, b = M_PI * ((i / 40) + 0.5) / 20 - M_PI / 2;
    map::Element e;
    e.normal_W =
        Eigen::Vector3f(std::cos(b) * std::cos(a), std::cos(b) * std::sin(a), std::sin(b)).normalized();
    e.position_W = poi + 0.25f * e.normal_W;
    e.radius_m = 0.02f;
    d.frontels.push_back(e);
  }
  for (int i = -20; i <= 20; ++i) {
    for (int j = -20; j <= 20; ++j) {
      map::Element e;
      e.position_W = Eigen::Vector3f(1 + 0.04f * i, 0.04f * j, 0.45f);
      e.radius_m = 0.03f;
      d.surfels.push_back(e);
    }
  }
  std::mt19937 random(3);
  std::uniform_real_distribution<float> u(-2.0f, 2.0f);
  for (int i = 0; i < 2000; ++i) {
    map::Element e;
    e.position_W = poi + Eigen::Vector3f(u(random), u(random), u(random));
    e.normal_W = Eigen::Vector3f(u(random), u(random), u(random) + 0.01f).normalized();
    e.radius_m = 0.015f;
    (i % 4 == 0 ? d.frontels : d.surfels).push_back(e);
  }
  return d;
}

/// The disks the replica should hold, in block key order, surfels first.
std::vector<Disk> DisksOf(const map::MapStore& store) {
  std::vector<Disk> disks;
  for (const auto& [key, block] : store.blocks()) {
    for (int kind = 0; kind < 2; ++kind) {
      for (const auto& e : kind == 0 ? block.surfels : block.frontels) {
        disks.push_back({e.position_W, e.normal_W, e.radius_m, kind == 1});
      }
    }
  }
  return disks;
}

std::vector<View> TestViews() {
  std::vector<View> views;
  const auto candidates = SampleViewSphere(kPoi, 0, ViewSphereParams());
  for (size_t c = 0; c < candidates.size(); c += 19) views.push_back({candidates[c].X_WC, kPoi, 1.5});
  return views;
}

score_request_t MakeRequest(int64_t id, const std::vector<View>& views, int64_t min_map_version) {
  score_request_t r{};
  r.request_id = id;
  r.method = score_request_t::METHOD_SRP;
  r.min_map_version = min_map_version;
  r.intrinsics = CameraToLcm(test::QuarterCamera());
  r.num_views = static_cast<int32_t>(views.size());
  for (const auto& v : views) {
    r.X_WC.push_back(PoseToLcm(v.X_WC));
    r.volume_center_W.push_back({v.volume_center_W.x(), v.volume_center_W.y(), v.volume_center_W.z()});
    r.volume_size_m.push_back(static_cast<float>(v.volume_size_m));
  }
  return r;
}

class ScorerServiceTest : public ::testing::Test {
 protected:
  ScorerServiceTest()
      : bus_("memq://"), map_service_(MapParamsForTest()), server_(bus_, system_, map_service_, "map") {
    bus_.Subscribe<score_result_t>(
        system_.channels.score_result,
        [this](const score_result_t& r, const MessageInfo&) { results_.push_back(r); });
  }

  static map::MapParams MapParamsForTest() {
    map::MapParams p;
    p.block_size_m = kBlockSizeM;
    p.snapshot_dir = "";
    p.status_period_s = 0.2;
    return p;
  }

  static ScorerParams Params(int shard, int shards) {
    ScorerParams p;
    p.shard_index = shard;
    p.num_shards = shards;
    p.threads = 2;
    p.max_wait_s = 0.5;
    p.sync.layout = "float32";  // exact replica, so gains compare exactly
    p.sync.request_timeout_s = 0.3;
    return p;
  }

  bool SpinUntil(const std::function<bool()>& done, double timeout_s = kTimeoutS) {
    const double end = MonotonicSeconds() + timeout_s;
    while (!done()) {
      if (MonotonicSeconds() > end) return false;
      bus_.SpinOnce(0.002);
      server_.Pump();
    }
    return true;
  }

  // Publishes the scene delta and returns the reference store holding it.
  map::MapStore PublishScene() {
    map::MapStore reference(kBlockSizeM);
    const map::MapDelta delta = SceneDelta();
    reference.Apply(delta);
    for (const auto& c :
         map::EncodeDelta(delta, kBlockSizeM, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime())) {
      bus_.Publish(system_.channels.map_delta, c);
    }
    EXPECT_TRUE(SpinUntil([&] { return map_service_.store().version() >= 1; }));
    return reference;
  }

  std::vector<score_result_t> ResultsFor(int64_t id) const {
    std::vector<score_result_t> out;
    for (const auto& r : results_) {
      if (r.request_id == id) out.push_back(r);
    }
    return out;
  }

  SystemConfig system_;
  Bus bus_;
  map::MapService map_service_;
  map::MapServerNode server_;
  std::vector<score_result_t> results_;
};

// What the chaos bench compares at the end of a run: an idle replica's
// heartbeat shows the version it synced and the server's digest (the round
// ends with nothing waiting, so only the poll can bring the counters up).
TEST_F(ScorerServiceTest, AnIdleReplicasHeartbeatShowsItsVersionAndTheServersDigest) {
  Heartbeat heartbeat(bus_, system_.channels.heartbeat, "frontel-scorer", 0.05);
  ScorerService scorer(bus_, system_.channels, Params(0, 1), "scorer-a", &heartbeat);
  std::map<std::string, std::map<std::string, int64_t>> counters;  // process -> its last counters
  bus_.Subscribe<heartbeat_t>(system_.channels.heartbeat, [&](const heartbeat_t& h, const MessageInfo&) {
    for (size_t i = 0; i < h.counter_names.size(); ++i) counters[h.process][h.counter_names[i]] = h.counter_values[i];
  });
  PublishScene();
  ASSERT_TRUE(SpinUntil([&] { return scorer.sync().client().synced_version() == 1 && !scorer.sync().client().syncing(); }));
  const int64_t digest = map::DigestCounter(map::DigestHash(map_service_.store().blocks()));
  EXPECT_TRUE(SpinUntil([&] { return counters["frontel-scorer"]["map_version"] == 1; }, 5.0))
      << "the idle replica's heartbeat still shows version " << counters["frontel-scorer"]["map_version"];
  EXPECT_EQ(counters["frontel-scorer"]["map_digest"], digest);
  // The map server's heartbeat carries the same number.
  EXPECT_TRUE(SpinUntil([&] { return counters["map"]["map_version"] == 1; }, 5.0));
  EXPECT_EQ(counters["map"]["map_digest"], digest);
}

TEST_F(ScorerServiceTest, GainsEqualTheSplatterOnTheSameDisksAndRepeatsAreNotRescored) {
  ScorerService scorer(bus_, system_.channels, Params(0, 1), "scorer-a");
  const map::MapStore reference = PublishScene();
  const std::vector<View> views = TestViews();
  bus_.Publish(system_.channels.score_request, MakeRequest(11, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return !ResultsFor(11).empty(); }));
  const score_result_t r = ResultsFor(11).front();
  ASSERT_EQ(r.status, score_result_t::STATUS_OK) << r.error;
  EXPECT_EQ(r.backend, "cpu");
  EXPECT_EQ(r.scorer_id, "scorer-a");
  EXPECT_EQ(r.map_version, 1);
  ASSERT_EQ(r.num_views, static_cast<int32_t>(views.size()));

  const CpuSplatter splatter(test::QuarterCamera(), 2);
  const std::vector<float> expected = splatter.Score(DisksOf(reference), views);
  double total = 0;
  for (int i = 0; i < r.num_views; ++i) {
    EXPECT_EQ(r.view_indices[i], i);
    EXPECT_EQ(r.gains[i], expected[i]) << "view " << i;
    total += r.gains[i];
  }
  EXPECT_GT(total, 0.0);
  std::map<std::string, float> phases;
  for (int i = 0; i < r.num_phases; ++i) phases[r.phase_names[i]] = r.phase_seconds[i];
  for (const char* name : {"sync", "render", "reduce"}) {
    ASSERT_TRUE(phases.count(name)) << name;
    EXPECT_GE(phases[name], 0.0f) << name;
  }
  EXPECT_GT(phases["render"], 0.0f);
  EXPECT_GT(scorer.counters().blocks_culled, 0);

  // The same id again: the cached answer, not a second scoring.
  const int64_t scored = scorer.counters().views_scored;
  bus_.Publish(system_.channels.score_request, MakeRequest(11, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return ResultsFor(11).size() == 2; }));
  EXPECT_EQ(ResultsFor(11)[1].gains, r.gains);
  EXPECT_EQ(scorer.counters().views_scored, scored);
  EXPECT_EQ(scorer.counters().repeats, 1);
  EXPECT_EQ(scorer.counters().answered, 1);
}

// lod_distance_m on: the replica's cells get their merged disks and the
// gains are the splatter's with level of detail on the same cells (and not
// the exact ones: the test's elements merge at lod_merge_m 0.1 m).
TEST_F(ScorerServiceTest, LevelOfDetailWhenAskedGivesTheSplattersGainsWithIt) {
  ScorerParams params = Params(0, 1);
  params.lod_distance_m = 0.01;
  params.lod_merge_m = 0.1;
  ScorerService scorer(bus_, system_.channels, params, "scorer-lod");
  const map::MapStore reference = PublishScene();
  const std::vector<View> views = TestViews();
  bus_.Publish(system_.channels.score_request, MakeRequest(12, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return !ResultsFor(12).empty(); }));
  const score_result_t r = ResultsFor(12).front();
  ASSERT_EQ(r.status, score_result_t::STATUS_OK) << r.error;
  ASSERT_EQ(r.num_views, static_cast<int32_t>(views.size()));

  std::vector<DiskBlock> cells = DiskBlocksOf(reference.blocks(), params.cull_cell_m);
  for (DiskBlock& c : cells) BuildLevelOfDetail(&c, params.lod_merge_m);
  const CpuSplatter splatter(test::QuarterCamera(), 2);
  CpuSplatter::ScoreOptions options{true, params.roll_sharing, true, params.lod_distance_m};
  const std::vector<float> expected = splatter.Score(cells, views, options);
  const std::vector<float> exact = splatter.Score(DisksOf(reference), views);
  for (int i = 0; i < r.num_views; ++i) EXPECT_EQ(r.gains[i], expected[i]) << "view " << i;
  EXPECT_NE(expected, exact);
}

TEST_F(ScorerServiceTest, TwoShardsMergeToTheSingleScorersAnswerExactly) {
  ScorerService single(bus_, system_.channels, Params(0, 1), "single");
  ScorerService shard0(bus_, system_.channels, Params(0, 2), "shard0");
  ScorerService shard1(bus_, system_.channels, Params(1, 2), "shard1");
  PublishScene();
  const std::vector<View> views = TestViews();
  bus_.Publish(system_.channels.score_request, MakeRequest(21, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return ResultsFor(21).size() == 3; }));
  std::map<std::string, score_result_t> by_scorer;
  for (const auto& r : ResultsFor(21)) by_scorer[r.scorer_id] = r;
  ASSERT_EQ(by_scorer.size(), 3u);
  for (const auto& [id, r] : by_scorer)
    ASSERT_EQ(r.status, score_result_t::STATUS_OK) << id << ": " << r.error;
  const auto& s = by_scorer["single"];
  std::vector<float> merged(views.size(), std::numeric_limits<float>::quiet_NaN());
  for (const char* id : {"shard0", "shard1"}) {
    const auto& r = by_scorer[id];
    EXPECT_EQ(r.num_shards, 2);
    for (int i = 0; i < r.num_views; ++i) {
      EXPECT_EQ(r.view_indices[i] % 2, r.shard_index);
      merged[r.view_indices[i]] = r.gains[i];
    }
  }
  EXPECT_EQ(by_scorer["shard0"].num_views + by_scorer["shard1"].num_views, s.num_views);
  for (size_t v = 0; v < views.size(); ++v) EXPECT_EQ(merged[v], s.gains[v]) << "view " << v;
}

TEST_F(ScorerServiceTest, ShardsKeepEachViewpointsRollsTogetherSoRollSharingMergesExactly) {
  ScorerService single(bus_, system_.channels, Params(0, 1), "single");
  ScorerService shard0(bus_, system_.channels, Params(0, 3), "shard0");
  ScorerService shard1(bus_, system_.channels, Params(1, 3), "shard1");
  ScorerService shard2(bus_, system_.channels, Params(2, 3), "shard2");
  PublishScene();
  // Eight viewpoints with all eight rolls each: roll groups of eight.
  std::vector<View> views;
  const auto candidates = SampleViewSphere(kPoi, 0, ViewSphereParams());
  for (size_t c = 8 * 40; c < 8 * 48; ++c) views.push_back({candidates[c].X_WC, kPoi, 1.5});
  bus_.Publish(system_.channels.score_request, MakeRequest(31, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return ResultsFor(31).size() == 4; }));
  std::map<std::string, score_result_t> by_scorer;
  for (const auto& r : ResultsFor(31)) by_scorer[r.scorer_id] = r;
  const auto& s = by_scorer["single"];
  ASSERT_EQ(s.status, score_result_t::STATUS_OK) << s.error;
  std::vector<float> merged(views.size(), std::numeric_limits<float>::quiet_NaN());
  int answered = 0;
  for (const char* id : {"shard0", "shard1", "shard2"}) {
    const auto& r = by_scorer[id];
    ASSERT_EQ(r.status, score_result_t::STATUS_OK) << id << ": " << r.error;
    EXPECT_EQ(r.num_views % 8, 0) << id << ": a viewpoint's rolls were split";
    for (int i = 0; i < r.num_views; ++i) merged[r.view_indices[i]] = r.gains[i];
    answered += r.num_views;
  }
  EXPECT_EQ(answered, s.num_views);
  for (size_t v = 0; v < views.size(); ++v) EXPECT_EQ(merged[v], s.gains[v]) << "view " << v;
}

#ifdef FRONTEL_SCORER_TEST_GL
// Built into scorer_service_gl_test (label gl) only: needs EGL.
constexpr double kGlGainTolerance =
    0.01;  // relative, gl vs cpu per view (GlSplatter tests hold it per pixel)

TEST_F(ScorerServiceTest, GlBackendAgreesWithTheCpuAndUploadsOncePerMapVersion) {
  ScorerParams params = Params(0, 1);
  params.backend = "gl";
  ScorerService scorer(bus_, system_.channels, params, "scorer-gl");
  EXPECT_EQ(scorer.backend(), "gl");
  const map::MapStore reference = PublishScene();
  const std::vector<View> views = TestViews();
  bus_.Publish(system_.channels.score_request, MakeRequest(31, views, 1));
  bus_.Publish(system_.channels.score_request, MakeRequest(32, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return !ResultsFor(31).empty() && !ResultsFor(32).empty(); }));
  const score_result_t r = ResultsFor(31).front(), again = ResultsFor(32).front();
  ASSERT_EQ(r.status, score_result_t::STATUS_OK) << r.error;
  EXPECT_EQ(r.backend, "gl");
  ASSERT_EQ(r.num_views, static_cast<int32_t>(views.size()));
  const CpuSplatter splatter(test::QuarterCamera(), 2);
  const std::vector<float> expected = splatter.Score(DisksOf(reference), views);
  for (int i = 0; i < r.num_views; ++i) {
    EXPECT_NEAR(r.gains[i], expected[i], kGlGainTolerance * expected[i] + 1e-7) << "view " << i;
    EXPECT_EQ(again.gains[i], r.gains[i]) << "view " << i;
  }
  const auto phases = [](const score_result_t& x) {
    std::map<std::string, float> p;
    for (int i = 0; i < x.num_phases; ++i) p[x.phase_names[i]] = x.phase_seconds[i];
    return p;
  };
  for (const char* name : {"sync", "upload", "render", "reduce", "download"}) {
    EXPECT_TRUE(phases(r).count(name)) << name;
  }
  EXPECT_GT(phases(r)["upload"], 0.0f);
  EXPECT_EQ(phases(again)["upload"], 0.0f) << "same map: no second upload";
  EXPECT_GT(scorer.counters().blocks_culled, 0);
}

TEST_F(ScorerServiceTest, AutoBackendTakesTheCpuOnASoftwareRenderer) {
  ScorerParams params = Params(0, 1);
  params.backend = "auto";
  ScorerService scorer(bus_, system_.channels, params, "scorer-auto");
  // On llvmpipe (CI, development machines) auto is cpu; on a GPU machine gl.
  EXPECT_TRUE(scorer.backend() == "cpu" || scorer.backend() == "gl") << scorer.backend();
  if (scorer.backend() == "cpu") {
    EXPECT_NE(scorer.backend_description().find("cpu"), std::string::npos);
  }
  std::printf("backend auto -> %s (%s)\n", scorer.backend().c_str(), scorer.backend_description().c_str());
}
#endif

TEST_F(ScorerServiceTest, AMapVersionThatNeverComesFails) {
  ScorerService scorer(bus_, system_.channels, Params(0, 1), "scorer");
  PublishScene();
  bus_.Publish(system_.channels.score_request, MakeRequest(31, TestViews(), 100));
  ASSERT_TRUE(SpinUntil([&] { return !ResultsFor(31).empty(); }));
  const auto r = ResultsFor(31).front();
  EXPECT_EQ(r.status, score_result_t::STATUS_FAILED);
  EXPECT_NE(r.error.find("map version 100 not reached"), std::string::npos) << r.error;
  EXPECT_EQ(r.num_views, 0);
  EXPECT_EQ(scorer.counters().failed, 1);
  EXPECT_EQ(scorer.pending(), 0u);
}

TEST_F(ScorerServiceTest, MalformedRequestsAreRejectedWithTheReason) {
  ScorerService scorer(bus_, system_.channels, Params(0, 1), "scorer");
  PublishScene();
  const std::vector<View> views = TestViews();

  score_request_t short_arrays = MakeRequest(41, views, 1);
  short_arrays.volume_size_m
      .pop_back();  // num_views disagrees (only in process: LCM decodes num_views entries)
  score_request_t nan_pose = MakeRequest(42, views, 1);
  nan_pose.X_WC[3].position[1] = std::numeric_limits<double>::quiet_NaN();
  score_request_t bad_camera = MakeRequest(43, views, 1);
  bad_camera.intrinsics.fx = 0;
  score_request_t bad_volume = MakeRequest(44, views, 1);
  bad_volume.volume_size_m[0] = -1;
  score_request_t rcp = MakeRequest(45, views, 1);
  rcp.method = score_request_t::METHOD_RCP;
  score_request_t oracle = MakeRequest(47, views, 1);
  oracle.method = score_request_t::METHOD_ORACLE;
  score_request_t unknown = MakeRequest(48, views, 1);
  unknown.method = 99;
  // Through the scorer's handler directly for the one LCM cannot carry, on the bus for the rest.
  EXPECT_NE(ScorerService::Validate(short_arrays, 1000).find("disagrees"), std::string::npos);
  for (const auto* r : {&nan_pose, &bad_camera, &bad_volume, &rcp, &oracle, &unknown})
    bus_.Publish(system_.channels.score_request, *r);
  ASSERT_TRUE(SpinUntil([&] {
    return ResultsFor(42).size() + ResultsFor(43).size() + ResultsFor(44).size() + ResultsFor(48).size() == 4;
  }));
  bus_.SpinFor(0.1);
  const std::map<int64_t, std::string> reasons = {
      {42, "view 3: bad X_WC"}, {43, "bad intrinsics"}, {44, "view 0: volume_size_m"}, {48, "unknown method 99"}};
  for (const auto& [id, reason] : reasons) {
    const auto r = ResultsFor(id).front();
    EXPECT_EQ(r.status, score_result_t::STATUS_REJECTED) << id;
    EXPECT_NE(r.error.find(reason), std::string::npos) << id << ": " << r.error;
  }
  EXPECT_TRUE(ResultsFor(45).empty()) << "RCP is frontel-tsdf's";
  EXPECT_TRUE(ResultsFor(47).empty()) << "the oracle is frontel-eval's";
  EXPECT_EQ(scorer.counters().rejected, 4);
  EXPECT_EQ(scorer.counters().ignored, 2);
  EXPECT_EQ(scorer.counters().answered, 0);

  // A well-formed request still works after them.
  bus_.Publish(system_.channels.score_request, MakeRequest(46, views, 1));
  ASSERT_TRUE(SpinUntil([&] { return !ResultsFor(46).empty(); }));
  EXPECT_EQ(ResultsFor(46).front().status, score_result_t::STATUS_OK);
}

TEST(ScorerParams, ShardIndexMustBeBelowNumShards) {
  ScorerParams p;
  p.shard_index = 2;
  p.num_shards = 2;
  EXPECT_THROW(p.Check(), std::invalid_argument);
  EXPECT_NO_THROW(ScorerParams().Check());
}

TEST(ScorerParams, TheSystemConfigSectionLoads) {
  const SystemConfig system = SystemConfig::LoadFile(frontel::test::SourceDir() + "/config/system.yaml");
  const auto p = system.ServiceParams<ScorerParams>("frontel-scorer");
  EXPECT_EQ(p.num_shards, 1);
  EXPECT_EQ(p.backend, "cpu");
}

}  // namespace
}  // namespace frontel::scorer
