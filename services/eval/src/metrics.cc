#include "frontel/eval/metrics.h"

#include <cmath>
#include <stdexcept>

namespace frontel::eval {

std::vector<int64_t> Qualities(const std::vector<Eigen::Vector3f>& T, const CountGrid& G, double radius_m) {
  std::vector<int64_t> q;
  q.reserve(T.size());
  for (const auto& t : T) q.push_back(G.CountWithin(t, radius_m));
  return q;
}

PaperFigures SummariseQualities(const std::vector<int64_t>& qualities, int64_t g_points) {
  PaperFigures f;
  f.t_points = static_cast<int64_t>(qualities.size());
  f.g_points = g_points;
  if (qualities.empty()) return f;
  double sum = 0, sum2 = 0;
  int64_t seen = 0;
  for (const int64_t n : qualities) {
    const double q = static_cast<double>(n);
    seen += n > 0;
    sum += q;
    sum2 += q * q;
  }
  const double n = static_cast<double>(qualities.size());
  f.completeness = static_cast<double>(seen) / n;
  f.mean_quality = sum / n;
  f.std_quality = std::sqrt(std::max(0.0, sum2 / n - f.mean_quality * f.mean_quality));
  return f;
}

TruthFigures TruthMetric(const std::vector<Eigen::Vector3f>& truth, const std::vector<bool>& observable,
                         const PointGrid& G, const std::vector<Eigen::Vector3f>& acquired,
                         const PointGrid& truth_near, const PointGrid& truth_far, const TruthRadii& radii) {
  std::vector<uint8_t> near(truth.size(), 0), far(truth.size(), 0);
  for (size_t i = 0; i < truth.size(); ++i) {
    if (i < observable.size() && !observable[i]) continue;
    near[i] = G.AnyWithin(truth[i], radii.near_m);
    far[i] = near[i] || G.AnyWithin(truth[i], radii.far_m);
  }
  return TruthMetric(truth, observable, near, far, acquired, truth_near, truth_far, radii);
}

TruthFigures TruthMetric(const std::vector<Eigen::Vector3f>& truth, const std::vector<bool>& observable,
                         const std::vector<uint8_t>& near_flags, const std::vector<uint8_t>& far_flags,
                         const std::vector<Eigen::Vector3f>& acquired, const PointGrid& truth_near,
                         const PointGrid& truth_far, const TruthRadii& radii) {
  if (observable.size() != truth.size())
    throw std::invalid_argument("TruthMetric: one observable flag per point");
  if (near_flags.size() != truth.size() || far_flags.size() != truth.size())
    throw std::invalid_argument("TruthMetric: one near and one far flag per point");
  TruthFigures f;
  f.truth_points = static_cast<int64_t>(truth.size());
  int64_t near = 0, far = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    if (!observable[i]) continue;
    ++f.observable_points;
    near += near_flags[i] != 0;
    far += far_flags[i] != 0;
  }
  if (f.observable_points > 0) {
    f.completeness_near = static_cast<double>(near) / static_cast<double>(f.observable_points);
    f.completeness_far = static_cast<double>(far) / static_cast<double>(f.observable_points);
  }
  f.acquired_points = static_cast<int64_t>(acquired.size());
  int64_t accurate = 0, measured = 0;
  double distance_sum = 0;
  for (const auto& g : acquired) {
    double d = truth_near.NearestWithin(g, radii.accuracy_m);
    if (d < 0) d = truth_far.NearestWithin(g, radii.far_m);
    if (d < 0) continue;
    ++measured;
    distance_sum += d;
    accurate += d <= radii.accuracy_m;
  }
  if (!acquired.empty()) f.accuracy = static_cast<double>(accurate) / static_cast<double>(acquired.size());
  if (measured > 0) f.mean_distance_m = distance_sum / static_cast<double>(measured);
  return f;
}

Visibility::Visibility(size_t points, size_t views)
    : points_(points), views_(views), words_((points + 63) / 64), bits_(words_ * views, 0) {}

std::vector<bool> Visibility::Union() const {
  std::vector<bool> any(points_, false);
  for (size_t v = 0; v < views_; ++v) {
    for (size_t i = 0; i < points_; ++i) {
      if (!any[i] && Shows(v, i)) any[i] = true;
    }
  }
  return any;
}

int64_t Visibility::CountShownNotIn(size_t view, const std::vector<bool>& have) const {
  if (view >= views_ || have.size() != points_) throw std::invalid_argument("Visibility: view or flags out of range");
  int64_t n = 0;
  for (size_t i = 0; i < points_; ++i) n += Shows(view, i) && !have[i];
  return n;
}

std::vector<Visibility> ComputeVisibility(const std::vector<Eigen::Vector3f>& truth,
                                          const std::vector<Eigen::Isometry3d>& views, const PinholeCamera& camera,
                                          const DepthRender& render, const std::vector<double>& tolerances_m,
                                          const std::vector<bool>& skip) {
  if (!skip.empty() && skip.size() != views.size()) {
    throw std::invalid_argument("ComputeVisibility: one skip flag per view");
  }
  std::vector<Visibility> visibility(tolerances_m.size(), Visibility(truth.size(), views.size()));
  for (size_t v = 0; v < views.size(); ++v) {
    if (!skip.empty() && skip[v]) continue;
    const cv::Mat depth = render(views[v]);
    if (depth.type() != CV_32FC1 || depth.rows != camera.height || depth.cols != camera.width) {
      throw std::invalid_argument("ComputeVisibility: the renderer must return the camera's CV_32FC1 image");
    }
    const Eigen::Isometry3d X_CW = views[v].inverse();
    for (size_t i = 0; i < truth.size(); ++i) {
      const Eigen::Vector3d p_C = X_CW * truth[i].cast<double>();
      if (p_C.z() < camera.min_range_m || p_C.z() > camera.max_range_m) continue;
      const auto uv = camera.Project(p_C);
      if (!uv) continue;
      const int u = static_cast<int>(std::lround((*uv)[0])), r = static_cast<int>(std::lround((*uv)[1]));
      if (u < 0 || r < 0 || u >= camera.width || r >= camera.height) continue;
      const float z = depth.at<float>(r, u);
      for (size_t k = 0; k < tolerances_m.size(); ++k) {
        if (z > 0 && z >= p_C.z() - tolerances_m[k]) visibility[k].Set(v, i);
      }
    }
  }
  return visibility;
}

std::vector<bool> Observable(const std::vector<Eigen::Vector3f>& truth,
                             const std::vector<Eigen::Isometry3d>& views, const PinholeCamera& camera,
                             const DepthRender& render, double tolerance_m) {
  return ComputeVisibility(truth, views, camera, render, {tolerance_m}).front().Union();
}

}  // namespace frontel::eval
