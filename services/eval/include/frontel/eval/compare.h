#pragma once
// The NBV experiment's table (`./frontel bench nbv`): one run per scenario,
// method and seed, each a run folder holding frontel-eval's eval.json and
// the executive's reports/*/report.json; merged per run (the issue's
// report.json keys), summarised per scenario and method in the form of the
// paper's Table III with the ground-truth columns, and plotted.

#include <optional>
#include <string>
#include <vector>

namespace frontel::eval {

struct RunView {
  int iteration = 0;                  ///< 0: the first view after POI_INIT
  double gain = 0;                    ///< the executive's predicted gain of the view (0 for view 0 and random)
  int64_t unknown_voxels = -1;        ///< in the POIs after the view (-1: not reported)
  double completeness_paper = 0, mean_qt = 0, std_qt = 0;
  double completeness_gt_5mm = 0, completeness_gt_20mm = 0, accuracy_5mm = 0;
  double phase_s = 0;  ///< the view's time in the executive (scoring, planning, motion, observing)
};

struct RunResult {
  std::string dir, scenario, method, machine, stop_reason;
  int64_t seed = 0;
  int iterations = 0;  ///< views taken after the first
  bool finished = false;
  int64_t contacts = 0;
  double wall_s = 0;
  std::vector<RunView> per_view;
  /// The first view number whose ground-truth completeness at 5 mm reaches share, if any.
  std::optional<int> ViewsToReach(double share) const;
};

/// Reads RUN_DIR/eval/eval.json and the newest RUN_DIR/reports/*/report.json.
/// Throws std::runtime_error naming the file that is missing or malformed.
RunResult LoadRun(const std::string& run_dir);

/// The results file: every run (the merged report) and the summary rows.
std::string CompareJson(const std::vector<RunResult>& runs);
/// The markdown table, one row per scenario and method (means over seeds).
std::string CompareMarkdown(const std::vector<RunResult>& runs);
/// Ground-truth completeness at 5 mm vs views, one curve per scenario and method (mean over seeds).
void PlotMethods(const std::vector<RunResult>& runs, const std::string& file);

}  // namespace frontel::eval
