// frontel-eval's figures on cases with known answers: a plane seen half, a
// face no view shows, points acquired before POI_INIT, a point 6 mm off, the
// oracle's gain (true points a view shows that G has not acquired), a later
// station's POI_INIT adding its POIs with their own T, truth and G.

#include <gtest/gtest.h>

#include <algorithm>
#include <memory>

#include "frontel/eval/evaluator.h"
#include "frontel/eval/metrics.h"

namespace frontel::eval {
namespace {

// Points on the plane z = 0 every `step` over [0, 1) x [0, 1).
std::vector<Eigen::Vector3f> PlaneGrid(double step, double x_max = 1.0) {
  std::vector<Eigen::Vector3f> points;
  for (double x = 0; x < x_max - 1e-9; x += step) {
    for (double y = 0; y < 1.0 - 1e-9; y += step) points.emplace_back(x, y, 0);
  }
  return points;
}

CountGrid UnitBoxGrid(const std::vector<Eigen::Vector3f>& points) {
  CountGrid grid(Eigen::AlignedBox3d(Eigen::Vector3d(-0.1, -0.1, -0.01), Eigen::Vector3d(1.1, 1.1, 0.01)),
                 0.002);
  for (const auto& p : points) grid.Add(p);
  grid.Finish();
  return grid;
}

TEST(PaperMetric, APlaneHalfAcquiredIsHalfComplete) {
  const auto T = PlaneGrid(0.1);                         // 100 points
  const CountGrid G = UnitBoxGrid(PlaneGrid(0.1, 0.5));  // the 50 with x < 0.5
  const PaperFigures f = SummariseQualities(Qualities(T, G, 0.02), G.size());
  EXPECT_EQ(f.t_points, 100);
  EXPECT_EQ(f.g_points, 50);
  EXPECT_DOUBLE_EQ(f.completeness, 0.5);
  EXPECT_DOUBLE_EQ(f.mean_quality, 0.5);
  EXPECT_DOUBLE_EQ(f.std_quality, 0.5);
}

TEST(PaperMetric, QtCountsThePointsCloserThanTheRadius) {
  // Counted by their 2 mm cell centres: clear of the 2 cm boundary either way.
  const CountGrid G = UnitBoxGrid(
      {{0.515f, 0.5f, 0}, {0.5f, 0.482f, 0}, {0.5f, 0.5f, 0.0f}, {0.5f, 0.525f, 0}, {0.476f, 0.5f, 0}});
  const auto q = Qualities({Eigen::Vector3f(0.5f, 0.5f, 0)}, G, 0.02);
  EXPECT_EQ(q, (std::vector<int64_t>{3})) << "1.5 cm, 1.8 cm and 0 in; 2.5 cm and 2.4 cm out";
  const PaperFigures f = SummariseQualities({0, 3, 3, 0}, 5);
  EXPECT_DOUBLE_EQ(f.completeness, 0.5);
  EXPECT_DOUBLE_EQ(f.mean_quality, 1.5);
  EXPECT_DOUBLE_EQ(f.std_quality, 1.5);
}

TEST(CountGrid, CountsWhatABruteForceCountsAwayFromTheBoundary) {
  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < 2000; ++i) {  // a fixed pseudo-random cloud
    const float a = static_cast<float>((i * 7919) % 1000) / 1000.0f,
                b = static_cast<float>((i * 104729) % 997) / 997.0f;
    points.emplace_back(0.4f + 0.2f * a, 0.4f + 0.2f * b, 0.0f);
  }
  const CountGrid grid = UnitBoxGrid(points);
  const Eigen::Vector3f t(0.5f, 0.5f, 0);
  int64_t inner = 0, outer = 0;  // surely in (< r - cell) and possibly in (< r + cell)
  for (const auto& p : points) {
    const double d = (p - t).norm();
    inner += d < 0.02 - 0.0018;
    outer += d < 0.02 + 0.0018;
  }
  const int64_t n = grid.CountWithin(t, 0.02);
  EXPECT_GE(n, inner);
  EXPECT_LE(n, outer);
  EXPECT_GT(inner, 20);
}

TEST(TruthMetric, APointSixMillimetresOffIsNotAccurate) {
  const auto truth = PlaneGrid(0.002, 0.1);
  PointGrid truth_near(0.005), truth_far(0.02);
  for (const auto& t : truth) {
    truth_near.Add(t);
    truth_far.Add(t);
  }
  const std::vector<Eigen::Vector3f> acquired = {{0.05f, 0.05f, 0.006f}, {0.05f, 0.05f, 0.004f}};
  PointGrid G(0.02);
  for (const auto& g : acquired) G.Add(g);
  const TruthFigures f = TruthMetric(truth, std::vector<bool>(truth.size(), true), G, acquired, truth_near,
                                     truth_far, TruthRadii{});
  EXPECT_EQ(f.acquired_points, 2);
  EXPECT_DOUBLE_EQ(f.accuracy, 0.5) << "6 mm off is not within 5 mm; 4 mm is";
  EXPECT_NEAR(f.mean_distance_m, 0.005, 1e-6);
}

// A centred pinhole camera of width x height pixels, focal length f, range 0.1-5 m.
PinholeCamera Camera(int width, int height, double f) {
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = f;
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  camera.min_range_m = 0.1;
  camera.max_range_m = 5;
  return camera;
}

TEST(Observable, AFaceHiddenFromEveryViewIsExcluded) {
  const PinholeCamera camera = Camera(64, 48, 50);
  // A camera 1 m above the plane z = 0 looking down; the plane hides z = -0.05.
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  X_WC.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  X_WC.translation() = Eigen::Vector3d(0, 0, 1);
  const DepthRender plane = [&](const Eigen::Isometry3d&) {
    return cv::Mat(camera.height, camera.width, CV_32FC1, cv::Scalar(1.0f));
  };
  const std::vector<Eigen::Vector3f> truth = {{0, 0, 0}, {0.1f, 0.1f, 0}, {0, 0, -0.05f}, {5, 0, 0}};
  const auto seen = Observable(truth, {X_WC}, camera, plane, 0.01);
  EXPECT_EQ(seen, (std::vector<bool>{true, true, false, false})) << "under the plane, or outside the image";
}

TEST(Visibility, EachViewShowsItsOwnPointsAndTheOracleCountsTheOnesNotYetAcquired) {
  const PinholeCamera camera = Camera(64, 48, 50);
  // Two cameras 1 m above z = 0 looking down, one over x = 0 and one over x = 3:
  // each sees the points below it only (the image spans about +-0.6 m).
  Eigen::Isometry3d a = Eigen::Isometry3d::Identity();
  a.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
  a.translation() = Eigen::Vector3d(0, 0, 1);
  Eigen::Isometry3d b = a, inside = a;
  b.translation() = Eigen::Vector3d(3, 0, 1);
  const DepthRender plane = [&](const Eigen::Isometry3d&) {
    return cv::Mat(camera.height, camera.width, CV_32FC1, cv::Scalar(1.0f));
  };
  // The last point lies 7 mm under the plane: shown within 1 cm, not within 5 mm.
  const std::vector<Eigen::Vector3f> truth = {{0, 0, 0}, {0.1f, 0, 0}, {3, 0, 0}, {0, 0, -0.05f}, {0.2f, 0, -0.007f}};
  const auto both = ComputeVisibility(truth, {a, b, inside}, camera, plane, {0.01, 0.005}, {false, false, true});
  ASSERT_EQ(both.size(), 2u);
  EXPECT_TRUE(both[0].Shows(0, 4));
  EXPECT_FALSE(both[1].Shows(0, 4)) << "7 mm behind the surface: not within 5 mm";
  EXPECT_TRUE(both[1].Shows(0, 0));
  const Visibility& v = both[0];
  ASSERT_EQ(v.views(), 3u);
  EXPECT_TRUE(v.Shows(0, 0) && v.Shows(0, 1) && !v.Shows(0, 2) && !v.Shows(0, 3));
  EXPECT_TRUE(!v.Shows(1, 0) && !v.Shows(1, 1) && v.Shows(1, 2) && !v.Shows(1, 3));
  EXPECT_FALSE(v.Shows(2, 0)) << "a skipped view shows nothing";
  EXPECT_EQ(v.Union(), (std::vector<bool>{true, true, true, false, true}));
  EXPECT_EQ(v.Union(), Observable(truth, {a, b}, camera, plane, 0.01));
  const std::vector<bool> acquired = {true, false, false, false, false};
  EXPECT_EQ(v.CountShownNotIn(0, acquired), 2);
  EXPECT_EQ(both[1].CountShownNotIn(0, acquired), 1);
  EXPECT_EQ(v.CountShownNotIn(1, acquired), 1);
  EXPECT_EQ(v.CountShownNotIn(0, {true, true, false, false, true}), 0);
  EXPECT_THROW(v.CountShownNotIn(3, acquired), std::invalid_argument);
}

sim::Scene PlaneScene() {
  // The square z = 1, |x|, |y| <= 0.5, facing the camera at the origin.
  sim::SceneObject plane;
  plane.name = "plane";
  plane.mesh.vertices = {{-0.5f, -0.5f, 1}, {0.5f, -0.5f, 1}, {0.5f, 0.5f, 1}, {-0.5f, 0.5f, 1}};
  plane.mesh.triangles = {{0, 2, 1}, {0, 3, 2}};
  sim::Scene scene;
  scene.objects.push_back(plane);
  return scene;
}

TEST(Evaluator, ViewsFromInsideAnObjectAreNotPossible) {
  Evaluator eval(PlaneScene(), EvalParams{});  // the plane's box: |x|, |y| <= 0.5 at z = 1
  Eigen::Isometry3d outside = Eigen::Isometry3d::Identity(), inside = Eigen::Isometry3d::Identity();
  inside.translation() = Eigen::Vector3d(0.1, 0.1, 1.0);
  const auto possible = eval.PossibleViews({outside, inside});
  ASSERT_EQ(possible.size(), 1u);
  EXPECT_TRUE(possible[0].isApprox(outside));
}

TEST(Evaluator, APlaneSeenHalfAfterPoiInitIsHalfCompleteAndTheScanDoesNotCount) {
  const PinholeCamera camera = Camera(320, 240, 262.5);
  const Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();  // looking along +z at the plane
  const cv::Mat full(camera.height, camera.width, CV_32FC1, cv::Scalar(1.0f));
  cv::Mat half = full.clone();
  half.colRange(0, camera.width / 2).setTo(0);  // x < 0 not seen

  EvalParams params;
  params.truth_spacing_m = 0.004;
  Evaluator eval(PlaneScene(), params);
  eval.OnDepthFrame(full, camera, X_WC, true, 10);    // no OBSERVE open: not counted
  eval.OnObserve(1, 1, 100);                          // the scan: one frame after t = 100
  eval.OnDepthFrame(full, camera, X_WC, true, 50);    // before after_utime
  eval.OnDepthFrame(full, camera, X_WC, false, 150);  // not at rest
  eval.OnDepthFrame(full, camera, X_WC, true, 200);   // T: the whole plane
  eval.OnDepthFrame(half, camera, X_WC, true, 210);   // past num_frames
  eval.OnObserveAck(1, true);
  eval.OnPoiInit({Poi{"p", Eigen::Vector3d(0, 0, 1), 0.2}});
  eval.OnObserve(2, 1, 300);  // the first view: G sees half of it
  eval.OnObserve(2, 1, 300);  // a retry changes nothing
  eval.OnDepthFrame(half, camera, X_WC, true, 400);
  eval.OnDepthFrame(full, camera, X_WC, true, 410);  // past num_frames
  eval.OnObserveAck(2, true);
  eval.OnObserveAck(2, true);
  EXPECT_TRUE(eval.records().empty()) << "waits for the observability";
  const auto shown = Observable(
      eval.truth(), {X_WC}, camera, [&](const Eigen::Isometry3d&) { return full; }, 0.01);
  eval.SetObservable(shown);
  ASSERT_EQ(eval.records().size(), 1u);
  const ViewRecord& r = eval.records()[0];
  EXPECT_TRUE(r.observability_known);
  EXPECT_EQ(r.frames_scan, 1);
  EXPECT_EQ(r.frames_nbv, 1);
  EXPECT_GT(r.truth.truth_points, 5000);
  EXPECT_EQ(r.truth.observable_points, r.truth.truth_points);
  // Half the disk, plus the band within the radius of the cut (5 mm: 1.6 %; 2 cm: 6.4 %).
  EXPECT_NEAR(r.truth.completeness_near, 0.5 + 0.016, 0.02);
  EXPECT_NEAR(r.truth.completeness_far, 0.5 + 0.064, 0.02);
  EXPECT_NEAR(r.paper.completeness, 0.5 + 0.064, 0.02);
  EXPECT_GT(r.truth.accuracy, 0.99) << "noise-free points on the true plane";
  ASSERT_EQ(r.pois.size(), 1u);
  EXPECT_DOUBLE_EQ(r.pois[0].truth.completeness_near, r.truth.completeness_near);

  // The oracle's "acquired": the true points with a G point within 5 mm, the
  // same share as the 5 mm completeness; the scan's frames do not count.
  const std::vector<bool>& acquired = eval.AcquiredTruth();
  ASSERT_EQ(acquired.size(), eval.truth().size());
  const double share = static_cast<double>(std::count(acquired.begin(), acquired.end(), true)) /
                       static_cast<double>(acquired.size());
  EXPECT_DOUBLE_EQ(share, r.truth.completeness_near);
  Visibility full_view(eval.truth().size(), 1);
  for (size_t i = 0; i < eval.truth().size(); ++i) full_view.Set(0, i);
  const int64_t gain = full_view.CountShownNotIn(0, acquired);
  EXPECT_EQ(gain, static_cast<int64_t>(std::count(acquired.begin(), acquired.end(), false)));
  EXPECT_NEAR(static_cast<double>(gain) / static_cast<double>(acquired.size()), 0.5 - 0.016, 0.02);
  // A second view that sees the rest: nothing is left to gain.
  eval.OnObserve(3, 1, 500);
  eval.OnDepthFrame(full, camera, X_WC, true, 600);
  eval.OnObserveAck(3, true);
  EXPECT_EQ(full_view.CountShownNotIn(0, eval.AcquiredTruth()), 0);

  // A failed executive is respawned and resumes: FAILED does not end the
  // evaluation, the next view still counts; DONE ends it.
  eval.OnTaskState(Evaluator::TaskState::kFailed);
  EXPECT_FALSE(eval.done());
  const size_t records = eval.records().size();
  eval.OnObserve(4, 1, 700);
  eval.OnDepthFrame(full, camera, X_WC, true, 800);
  eval.OnObserveAck(4, true);
  EXPECT_GT(eval.records().size(), records) << "the view after a FAILED was not evaluated";
  eval.OnTaskState(Evaluator::TaskState::kDone);
  EXPECT_TRUE(eval.done());
}

// Views computed late (all three once the observability is known) give the
// figures of views computed at once: each counts only its own prefix of G
// (the evaluator keeps which true points G covers from view to view), and
// the completeness rises with what each view adds: the POI's disk left of
// x = -r/2, 0 and r/2.
TEST(Evaluator, ViewsComputedLateGiveTheFiguresOfViewsComputedAtOnce) {
  const PinholeCamera camera = Camera(320, 240, 262.5);
  const Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  const cv::Mat full(camera.height, camera.width, CV_32FC1, cv::Scalar(1.0f));
  // View v sees the plane left of x = (v - 2) r / 2 (r = 0.2, depth 1: column 160 + 262.5 x).
  auto seen = [&](int v) {
    cv::Mat m = full.clone();
    m.colRange(std::vector<int>{134, 160, 186}[static_cast<size_t>(v - 1)], camera.width).setTo(0);
    return m;
  };
  EvalParams params;
  params.truth_spacing_m = 0.004;
  auto run = [&](bool observability_first) {
    auto eval = std::make_unique<Evaluator>(PlaneScene(), params);
    eval->OnObserve(1, 1, 100);
    eval->OnDepthFrame(full, camera, X_WC, true, 200);  // the scan
    eval->OnObserveAck(1, true);
    eval->OnPoiInit({Poi{"p", Eigen::Vector3d(0, 0, 1), 0.2}});
    const auto shown = Observable(
        eval->truth(), {X_WC}, camera, [&](const Eigen::Isometry3d&) { return full; }, 0.01);
    if (observability_first) eval->SetObservable(shown);
    for (int v = 1; v <= 3; ++v) {
      eval->OnObserve(1 + v, 1, 100 + 200 * v);
      eval->OnDepthFrame(seen(v), camera, X_WC, true, 200 + 200 * v);
      eval->OnObserveAck(1 + v, true);
      EXPECT_EQ(eval->records().size(), observability_first ? static_cast<size_t>(v) : 0u);
    }
    if (!observability_first) eval->SetObservable(shown);
    return eval;
  };
  const auto at_once = run(true), late = run(false);
  ASSERT_EQ(late->records().size(), 3u);
  ASSERT_EQ(at_once->records().size(), 3u);
  for (size_t v = 0; v < 3; ++v) {
    SCOPED_TRACE(v);
    const ViewRecord &a = at_once->records()[v], &b = late->records()[v];
    EXPECT_EQ(a.truth.completeness_near, b.truth.completeness_near);
    EXPECT_EQ(a.truth.completeness_far, b.truth.completeness_far);
    EXPECT_EQ(a.truth.accuracy, b.truth.accuracy);
    EXPECT_EQ(a.paper.completeness, b.paper.completeness);
    EXPECT_EQ(a.paper.mean_quality, b.paper.mean_quality);
    // The disk's share left of the cut (a segment: (θ - sin θ) / 2π), plus the 5 mm band beside it.
    const double share = std::vector<double>{0.196, 0.5, 0.804}[v];
    EXPECT_NEAR(b.truth.completeness_near, share, 0.03);
  }
  EXPECT_EQ(late->AcquiredTruth(), at_once->AcquiredTruth());
}

TEST(Evaluator, ALaterStationsPoiInitAddsItsPoisWithTheirOwnScan) {
  const PinholeCamera camera = Camera(320, 240, 262.5);
  const Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
  const cv::Mat full(camera.height, camera.width, CV_32FC1, cv::Scalar(1.0f));
  cv::Mat left = full.clone(), right = full.clone();
  left.colRange(camera.width / 2, camera.width).setTo(0);  // only x < 0
  right.colRange(0, camera.width / 2).setTo(0);            // only x > 0
  sim::Scene scene = PlaneScene();
  const Poi p1{"p1", Eigen::Vector3d(-0.25, 0, 1), 0.15}, p2{"p2", Eigen::Vector3d(0.25, 0, 1), 0.15};
  scene.pois = {p1, p2};
  EvalParams params;
  params.truth_spacing_m = 0.004;
  Evaluator eval(scene, params);
  eval.OnObserve(1, 1, 0);  // station 1's scan: T of p1
  eval.OnDepthFrame(full, camera, X_WC, true, 10);
  eval.OnObserveAck(1, true);
  eval.OnPoiInit({p1});
  const size_t first_truth = eval.truth().size();
  eval.OnObserve(2, 1, 100);  // station 1's first view: p1 only
  eval.OnDepthFrame(left, camera, X_WC, true, 110);
  eval.OnObserveAck(2, true);
  eval.OnObserve(3, 1, 200);  // station 2's scan: T of p2 (after POI_INIT, before its own)
  eval.OnDepthFrame(full, camera, X_WC, true, 210);
  eval.OnObserveAck(3, true);
  eval.OnPoiInit({p2});
  eval.OnPoiInit({p2});  // a retry changes nothing
  ASSERT_EQ(eval.pois().size(), 2u);
  EXPECT_GT(eval.truth().size(), first_truth + 1000) << "p2's true points";
  eval.OnObserve(4, 1, 300);  // station 2's first view: p2 only
  eval.OnDepthFrame(right, camera, X_WC, true, 310);
  eval.OnObserveAck(4, true);
  EXPECT_THROW(eval.SetObservable(std::vector<bool>(eval.truth().size(), true)), std::invalid_argument)
      << "the observability covers the first POI_INIT's true points";
  eval.SetObservable(std::vector<bool>(first_truth, true));
  ASSERT_FALSE(eval.records().empty());
  const ViewRecord& r = eval.records().back();
  ASSERT_EQ(r.pois.size(), 2u);
  const PoiFigures &f1 = r.pois[0], &f2 = r.pois[1];
  EXPECT_EQ(f2.name, "p2");
  EXPECT_TRUE(f1.observability_known);
  EXPECT_FALSE(f2.observability_known) << "a later station's truth is not rendered";
  // Each POI's T is the disk of its own scan: one point per pixel (3.8 mm at 1 m, coarser than the
  // 2.9 mm cells), about pi 0.15^2 F^2.
  EXPECT_NEAR(static_cast<double>(f2.paper.t_points), M_PI * 0.15 * 0.15 * 262.5 * 262.5, 200);
  EXPECT_NEAR(static_cast<double>(f1.paper.t_points), static_cast<double>(f2.paper.t_points), 300);
  // Both seen whole after POI_INIT (p1 by the first view and the second scan, p2 by its first view).
  EXPECT_GT(f1.truth.completeness_near, 0.99);
  EXPECT_GT(f2.truth.completeness_near, 0.99);
  EXPECT_GT(f2.paper.completeness, 0.99);
  EXPECT_EQ(f1.truth.truth_points + f2.truth.truth_points, r.truth.truth_points);
}

}  // namespace
}  // namespace frontel::eval
