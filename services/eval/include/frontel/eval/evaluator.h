#pragma once
// The evaluation of one NBV task as it runs (no bus): fed the posed depth
// frames, the task's phases, its POIs and candidate views, it keeps the
// points each metric needs and computes the figures after every view
// (metrics.h).
//
// What is counted, exactly:
// - The frames used are the ones each OBSERVE counts in frontel-tsdf: after
//   the OBSERVE request, the first num_frames frames taken at rest with a
//   sensor time after its after_utime (frames the tsdf fuses while the arm
//   moves are left out).
// - T (paper): the points of the OBSERVE frames before POI_INIT (the
//   initial scan) inside the POIs, one per cube of t_cell_m (the density of
//   the marching-cubes cloud of a TSDF of that voxel size: the paper's KinFu
//   cloud at 2.9 mm).
// - G: the points of the OBSERVE frames after POI_INIT inside the POIs
//   grown by the paper's 2 cm; Q_t is counted on a grid of qt_cell_m
//   (the points of G whose cell centre lies within 2 cm of t).
// - The ground truth: the true surfaces inside the POIs sampled every
//   truth_spacing_m, observable where a candidate view (the task's first
//   CANDIDATE_VIEWS, less the views from inside an object's bounding box) shows
//   them with the sensor's camera (the frames' intrinsics and range).
// A record is made at each successful OBSERVE after POI_INIT: iteration 0
// is the first view (right after POI_INIT), then one per view taken.
// A task on a mobile base sends a POI_INIT per station, each with the POIs
// that station serves: a later one adds its POIs (T from the frames used
// before it inside them, their true points) and the frames after it count
// for them as G; the observability of their true points is not rendered
// (every true point of theirs counts, said per POI).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <unordered_set>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/common/config_checks.h"
#include "frontel/eval/metrics.h"
#include "frontel/sim_world/scene.h"

namespace frontel::eval {

struct EvalParams {
  double quality_radius_m = 0.02;  ///< the paper's 2 cm
  double t_cell_m = 0.0029;        ///< one T point per cube of this edge
  double truth_spacing_m = 0.002;  ///< ground-truth sampling
  double near_m = 0.005;           ///< ground-truth completeness radii
  double far_m = 0.02;
  double accuracy_m = 0.005;             ///< accuracy: G points this near a true point
  double visibility_tolerance_m = 0.01;  ///< a true point is shown when nothing is nearer by more than this
  double qt_cell_m = 0.002;              ///< Q_t counting grid
  int max_accuracy_points = 200000;      ///< accuracy over every n-th point of G, at most this many
  int pixel_stride = 1;                  ///< back-project every n-th pixel of each row and column
  bool observability = true;  ///< render the candidate views (needs GL); false: every true point counts

  template <class V>
  void Visit(V& v) {
    v("quality_radius_m", quality_radius_m, "Q_t radius (paper: 2 cm), m", config::Positive<double>());
    v("t_cell_m", t_cell_m, "one T point per cube of this edge (the TSDF voxel), m",
      config::Positive<double>());
    v("truth_spacing_m", truth_spacing_m, "ground-truth point spacing on the true meshes, m",
      config::InRange<double>(0.0005, 0.05));
    v("near_m", near_m, "ground-truth completeness radius, m", config::Positive<double>());
    v("far_m", far_m, "the looser ground-truth completeness radius, m", config::Positive<double>());
    v("accuracy_m", accuracy_m, "an acquired point within this of the truth is accurate, m",
      config::Positive<double>());
    v("visibility_tolerance_m", visibility_tolerance_m,
      "a true point is shown by a view unless something is nearer by more than this, m",
      config::Positive<double>());
    v("qt_cell_m", qt_cell_m, "Q_t is counted on a grid of this cell (points by their cell centre), m",
      config::InRange<double>(0.0005, 0.01));
    v("max_accuracy_points", max_accuracy_points, "accuracy over every n-th point of G, at most this many",
      config::InRange<int>(1000, 100000000));
    v("pixel_stride", pixel_stride, "back-project every n-th pixel of each row and column",
      config::InRange<int>(1, 16));
    v("observability", observability,
      "keep only true points some candidate view shows (renders the views with EGL)");
  }
  void Check() const;
};

struct PoiFigures {
  std::string name;
  bool observability_known = false;  ///< false: every true point of the POI counted as observable
  PaperFigures paper;
  TruthFigures truth;
};

struct ViewRecord {
  int iteration = 0;                 ///< views taken after the first (0: the first view)
  int64_t frames_scan = 0;           ///< depth frames that made T
  int64_t frames_nbv = 0;            ///< depth frames that made G so far
  bool observability_known = false;  ///< false: every true point counted as observable
  PaperFigures paper;                ///< over all POIs
  TruthFigures truth;
  std::vector<PoiFigures> pois;
};

class Evaluator {
 public:
  /// The scene is the ground truth; throws std::invalid_argument for bad params.
  Evaluator(sim::Scene scene, EvalParams params);

  /// The task's POIs (POI_INIT): the initial scan ends here. A later one
  /// with POIs not known yet (a station's) adds them; a repeat changes nothing.
  void OnPoiInit(const std::vector<Poi>& pois);
  /// An OBSERVE request (a repeated id is ignored).
  void OnObserve(int64_t request_id, int num_frames, int64_t after_utime);
  /// Its ack: after POI_INIT a successful one ends a view.
  void OnObserveAck(int64_t request_id, bool ok);
  /// Where the task stands (TASK_STATUS). kDone ends the evaluation; kFailed
  /// does not: a respawned executive resumes the task (the chaos run lost its
  /// whole evaluation to one failed view when it did).
  enum class TaskState { kRunning, kFailed, kDone };
  void OnTaskState(TaskState state);
  /// Whether a frame with these properties would be used (callers skip decoding the rest).
  bool WantsFrame(bool at_rest, int64_t sensor_utime) const;
  /// A posed depth frame (metres, CV_32FC1; 0 = no return).
  void OnDepthFrame(const cv::Mat& depth_m, const PinholeCamera& camera, const Eigen::Isometry3d& X_WC,
                    bool at_rest, int64_t sensor_utime);
  /// Which true points (truth()) some candidate view shows; views waiting
  /// for it are computed now. It may cover only the first true points (of
  /// the first POI_INIT's POIs): the rest count as observable.
  void SetObservable(std::vector<bool> observable);

  /// The candidate views a camera could take: those whose centre lies
  /// inside a scene object's bounding box (inside a table, whose top face
  /// would then look coplanar with what rests on it) are left out.
  std::vector<Eigen::Isometry3d> PossibleViews(const std::vector<Eigen::Isometry3d>& views) const;
  /// The same as flags, one per view: true = possible.
  std::vector<bool> PossibleViewFlags(const std::vector<Eigen::Isometry3d>& views) const;

  /// Which true points have a point of G (every frame used so far) within
  /// near_m: what the oracle counts as acquired. Updated from the points
  /// added since the last call.
  const std::vector<bool>& AcquiredTruth();

  /// The true points inside the POIs (known from POI_INIT on).
  const std::vector<Eigen::Vector3f>& truth() const { return truth_; }
  /// The sensor's camera, from the first frame used.
  const std::optional<PinholeCamera>& camera() const { return camera_; }
  bool poi_init() const { return poi_init_; }
  bool done() const { return done_; }
  /// Records computed so far (each view's once its inputs are all known).
  const std::vector<ViewRecord>& records() const { return records_; }
  /// Computes the views still pending (observability unknown: every true
  /// point counts, said in the record).
  void Finish();
  const std::vector<Poi>& pois() const { return pois_; }
  const EvalParams& params() const { return params_; }

 private:
  struct PendingView {
    int iteration;
    size_t g_size;
    int64_t frames_nbv;
  };
  struct ActiveObserve {
    int64_t request_id = 0;
    int frames_left = 0;
    int64_t after_utime = 0;
  };
  void ComputeReady(bool force);
  ViewRecord Compute(const PendingView& view);
  // Brings the caches below to G_'s first g_size points.
  void UpdateTruthHits(size_t g_size);
  /// Inside one of the first `count` POIs (grown by margin_m).
  bool InPoi(const Eigen::Vector3f& p, double margin_m, size_t count = SIZE_MAX) const;
  /// Inside a POI of the scene that no POI_INIT named yet.
  bool InLaterPoi(const Eigen::Vector3f& p) const;

  sim::Scene scene_;
  EvalParams params_;
  std::vector<Poi> pois_;
  size_t first_truth_ = 0;  ///< true points of the first POI_INIT's POIs (the observability covers these)
  size_t first_pois_ = 0;   ///< POIs of the first POI_INIT
  bool poi_init_ = false, done_ = false;
  std::optional<ActiveObserve> observe_;
  std::unordered_set<int64_t> observes_seen_, acks_seen_;
  std::optional<PinholeCamera> camera_;
  // T before POI_INIT: one point per t_cell over the whole scene (cut to the POIs at POI_INIT);
  // after it, only inside the scene's POIs not initialised yet (a later station's T).
  std::vector<Eigen::Vector3f> scan_points_;
  std::unordered_set<CellKey, CellKeyHash> scan_cells_;
  std::vector<Eigen::Vector3f> T_;
  std::vector<Eigen::Vector3f> G_;  ///< append-only, so a view is a prefix
  std::vector<Eigen::Vector3f> truth_;
  std::optional<std::vector<bool>> observable_;
  std::vector<bool> acquired_truth_;  ///< AcquiredTruth() as of G_'s first acquired_upto_ points
  size_t acquired_upto_ = 0;
  int64_t frames_scan_ = 0, frames_nbv_ = 0;
  int views_ = 0;
  std::vector<PendingView> pending_;
  std::vector<ViewRecord> records_;
  // Compute's caches (views are computed in order, and G only grows): G_'s
  // first g_grid_upto_ points in a grid, the true points in two, and per
  // true point whether G held a point within near_m / far_m of it at the
  // last view computed. A flag, once on, stays on: only the true points
  // still without one are asked again (they were most of each view's time).
  PointGrid g_grid_;
  size_t g_grid_upto_ = 0;
  PointGrid truth_near_grid_, truth_far_grid_;
  size_t truth_grid_upto_ = 0;
  std::vector<uint8_t> truth_near_hit_, truth_far_hit_;
};

/// Figures as JSON text (the keys of docs/evaluation in services/eval/README.md).
std::string RecordsToJson(const std::vector<ViewRecord>& records, const EvalParams& params);

}  // namespace frontel::eval
