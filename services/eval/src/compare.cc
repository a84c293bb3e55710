#include "frontel/eval/compare.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "frontel/eval/plot.h"

namespace frontel::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json ReadJson(const fs::path& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("no " + file.string());
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw std::runtime_error(file.string() + ": " + e.what());
  }
}

template <class T>
T Get(const json& j, const char* key, const fs::path& file) {
  if (!j.contains(key)) throw std::runtime_error(file.string() + ": no key '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const json::exception& e) {
    throw std::runtime_error(file.string() + ": key '" + key + "': " + e.what());
  }
}

/// Runs of one scenario and method, in the order first met.
std::vector<std::pair<std::string, std::vector<const RunResult*>>> Groups(const std::vector<RunResult>& runs) {
  std::vector<std::pair<std::string, std::vector<const RunResult*>>> groups;
  for (const auto& r : runs) {
    const std::string key = r.scenario + " " + r.method;
    auto it = std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == key; });
    if (it == groups.end()) {
      groups.push_back({key, {}});
      it = std::prev(groups.end());
    }
    it->second.push_back(&r);
  }
  return groups;
}

const RunView* Final(const RunResult& r) { return r.per_view.empty() ? nullptr : &r.per_view.back(); }

template <class F>
double Mean(const std::vector<const RunResult*>& runs, const F& value) {
  double sum = 0;
  int n = 0;
  for (const RunResult* r : runs) {
    if (const auto v = value(*r)) {
      sum += *v;
      ++n;
    }
  }
  return n > 0 ? sum / n : std::nan("");
}

std::string Format(double v, int digits, const char* suffix = "") {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f%s", digits, v, suffix);
  return b;
}

json ViewJson(const RunView& v) {
  return json{{"iteration", v.iteration},
              {"gain", v.gain},
              {"unknown_voxels", v.unknown_voxels},
              {"completeness_paper", v.completeness_paper},
              {"mean_qt", v.mean_qt},
              {"std_qt", v.std_qt},
              {"completeness_gt_5mm", v.completeness_gt_5mm},
              {"completeness_gt_20mm", v.completeness_gt_20mm},
              {"accuracy_5mm", v.accuracy_5mm},
              {"phase_s", v.phase_s}};
}

}  // namespace

std::optional<int> RunResult::ViewsToReach(double share) const {
  for (const auto& v : per_view) {
    if (v.completeness_gt_5mm >= share) return v.iteration;
  }
  return std::nullopt;
}

RunResult LoadRun(const std::string& run_dir) {
  RunResult run;
  run.dir = run_dir;
  const fs::path eval_file = fs::path(run_dir) / "eval" / "eval.json";
  std::vector<fs::path> reports;
  if (fs::is_directory(fs::path(run_dir) / "reports")) {
    for (const auto& d : fs::directory_iterator(fs::path(run_dir) / "reports")) {
      if (fs::exists(d.path() / "report.json")) reports.push_back(d.path() / "report.json");
    }
  }
  if (reports.empty()) throw std::runtime_error("no " + run_dir + "/reports/*/report.json");
  std::sort(reports.begin(), reports.end());  // the folders end in their start time
  const fs::path report_file = reports.back();
  const json report = ReadJson(report_file);
  const json eval = ReadJson(eval_file);
  run.scenario = Get<std::string>(report, "scenario", report_file);
  run.method = Get<std::string>(report, "method", report_file);
  run.seed = report.contains("seed") ? Get<int64_t>(report, "seed", report_file) : 0;
  run.iterations = Get<int>(report, "iterations", report_file);
  run.finished = Get<bool>(report, "finished", report_file);
  run.stop_reason = Get<std::string>(report, "stop_reason", report_file);
  run.contacts = Get<int64_t>(report, "contacts", report_file);
  run.wall_s = Get<double>(report, "wall_s", report_file);
  run.machine = Get<std::string>(report, "machine", report_file);
  std::map<int, json> executive_views;
  const json executive_list = Get<json>(report, "per_iteration", report_file);
  for (const auto& v : executive_list) {
    executive_views[Get<int>(v, "iteration", report_file)] = v;
  }
  const json eval_list = Get<json>(eval, "per_view", eval_file);
  for (const auto& v : eval_list) {
    RunView view;
    view.iteration = Get<int>(v, "iteration", eval_file);
    view.completeness_paper = Get<double>(v, "completeness_paper", eval_file);
    view.mean_qt = Get<double>(v, "mean_qt", eval_file);
    view.std_qt = Get<double>(v, "std_qt", eval_file);
    view.completeness_gt_5mm = Get<double>(v, "completeness_gt_5mm", eval_file);
    view.completeness_gt_20mm = Get<double>(v, "completeness_gt_20mm", eval_file);
    view.accuracy_5mm = Get<double>(v, "accuracy_5mm", eval_file);
    const auto it = executive_views.find(view.iteration);
    if (it != executive_views.end()) {
      view.gain = Get<double>(it->second, "gain", report_file);
      view.unknown_voxels = Get<int64_t>(it->second, "unknown_voxels", report_file);
      const json phases = Get<json>(it->second, "phase_s", report_file);
      for (auto p = phases.begin(); p != phases.end(); ++p) {
        // The scorer's own parts ("score.render", ...) lie inside "score".
        if (p.key().rfind("score.", 0) != 0) view.phase_s += p.value().get<double>();
      }
    } else if (view.iteration == 0) {
      view.unknown_voxels = report.value("initial_unknown_voxels", int64_t{-1});
    }
    run.per_view.push_back(view);
  }
  return run;
}

std::string CompareJson(const std::vector<RunResult>& runs) {
  json all = json::array();
  for (const auto& r : runs) {
    json views = json::array();
    for (const auto& v : r.per_view) views.push_back(ViewJson(v));
    json run{{"scenario", r.scenario}, {"method", r.method},   {"seed", r.seed},
             {"iterations", r.iterations}, {"finished", r.finished}, {"stop_reason", r.stop_reason},
             {"contacts", r.contacts},  {"wall_s", r.wall_s},  {"machine", r.machine},
             {"run_dir", r.dir},       {"per_view", views}};
    run["final"] = r.per_view.empty() ? json(nullptr) : ViewJson(r.per_view.back());
    auto reach = [&](double share) { const auto n = r.ViewsToReach(share); return n ? json(*n) : json(nullptr); };
    run["views_to_90"] = reach(0.9);
    run["views_to_95"] = reach(0.95);
    all.push_back(run);
  }
  return json{{"runs", all}}.dump(1);
}

std::string CompareMarkdown(const std::vector<RunResult>& runs) {
  std::string md =
      "| scenario | method | runs | iterations | completeness (paper) | Q_t mean | Q_t std | GT 5 mm | GT 2 cm | "
      "accuracy 5 mm | views to 90 % | views to 95 % | contacts | wall s |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [key, group] : Groups(runs)) {
    auto final = [](auto member) {
      return [member](const RunResult& r) -> std::optional<double> {
        const RunView* v = Final(r);
        if (v == nullptr) return std::nullopt;
        return v->*member;
      };
    };
    // Views to reach a share: the mean over the runs that reached it, and how many did.
    auto reach = [&group = group](double share) {
      int reached = 0;
      const double mean = Mean(group, [&](const RunResult& r) -> std::optional<double> {
        const auto n = r.ViewsToReach(share);
        if (!n) return std::nullopt;
        ++reached;
        return *n;
      });
      std::string s = Format(mean, 1);
      if (reached < static_cast<int>(group.size())) s += " (" + std::to_string(reached) + "/" + std::to_string(group.size()) + ")";
      return s;
    };
    auto gt_range = [&group = group](double share_mean) {
      double lo = 1, hi = 0;
      for (const RunResult* r : group) {
        if (const RunView* v = Final(*r)) {
          lo = std::min(lo, v->completeness_gt_5mm);
          hi = std::max(hi, v->completeness_gt_5mm);
        }
      }
      std::string s = Format(share_mean * 100, 1, " %");
      if (group.size() > 1 && hi >= lo) s += " (" + Format(lo * 100, 1) + "-" + Format(hi * 100, 1) + ")";
      return s;
    };
    const RunResult& first = *group.front();
    md += "| " + first.scenario + " | " + first.method + " | " + std::to_string(group.size()) + " | " +
          Format(Mean(group, [](const RunResult& r) -> std::optional<double> { return r.iterations; }), 1) + " | " +
          Format(Mean(group, final(&RunView::completeness_paper)) * 100, 1, " %") + " | " +
          Format(Mean(group, final(&RunView::mean_qt)), 0) + " | " +
          Format(Mean(group, final(&RunView::std_qt)), 0) + " | " +
          gt_range(Mean(group, final(&RunView::completeness_gt_5mm))) + " | " +
          Format(Mean(group, final(&RunView::completeness_gt_20mm)) * 100, 1, " %") + " | " +
          Format(Mean(group, final(&RunView::accuracy_5mm)) * 100, 1, " %") + " | " + reach(0.9) + " | " +
          reach(0.95) + " | " +
          Format(Mean(group, [](const RunResult& r) -> std::optional<double> { return r.contacts; }), 0) + " | " +
          Format(Mean(group, [](const RunResult& r) -> std::optional<double> { return r.wall_s; }), 0) + " |\n";
  }
  return md;
}

void PlotMethods(const std::vector<RunResult>& runs, const std::string& file) {
  int views = 1;
  for (const auto& r : runs) {
    if (!r.per_view.empty()) views = std::max(views, r.per_view.back().iteration);
  }
  ShareChart chart(760, 460, 230, views, "ground-truth completeness at 5 mm (mean over seeds)");
  cv::Mat& img = chart.image();
  const std::map<std::string, cv::Scalar> method_colours = {
      {"srp", cv::Scalar(160, 60, 0)},  {"rcp", cv::Scalar(0, 140, 220)},   {"rcv", cv::Scalar(40, 160, 40)},
      {"random", cv::Scalar(90, 90, 90)}, {"oracle", cv::Scalar(40, 40, 220)}};
  const auto groups = Groups(runs);
  std::vector<std::string> scenarios;
  for (const auto& r : runs) {
    if (std::find(scenarios.begin(), scenarios.end(), r.scenario) == scenarios.end()) scenarios.push_back(r.scenario);
  }
  for (size_t g = 0; g < groups.size(); ++g) {
    const auto& group = groups[g].second;
    const RunResult& first = *group.front();
    const auto colour_it = method_colours.find(first.method);
    const cv::Scalar colour = colour_it == method_colours.end() ? cv::Scalar(200, 40, 200) : colour_it->second;
    const int style = static_cast<int>(std::find(scenarios.begin(), scenarios.end(), first.scenario) - scenarios.begin());
    std::vector<cv::Point> points;
    for (int v = 0; v <= views; ++v) {
      // A run that stopped early keeps its last figure for the later views.
      const double mean = Mean(group, [v](const RunResult& r) -> std::optional<double> {
        if (r.per_view.empty()) return std::nullopt;
        const RunView* at = &r.per_view.front();
        for (const auto& x : r.per_view) {
          if (x.iteration <= v) at = &x;
        }
        return at->completeness_gt_5mm;
      });
      if (std::isfinite(mean)) points.push_back(chart.At(v, mean));
    }
    for (size_t i = 0; i < points.size(); ++i) {
      if (i > 0 && (style == 0 || i % 2 == 1)) cv::line(img, points[i - 1], points[i], colour, 2, cv::LINE_AA);
      if (style == 0) {
        cv::circle(img, points[i], 3, colour, -1, cv::LINE_AA);
      } else {
        cv::rectangle(img, points[i] - cv::Point(3, 3), points[i] + cv::Point(3, 3), colour, 1, cv::LINE_AA);
      }
    }
    chart.Key(static_cast<int>(g), groups[g].first + " (" + std::to_string(group.size()) + ")", colour, 2);
  }
  chart.Write(file);
}

}  // namespace frontel::eval
