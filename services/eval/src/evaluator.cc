#include "frontel/eval/evaluator.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "frontel/sim_world/ground_truth.h"

namespace frontel::eval {
namespace {

constexpr double kCellRange = 1 << 20;  // cell indices of the scan set: |k| < 2^20

/// The object's axis-aligned bounding box in W.
Eigen::AlignedBox3d WorldBox(const sim::SceneObject& object) {
  Eigen::AlignedBox3d box;
  for (const auto& v : object.mesh.vertices) box.extend(object.X_WO * v.cast<double>());
  return box;
}

/// The scene's objects whose bounding box meets a POI's: the ground truth
/// never needs the rest (walls, far tables), which would dominate sampling.
sim::Scene NearPois(const sim::Scene& scene, const std::vector<Poi>& pois) {
  sim::Scene near;
  near.name = scene.name;
  for (const auto& object : scene.objects) {
    const Eigen::AlignedBox3d box = WorldBox(object);
    for (const auto& poi : pois) {
      const Eigen::Vector3d r = Eigen::Vector3d::Constant(poi.radius_m);
      if (box.intersects(Eigen::AlignedBox3d(poi.center_W - r, poi.center_W + r))) {
        near.objects.push_back(object);
        break;
      }
    }
  }
  return near;
}

// The parameters once Check() has passed: the grids built from them in the
// constructor's initialisers must not see bad ones first.
EvalParams Checked(EvalParams params) {
  params.Check();
  return params;
}

}  // namespace

void EvalParams::Check() const {
  if (far_m < near_m) throw std::invalid_argument("eval: far_m must be >= near_m");
  if (accuracy_m > far_m) throw std::invalid_argument("eval: accuracy_m must be <= far_m");
}

Evaluator::Evaluator(sim::Scene scene, EvalParams params)
    : scene_(std::move(scene)),
      params_(Checked(params)),
      g_grid_(params_.far_m),
      truth_near_grid_(params_.accuracy_m),
      truth_far_grid_(params_.far_m) {}

void Evaluator::UpdateTruthHits(size_t g_size) {
  if (g_size < g_grid_upto_) throw std::logic_error("eval: views computed out of order");
  for (; g_grid_upto_ < g_size; ++g_grid_upto_) g_grid_.Add(G_[g_grid_upto_]);
  for (; truth_grid_upto_ < truth_.size(); ++truth_grid_upto_) {
    truth_near_grid_.Add(truth_[truth_grid_upto_]);
    truth_far_grid_.Add(truth_[truth_grid_upto_]);
  }
  truth_near_hit_.resize(truth_.size(), 0);
  truth_far_hit_.resize(truth_.size(), 0);
  for (size_t i = 0; i < truth_.size(); ++i) {
    // A point no candidate view shows is never counted (once known, that stays known).
    if (truth_near_hit_[i] || (observable_ && !(*observable_)[i])) continue;
    if (g_grid_.AnyWithin(truth_[i], params_.near_m)) {
      truth_near_hit_[i] = truth_far_hit_[i] = 1;
    } else if (!truth_far_hit_[i]) {
      truth_far_hit_[i] = g_grid_.AnyWithin(truth_[i], params_.far_m);
    }
  }
}

bool Evaluator::InPoi(const Eigen::Vector3f& p, double margin_m, size_t count) const {
  for (size_t i = 0; i < pois_.size() && i < count; ++i) {
    if ((p.cast<double>() - pois_[i].center_W).norm() <= pois_[i].radius_m + margin_m) return true;
  }
  return false;
}

void Evaluator::OnPoiInit(const std::vector<Poi>& pois) {
  if (pois.empty()) throw std::invalid_argument("eval: POI_INIT without POIs");
  std::vector<Poi> added;
  for (const Poi& poi : pois) {
    const bool known = std::any_of(pois_.begin(), pois_.end(), [&](const Poi& p) {
      return p.name == poi.name && (p.center_W - poi.center_W).norm() < 1e-9 && p.radius_m == poi.radius_m;
    });
    if (!known) added.push_back(poi);
  }
  if (added.empty()) return;  // a retried POI_INIT
  if (poi_init_) observe_.reset();  // a station's: its scan's OBSERVE still open counts no more
  const bool first = !poi_init_;
  poi_init_ = true;
  if (first) observe_.reset();  // an OBSERVE of the scan still open counts no more
  auto in_added = [&](const Eigen::Vector3f& x) {
    return std::any_of(added.begin(), added.end(), [&](const Poi& poi) {
      return (x.cast<double>() - poi.center_W).norm() <= poi.radius_m;
    });
  };
  for (const auto& p : scan_points_) {
    if (in_added(p)) T_.push_back(p);
  }
  pois_.insert(pois_.end(), added.begin(), added.end());
  std::vector<Eigen::Vector3f> kept;  // T of POIs still to come (the scene's, not initialised yet)
  for (const auto& p : scan_points_) {
    if (InLaterPoi(p)) kept.push_back(p);
  }
  scan_points_ = std::move(kept);
  scan_cells_.clear();
  for (const auto& p : scan_points_) scan_cells_.insert(CellOf(p.cast<double>(), params_.t_cell_m));
  for (const auto& p : sim::SampleSceneSurface(NearPois(scene_, added), params_.truth_spacing_m, 1)) {
    // A true point already counted (in an earlier POI too) is not counted twice.
    if (in_added(p.cast<float>()) && (first || !InPoi(p.cast<float>(), 0, pois_.size() - added.size()))) {
      truth_.push_back(p.cast<float>());
    }
  }
  if (first) {
    first_truth_ = truth_.size();
    first_pois_ = pois_.size();
  }
  if (observable_) observable_->resize(truth_.size(), true);
}

bool Evaluator::InLaterPoi(const Eigen::Vector3f& p) const {
  for (const Poi& poi : scene_.pois) {
    if ((p.cast<double>() - poi.center_W).norm() > poi.radius_m) continue;
    const bool initialised = std::any_of(pois_.begin(), pois_.end(), [&](const Poi& q) { return q.name == poi.name; });
    if (!initialised) return true;
  }
  return false;
}

void Evaluator::OnObserve(int64_t request_id, int num_frames, int64_t after_utime) {
  if (done_ || !observes_seen_.insert(request_id).second) return;  // a retry of one already counted
  observe_ = ActiveObserve{request_id, std::max(0, num_frames), after_utime};
}

void Evaluator::OnObserveAck(int64_t request_id, bool ok) {
  if (done_ || !acks_seen_.insert(request_id).second) return;
  if (observe_ && observe_->request_id == request_id) observe_.reset();
  if (!ok || !poi_init_ || !observes_seen_.count(request_id)) return;
  pending_.push_back({views_++, G_.size(), frames_nbv_});
  ComputeReady(false);
}

void Evaluator::OnTaskState(TaskState state) {
  if (done_ || state != TaskState::kDone) return;
  done_ = true;
  Finish();
}

bool Evaluator::WantsFrame(bool at_rest, int64_t sensor_utime) const {
  return at_rest && !done_ && observe_ && observe_->frames_left > 0 && sensor_utime > observe_->after_utime;
}

void Evaluator::OnDepthFrame(const cv::Mat& depth_m, const PinholeCamera& camera,
                             const Eigen::Isometry3d& X_WC, bool at_rest, int64_t sensor_utime) {
  if (!WantsFrame(at_rest, sensor_utime)) return;
  if (depth_m.type() != CV_32FC1 || depth_m.rows != camera.height || depth_m.cols != camera.width) {
    throw std::invalid_argument("eval: depth frame size or type does not match its camera");
  }
  --observe_->frames_left;
  if (!camera_) camera_ = camera;
  const int stride = params_.pixel_stride;
  const bool scan = !poi_init_;
  const bool later_scan = poi_init_ && !scene_.pois.empty();  // T of the POIs of a later station
  for (int v = 0; v < depth_m.rows; v += stride) {
    const float* row = depth_m.ptr<float>(v);
    for (int u = 0; u < depth_m.cols; u += stride) {
      const float z = row[u];
      if (!(z >= camera.min_range_m && z <= camera.max_range_m)) continue;
      const Eigen::Vector3f p = (X_WC * camera.Unproject(u, v, z)).cast<float>();
      if (scan) {
        const Eigen::Vector3d c = (p.cast<double>() / params_.t_cell_m).array().floor();
        if ((c.array().abs() >= kCellRange).any()) continue;
        if (scan_cells_.insert(CellOf(p.cast<double>(), params_.t_cell_m)).second) scan_points_.push_back(p);
      } else {
        if (InPoi(p, params_.quality_radius_m)) G_.push_back(p);
        if (later_scan && InLaterPoi(p) && scan_cells_.insert(CellOf(p.cast<double>(), params_.t_cell_m)).second) {
          scan_points_.push_back(p);
        }
      }
    }
  }
  ++(scan ? frames_scan_ : frames_nbv_);
}

std::vector<bool> Evaluator::PossibleViewFlags(const std::vector<Eigen::Isometry3d>& views) const {
  std::vector<Eigen::AlignedBox3d> boxes;
  for (const auto& object : scene_.objects) boxes.push_back(WorldBox(object));
  std::vector<bool> possible;
  for (const auto& X_WC : views) {
    possible.push_back(std::none_of(boxes.begin(), boxes.end(), [&](const Eigen::AlignedBox3d& b) {
      return b.contains(X_WC.translation());
    }));
  }
  return possible;
}

std::vector<Eigen::Isometry3d> Evaluator::PossibleViews(const std::vector<Eigen::Isometry3d>& views) const {
  const std::vector<bool> flags = PossibleViewFlags(views);
  std::vector<Eigen::Isometry3d> possible;
  for (size_t i = 0; i < views.size(); ++i) {
    if (flags[i]) possible.push_back(views[i]);
  }
  return possible;
}

const std::vector<bool>& Evaluator::AcquiredTruth() {
  if (acquired_truth_.size() != truth_.size()) {
    acquired_truth_.assign(truth_.size(), false);
    acquired_upto_ = 0;
  }
  if (acquired_upto_ < G_.size()) {
    // Only the points added since: a true point once acquired stays so.
    PointGrid fresh(params_.near_m);
    for (size_t i = acquired_upto_; i < G_.size(); ++i) fresh.Add(G_[i]);
    for (size_t i = 0; i < truth_.size(); ++i) {
      if (!acquired_truth_[i] && fresh.AnyWithin(truth_[i], params_.near_m)) acquired_truth_[i] = true;
    }
    acquired_upto_ = G_.size();
  }
  return acquired_truth_;
}

void Evaluator::SetObservable(std::vector<bool> observable) {
  if (observable.size() != first_truth_ || observable.size() > truth_.size())
    throw std::invalid_argument("eval: one observable flag per true point of the first POI_INIT");
  observable.resize(truth_.size(), true);  // a later station's: not rendered, every one counts
  observable_ = std::move(observable);
  ComputeReady(false);
}

void Evaluator::Finish() { ComputeReady(true); }

void Evaluator::ComputeReady(bool force) {
  if (!(observable_ || !params_.observability || force)) return;
  for (const auto& view : pending_) records_.push_back(Compute(view));
  pending_.clear();
}

ViewRecord Evaluator::Compute(const PendingView& view) {
  ViewRecord r;
  r.iteration = view.iteration;
  r.frames_scan = frames_scan_;
  r.frames_nbv = view.frames_nbv;
  r.observability_known = observable_.has_value();
  const TruthRadii radii{params_.near_m, params_.far_m, params_.accuracy_m};
  const double r_q = params_.quality_radius_m;
  const size_t n = view.g_size;

  // Q_t of each T point from the count grid of its (first) POI, which holds
  // every G point within r_q of the POI.
  std::vector<int> t_poi(T_.size(), -1);
  std::vector<int64_t> q(T_.size(), 0);
  std::vector<int64_t> g_near(pois_.size(), 0);
  for (size_t p = 0; p < pois_.size(); ++p) {
    const Eigen::Vector3d grow = Eigen::Vector3d::Constant(pois_[p].radius_m + r_q);
    CountGrid grid(Eigen::AlignedBox3d(pois_[p].center_W - grow, pois_[p].center_W + grow),
                   params_.qt_cell_m);
    for (size_t i = 0; i < n; ++i) {
      if ((G_[i].cast<double>() - pois_[p].center_W).norm() <= pois_[p].radius_m + r_q) {
        grid.Add(G_[i]);
        ++g_near[p];
      }
    }
    grid.Finish();
    for (size_t i = 0; i < T_.size(); ++i) {
      if (t_poi[i] >= 0 || (T_[i].cast<double>() - pois_[p].center_W).norm() > pois_[p].radius_m) continue;
      t_poi[i] = static_cast<int>(p);
      q[i] = grid.CountWithin(T_[i], r_q);
    }
  }
  // Ground truth: which true points G covers, and the true points in two grids.
  UpdateTruthHits(n);
  auto figures = [&](int poi, PaperFigures* paper, TruthFigures* truth) {
    auto inside = [&](const Eigen::Vector3f& x) {
      if (poi < 0) return InPoi(x, 0);
      return (x.cast<double>() - pois_[static_cast<size_t>(poi)].center_W).norm() <=
             pois_[static_cast<size_t>(poi)].radius_m;
    };
    std::vector<int64_t> qualities;
    for (size_t i = 0; i < T_.size(); ++i) {
      if (poi < 0 ? t_poi[i] >= 0 : inside(T_[i])) qualities.push_back(q[i]);
    }
    // G holds only points within r_q of a POI.
    *paper =
        SummariseQualities(qualities, poi < 0 ? static_cast<int64_t>(n) : g_near[static_cast<size_t>(poi)]);
    std::vector<Eigen::Vector3f> points, acquired;
    std::vector<bool> observable;
    std::vector<uint8_t> near, far;
    for (size_t i = 0; i < truth_.size(); ++i) {
      if (!inside(truth_[i])) continue;
      points.push_back(truth_[i]);
      observable.push_back(!observable_ || (*observable_)[i]);
      near.push_back(truth_near_hit_[i]);
      far.push_back(truth_far_hit_[i]);
    }
    int64_t in_poi = 0;
    for (size_t i = 0; i < n; ++i) in_poi += inside(G_[i]);
    const int64_t every =
        std::max<int64_t>(1, (in_poi + params_.max_accuracy_points - 1) / params_.max_accuracy_points);
    int64_t k = 0;
    for (size_t i = 0; i < n; ++i) {
      if (inside(G_[i]) && k++ % every == 0) acquired.push_back(G_[i]);
    }
    *truth = TruthMetric(points, observable, near, far, acquired, truth_near_grid_, truth_far_grid_, radii);
    truth->acquired_points = in_poi;
  };
  figures(-1, &r.paper, &r.truth);
  for (size_t p = 0; p < pois_.size(); ++p) {
    PoiFigures f;
    f.name = pois_[p].name;
    f.observability_known = r.observability_known && p < first_pois_;
    figures(static_cast<int>(p), &f.paper, &f.truth);
    r.pois.push_back(f);
  }
  return r;
}

std::string RecordsToJson(const std::vector<ViewRecord>& records, const EvalParams& params) {
  auto paper = [](const PaperFigures& f) {
    return nlohmann::json{{"t_points", f.t_points},
                          {"g_points", f.g_points},
                          {"completeness_paper", f.completeness},
                          {"mean_qt", f.mean_quality},
                          {"std_qt", f.std_quality}};
  };
  auto truth = [](const TruthFigures& f) {
    return nlohmann::json{{"truth_points", f.truth_points},
                          {"observable_points", f.observable_points},
                          {"completeness_gt_5mm", f.completeness_near},
                          {"completeness_gt_20mm", f.completeness_far},
                          {"acquired_points", f.acquired_points},
                          {"accuracy_5mm", f.accuracy},
                          {"mean_distance_mm", f.mean_distance_m * 1000}};
  };
  nlohmann::json views = nlohmann::json::array();
  for (const auto& r : records) {
    nlohmann::json v = paper(r.paper);
    v.update(truth(r.truth));
    v["iteration"] = r.iteration;
    v["frames_scan"] = r.frames_scan;
    v["frames_nbv"] = r.frames_nbv;
    v["observability_known"] = r.observability_known;
    nlohmann::json pois = nlohmann::json::object();
    for (const auto& p : r.pois) {
      nlohmann::json j = paper(p.paper);
      j.update(truth(p.truth));
      j["observability_known"] = p.observability_known;
      pois[p.name] = j;
    }
    v["pois"] = pois;
    views.push_back(v);
  }
  nlohmann::json root{{"params",
                       {{"quality_radius_m", params.quality_radius_m},
                        {"t_cell_m", params.t_cell_m},
                        {"truth_spacing_m", params.truth_spacing_m},
                        {"near_m", params.near_m},
                        {"far_m", params.far_m},
                        {"accuracy_m", params.accuracy_m},
                        {"visibility_tolerance_m", params.visibility_tolerance_m},
                        {"qt_cell_m", params.qt_cell_m},
                        {"max_accuracy_points", params.max_accuracy_points},
                        {"pixel_stride", params.pixel_stride}}},
                      {"per_view", views}};
  if (!records.empty()) root["final"] = views.back();
  return root.dump(2);
}

}  // namespace frontel::eval
