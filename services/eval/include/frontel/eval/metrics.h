#pragma once
// The reconstruction figures of a run (no bus). Two metrics:
//
// Paper (Sec. IV-B): T = points of the initial scan inside the POIs, G =
// points acquired during the NBV phase; Q_t = |{g in G : |g - t| < r}| with
// r = 2 cm; completeness = share of T with Q_t > 0; mean and standard
// deviation of Q_t over T.
//
// Ground truth (stricter, ours): the true surfaces inside the POIs, kept
// where some candidate view shows them (observable); completeness at 5 mm
// and at 2 cm = share of the observable true points with a point of G that
// near; accuracy = share of G's points inside the POIs within 5 mm of a true
// point, and their mean distance to the nearest true point.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/eval/point_grid.h"

namespace frontel::eval {

struct PaperFigures {
  int64_t t_points = 0;     ///< |T|
  int64_t g_points = 0;     ///< |G| (inside the POIs grown by r)
  double completeness = 0;  ///< share of T with Q_t > 0
  double mean_quality = 0;  ///< mean Q_t over T
  double std_quality = 0;   ///< standard deviation of Q_t over T
};

/// Completeness, mean and standard deviation of the Q_t of T's points.
PaperFigures SummariseQualities(const std::vector<int64_t>& qualities, int64_t g_points);

/// Q_t of each point of T: G's points (by their cell centre) within radius_m.
std::vector<int64_t> Qualities(const std::vector<Eigen::Vector3f>& T, const CountGrid& G, double radius_m);

struct TruthFigures {
  int64_t truth_points = 0;       ///< true points inside the POIs
  int64_t observable_points = 0;  ///< of which some candidate view shows
  double completeness_near = 0;   ///< share of the observable ones with a G point within near_m
  double completeness_far = 0;    ///< the same within far_m
  int64_t acquired_points = 0;    ///< G points inside the POIs
  double accuracy = 0;            ///< share of those within accuracy_m of a true point
  double mean_distance_m = 0;     ///< their mean distance to the nearest true point (those within far_m)
};

struct TruthRadii {
  double near_m = 0.005;
  double far_m = 0.02;
  double accuracy_m = 0.005;
};

/// truth: the true points inside the POIs; observable[i] for truth[i];
/// G in a grid with cell >= far_m; acquired: G's points inside the POIs
/// (or an even sample of them: accuracy is a share); truth_near and
/// truth_far: the true points in grids of cell >= accuracy_m and >= far_m.
TruthFigures TruthMetric(const std::vector<Eigen::Vector3f>& truth, const std::vector<bool>& observable,
                         const PointGrid& G, const std::vector<Eigen::Vector3f>& acquired,
                         const PointGrid& truth_near, const PointGrid& truth_far, const TruthRadii& radii);
/// The same with G's part given as flags: near[i] (a G point within near_m
/// of truth[i]) and far[i] (within far_m; set wherever near[i] is).
TruthFigures TruthMetric(const std::vector<Eigen::Vector3f>& truth, const std::vector<bool>& observable,
                         const std::vector<uint8_t>& near, const std::vector<uint8_t>& far,
                         const std::vector<Eigen::Vector3f>& acquired, const PointGrid& truth_near,
                         const PointGrid& truth_far, const TruthRadii& radii);

/// Renders the true scene's depth (CV_32FC1, metres, 0 = nothing) from X_WC.
using DepthRender = std::function<cv::Mat(const Eigen::Isometry3d& X_WC)>;

/// Which true points each view shows, one bit per point and view.
class Visibility {
 public:
  Visibility() = default;
  Visibility(size_t points, size_t views);
  size_t points() const { return points_; }
  size_t views() const { return views_; }
  void Set(size_t view, size_t point) { bits_[view * words_ + point / 64] |= uint64_t{1} << (point % 64); }
  bool Shows(size_t view, size_t point) const {
    return (bits_[view * words_ + point / 64] >> (point % 64)) & 1u;
  }
  /// The points some view shows.
  std::vector<bool> Union() const;
  /// The points the view shows that `have` does not flag (the oracle's gain).
  int64_t CountShownNotIn(size_t view, const std::vector<bool>& have) const;

 private:
  size_t points_ = 0, views_ = 0, words_ = 0;
  std::vector<uint64_t> bits_;
};

/// What each view shows of the true points: the point projects inside the
/// image, its depth is within the camera's range, and the rendered depth at
/// its pixel is no nearer than its own by more than the tolerance (nothing
/// occludes it). One Visibility per tolerance, from one rendering of each
/// view. Views with skip[v] set are not rendered and show nothing (skip
/// empty: none skipped).
std::vector<Visibility> ComputeVisibility(const std::vector<Eigen::Vector3f>& truth,
                                          const std::vector<Eigen::Isometry3d>& views, const PinholeCamera& camera,
                                          const DepthRender& render, const std::vector<double>& tolerances_m,
                                          const std::vector<bool>& skip = {});

/// Which true points some view shows (ComputeVisibility's union).
std::vector<bool> Observable(const std::vector<Eigen::Vector3f>& truth,
                             const std::vector<Eigen::Isometry3d>& views, const PinholeCamera& camera,
                             const DepthRender& render, double tolerance_m);

}  // namespace frontel::eval
