// frontel-scorer report-renders on memq:// with a real map server: TASK_STATUS
// as the executive publishes it brings map_<i>.png (the map at the version
// holding view i) and view_<i>_oij.png (the chosen view's o_ij on the map it
// was scored on); a picture whose map version has passed is left out and
// counted, never drawn from another map; a bad target is refused and counted.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "frontel/bus/bus.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/bus/map_codec.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/map/map_node.h"
#include "frontel/map/map_service.h"
#include "services/scorer/service/render_follower.h"

namespace frontel::scorer {
namespace {

namespace fs = std::filesystem;
constexpr double kBlockSizeM = 0.25;
const Eigen::Vector3d kPoi(0.8, 0.0, 0.8);

class RenderFollowerTest : public ::testing::Test {
 protected:
  RenderFollowerTest()
      : bus_("memq://"), map_service_(MapParams()), server_(bus_, system_, map_service_, "map") {
    bus_.AddTimer(0.005, [this] { server_.Pump(); });
    bus_.Subscribe<map_status_t>(system_.channels.map_status,
                                 [this](const map_status_t& s, const MessageInfo&) {
                                   map_version_ = std::max(map_version_, s.map_version);
                                   for (int i = 0; i < s.num_applied; ++i)
                                     applied_[s.applied_delta_ids[i]] = s.applied_versions[i];
                                 });
    dir_ = testing::TempDir() + "/render_follower_test/" +
           testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    ScorerParams params;
    params.report_renders.map_width = 96;
    params.report_renders.map_height = 72;
    follower_ = std::make_unique<RenderFollower>(bus_, system_.channels, params, dir_, "renders-test");
  }

  static map::MapParams MapParams() {
    map::MapParams p;
    p.block_size_m = kBlockSizeM;
    p.snapshot_dir = "";
    p.status_period_s = 0.1;
    p.wire_layout = "float32";
    return p;
  }

  /// Adds a square of facing-up disks of edge `edge_m` centred on `center`
  /// (frontels or surfels, 1 cm apart) and returns the map version holding it.
  int64_t AddSquare(const Eigen::Vector3d& center, double edge_m, bool frontels) {
    map::MapDelta d;
    d.source = "test";
    d.delta_id = ++delta_id_;
    const int n = static_cast<int>(edge_m / 0.01);
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; j <= n; ++j) {
        map::Element e;
        e.position_W =
            (center + Eigen::Vector3d(-edge_m / 2 + 0.01 * i, -edge_m / 2 + 0.01 * j, 0)).cast<float>();
        e.normal_W = Eigen::Vector3f::UnitZ();
        e.radius_m = 0.009f;
        (frontels ? d.frontels : d.surfels).push_back(e);
      }
    }
    for (const auto& c :
         map::EncodeDelta(d, kBlockSizeM, map_block_t::LAYOUT_FLOAT32, 64 * 1024, NowUtime())) {
      bus_.Publish(system_.channels.map_delta, c);
    }
    EXPECT_TRUE(bus_.SpinUntil([&] { return applied_.count(d.delta_id) > 0; }, 5.0))
        << "the map did not apply the delta";
    return applied_[d.delta_id];
  }

  task_status_t Status(int iteration, int64_t map_version) const {
    task_status_t s{};
    s.utime = NowUtime();
    s.task_id = "render_test";
    s.state = task_status_t::STATE_SCORING;
    s.iteration = iteration;
    s.max_iterations = 10;
    poi_t poi{};
    poi.name = "table";
    for (int i = 0; i < 3; ++i) poi.center_W[i] = kPoi[i];
    poi.radius_m = 0.2;
    s.pois = {poi};
    s.num_pois = 1;
    s.map_version = map_version;
    s.target_X_WC = PoseToLcm(Eigen::Isometry3d::Identity());
    return s;
  }

  /// The view of iteration + 1: straight down at the POI from 0.8 m above it.
  task_status_t Target(int iteration, int64_t shown_version, int64_t scored_version, int32_t view) const {
    task_status_t s = Status(iteration, shown_version);
    s.state = task_status_t::STATE_MOVING;
    s.has_target = true;
    s.target_view = view;
    s.target_poi = "table";
    s.target_gain = 0.25f;
    Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
    X_WC.linear() << 1, 0, 0, 0, -1, 0, 0, 0, -1;  // z down, x along W's x
    X_WC.translation() = kPoi + Eigen::Vector3d(0, 0, 0.8);
    s.target_X_WC = PoseToLcm(X_WC);
    PinholeCamera camera;
    camera.width = 64;
    camera.height = 48;
    camera.fx = camera.fy = 60;
    camera.cx = 31.5;
    camera.cy = 23.5;
    camera.min_range_m = 0.3;
    camera.max_range_m = 3.0;
    s.target_intrinsics = CameraToLcm(camera);
    for (int i = 0; i < 3; ++i) s.target_volume_center_W[i] = kPoi[i];
    s.target_volume_size_m = 1.0f;
    s.target_map_version = scored_version;
    return s;
  }

  void Send(const task_status_t& s) { bus_.Publish(system_.channels.task_status, s); }

  bool WaitFor(const std::function<bool(const RenderFollowerCounters&)>& done) {
    return bus_.SpinUntil([&] { return done(follower_->counters()); }, 10.0);
  }

  SystemConfig system_;
  Bus bus_;
  map::MapService map_service_;
  map::MapServerNode server_;
  std::unique_ptr<RenderFollower> follower_;
  std::string dir_;
  int64_t map_version_ = -1;
  std::map<int64_t, int64_t> applied_;  // delta id -> map version
  int64_t delta_id_ = 0;
};

/// Pixels of a BGR picture: surfel grey (b = g = r, not white), frontel orange (r > g > b).
struct MapPixels {
  int grey = 0, orange = 0;
};
MapPixels CountMap(const std::string& file) {
  const cv::Mat img = cv::imread(file, cv::IMREAD_COLOR);
  MapPixels n;
  if (img.empty()) {
    ADD_FAILURE() << "cannot read " << file;
    return n;
  }
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const cv::Vec3b p = img.at<cv::Vec3b>(v, u);
      if (p[0] == p[1] && p[1] == p[2] && p[0] != 255) ++n.grey;
      if (p[2] > p[1] && p[1] > p[0]) ++n.orange;
    }
  }
  return n;
}

TEST_F(RenderFollowerTest, WritesTheMapAfterEachViewAndTheChosenViewsOijOnTheMapItWasScoredOn) {
  // A table top of surfels around the POI with frontels on its middle, and
  // frontels far from the POI (the edges of the seen space: left out of the map picture).
  AddSquare(kPoi - Eigen::Vector3d(0, 0, 0.05), 0.5, false);
  AddSquare(kPoi - Eigen::Vector3d(0, 0, 0.04), 0.1, true);
  const int64_t v0 = AddSquare(kPoi + Eigen::Vector3d(0, 1.5, -0.05), 0.2, true);

  Send(Status(0, v0));
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.maps_written == 1; })) << "no map_0.png";
  const MapPixels map0 = CountMap(dir_ + "/map_0.png");
  EXPECT_GT(map0.grey, 100) << "the surfels";
  EXPECT_GT(map0.orange, 10) << "the frontels near the POI";

  // View 1, scored on v0: o_ij looking straight down, frontels in the middle, surfels around.
  Send(Target(0, v0, v0, 17));
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.views_written == 1; })) << "no view_1_oij.png";
  {
    const cv::Mat oij = cv::imread(dir_ + "/view_1_oij.png", cv::IMREAD_COLOR);
    ASSERT_EQ(oij.cols, 64);
    ASSERT_EQ(oij.rows, 48);
    const cv::Vec3b centre = oij.at<cv::Vec3b>(24, 32), edge = oij.at<cv::Vec3b>(24, 20);
    EXPECT_GT(centre[2], centre[0]) << "a frontel (red to yellow) where the camera looks";
    EXPECT_GT(edge[0], edge[2]) << "a surfel (blue) off the middle";
  }
  // The same target again draws nothing new; a refused trajectory's next
  // candidate for view 1 replaces the picture. Its predicted volume of 1 cm
  // at the POI holds none of the disks: o_ij is 0 (black) everywhere.
  Send(Target(0, v0, v0, 17));
  bus_.SpinFor(0.3);
  EXPECT_EQ(follower_->counters().views_written, 1);
  task_status_t next = Target(0, v0, v0, 18);
  next.target_volume_size_m = 0.01f;
  Send(next);
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.views_written == 2; }));
  {
    const cv::Mat oij = cv::imread(dir_ + "/view_1_oij.png", cv::IMREAD_GRAYSCALE);
    EXPECT_EQ(cv::countNonZero(oij), 0) << "disks outside the predicted volume write 0";
  }

  // View 1 taken: the map grows (surfels beside the table top).
  const int64_t v1 = AddSquare(kPoi + Eigen::Vector3d(0.2, 0.2, 0.0), 0.15, false);
  Send(Status(1, v1));
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.maps_written == 2; })) << "no map_1.png";
  EXPECT_GT(CountMap(dir_ + "/map_1.png").grey, map0.grey) << "the new surfels";

  // A target scored on v0 while the map holds v1: left out, not drawn from v1.
  Send(Target(1, v1, v0, 5));
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.missed == 1; }));
  EXPECT_FALSE(fs::exists(dir_ + "/view_2_oij.png"));
  // A target the follower cannot draw (no pixels): refused and counted.
  task_status_t bad = Target(1, v1, v1, 6);
  bad.target_intrinsics.width = 0;
  Send(bad);
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.failed == 1; }));
  EXPECT_FALSE(fs::exists(dir_ + "/view_2_oij.png"));
  EXPECT_EQ(follower_->counters().maps_written, 2);

  std::ifstream in(dir_ + "/renders.md");
  std::stringstream md;
  md << in.rdbuf();
  for (const char* needle : {"# Renders of task render_test", "](map_0.png)", "](view_1_oij.png)",
                             "](map_1.png)", "candidate 18", "## View 2"}) {
    EXPECT_NE(md.str().find(needle), std::string::npos) << needle << " in\n" << md.str();
  }
}

TEST_F(RenderFollowerTest, AMapVersionThatHasPassedIsLeftOut) {
  const int64_t v0 = AddSquare(kPoi, 0.2, false);
  AddSquare(kPoi + Eigen::Vector3d(0.3, 0, 0), 0.1, false);
  ASSERT_TRUE(
      bus_.SpinUntil([&] { return follower_->sync().client().synced_version() == map_version_; }, 5.0));
  Send(Status(0, v0));  // the follower came too late for the map after the first view
  ASSERT_TRUE(WaitFor([](const auto& c) { return c.missed == 1; }));
  EXPECT_EQ(follower_->counters().maps_written, 0);
  EXPECT_FALSE(fs::exists(dir_ + "/map_0.png"));
  // Told again (TASK_STATUS comes at 1 Hz), it does not count it twice.
  Send(Status(0, v0));
  bus_.SpinFor(0.3);
  EXPECT_EQ(follower_->counters().missed, 1);
}

}  // namespace
}  // namespace frontel::scorer
