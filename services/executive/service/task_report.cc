#include "services/executive/service/task_report.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "frontel/common/machine.h"

namespace frontel::executive {
namespace {

std::string Fixed(double v, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}

/// The unknown-voxel curve (paper Fig. 7): voxels left in the POIs per view.
void PlotUnknownVoxels(const TaskProgress& p, const std::string& file) {
  std::vector<double> values;
  if (p.initial_unknown_voxels >= 0) values.push_back(static_cast<double>(p.initial_unknown_voxels));
  for (const auto& r : p.iterations) values.push_back(static_cast<double>(std::max<int64_t>(r.unknown_voxels, 0)));
  const int w = 640, h = 400, left = 90, right = 20, top = 30, bottom = 50;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(255, 255, 255));
  const double vmax = values.empty() ? 1.0 : std::max(1.0, *std::max_element(values.begin(), values.end()));
  const int n = std::max<int>(1, static_cast<int>(values.size()) - 1);
  auto to_px = [&](int i, double v) {
    return cv::Point(left + (w - left - right) * i / n, h - bottom - static_cast<int>((h - top - bottom) * v / vmax));
  };
  cv::line(img, {left, h - bottom}, {w - right, h - bottom}, cv::Scalar(0, 0, 0));
  cv::line(img, {left, top}, {left, h - bottom}, cv::Scalar(0, 0, 0));
  for (int k = 0; k <= 4; ++k) {
    const double v = vmax * k / 4;
    const cv::Point a = to_px(0, v);
    cv::putText(img, std::to_string(static_cast<long>(v)), {5, a.y + 4}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
    cv::line(img, {left - 4, a.y}, {left, a.y}, cv::Scalar(0, 0, 0));
  }
  for (int i = 0; i <= n; ++i) {
    const cv::Point a = to_px(i, 0);
    cv::putText(img, std::to_string(i), {a.x - 4, h - bottom + 18}, cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0));
  }
  for (size_t i = 1; i < values.size(); ++i) {
    cv::line(img, to_px(static_cast<int>(i) - 1, values[i - 1]), to_px(static_cast<int>(i), values[i]),
             cv::Scalar(200, 80, 0), 2, cv::LINE_AA);
  }
  for (size_t i = 0; i < values.size(); ++i) {
    cv::circle(img, to_px(static_cast<int>(i), values[i]), 3, cv::Scalar(200, 80, 0), -1, cv::LINE_AA);
  }
  cv::putText(img, "unknown voxels in the POIs (" + p.method + ")", {left, 20}, cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0));
  cv::putText(img, "views", {w / 2, h - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0));
  if (!cv::imwrite(file, img)) throw std::runtime_error("cannot write " + file);
}

}  // namespace

void WriteReport(const TaskProgress& p, const TaskSpec& task, const std::string& folder) {
  using nlohmann::json;
  json iterations = json::array();
  for (const auto& r : p.iterations) {
    json view = ToJson(r);
    view["gain"] = r.chosen_gain;  // the gain of the view taken
    iterations.push_back(std::move(view));
  }
  json report{{"task_id", p.task_id},
                    {"scenario", task.scene},
                    {"method", p.method},
                    {"seed", task.seed},
                    {"iterations", static_cast<int>(p.iterations.size())},
                    {"initial_unknown_voxels", p.initial_unknown_voxels},
                    {"contacts", p.contacts},
                    {"wall_s", p.wall_s},
                    {"restarts", p.restarts},
                    {"finished", p.finished},
                    {"stop_reason", p.stop_reason},
                    {"views_per_scoring", task.views.views_per_poi() * static_cast<int>(task.pois.size())},
                    {"virtual_camera", {task.virtual_camera.width, task.virtual_camera.height, task.virtual_camera.f_px}},
                    {"machine", MachineDescription()},
                    {"per_iteration", iterations}};
  json stations = json::array();
  for (const auto& st : p.stations) {
    json per_poi = json::object();
    for (const auto& name : st.pois) per_poi[name] = 0;
    for (const auto& r : p.iterations) {
      if (r.station >= 0 && static_cast<size_t>(r.station) < p.stations.size() &&
          &p.stations[static_cast<size_t>(r.station)] == &st && per_poi.contains(r.chosen_poi)) {
        per_poi[r.chosen_poi] = per_poi[r.chosen_poi].get<int>() + 1;
      }
    }
    stations.push_back({{"name", st.name},
                        {"pois", st.pois},
                        {"views", st.views},
                        {"views_per_poi", per_poi},
                        {"initial_unknown_voxels", st.initial_unknown_voxels},
                        {"final_unknown_voxels", st.final_unknown_voxels},
                        {"stop_reason", st.stop_reason}});
  }
  report["stations"] = stations;
  report["unserved_pois"] = p.unserved_pois;
  {
    std::ofstream out(folder + "/report.json");
    out << report.dump(1) << '\n';
    if (!out) throw std::runtime_error("cannot write " + folder + "/report.json");
  }
  PlotUnknownVoxels(p, folder + "/unknown_voxels.png");

  std::ofstream md(folder + "/report.md");
  md << "# NBV task " << p.task_id << " (" << p.method << ", scene " << task.scene << ")\n\n"
     << "- views taken: " << p.iterations.size() << " of at most " << task.max_iterations << "; stopped: "
     << p.stop_reason << "\n"
     << "- reconstruction figures (completeness, Q_t, accuracy): frontel-eval's eval.md (services/eval/README.md)\n"
     << "- contacts with the true scene (simulator): " << p.contacts << "\n"
     << "- wall time: " << Fixed(p.wall_s, 1) << " s" << (p.restarts ? " (" + std::to_string(p.restarts) + " restarts)" : "")
     << "\n- machine: " << MachineDescription() << "\n\n";
  if (!task.stations.empty()) {
    md << "## Stations of the base\n\n"
       << "| station | base (x, y, yaw) | POIs served | views | unknown voxels first / last | stopped |\n"
       << "|---|---|---|---|---|---|\n";
    for (size_t k = 0; k < p.stations.size(); ++k) {
      const auto& st = p.stations[k];
      const TaskStation* spec = k < task.stations.size() ? &task.stations[k] : nullptr;
      std::string pois;
      for (const auto& name : st.pois) pois += (pois.empty() ? "" : ", ") + name;
      md << "| " << st.name << " | "
         << (spec ? Fixed(spec->base_xyz.x(), 2) + ", " + Fixed(spec->base_xyz.y(), 2) + ", " +
                        Fixed(spec->base_rpy_deg.z(), 0) + " deg"
                  : std::string("-"))
         << " | " << (pois.empty() ? "-" : pois) << " | " << st.views << " | " << st.initial_unknown_voxels << " / "
         << st.final_unknown_voxels << " | " << st.stop_reason << " |\n";
    }
    if (!p.unserved_pois.empty()) {
      md << "\nPOIs no station served (reachable from none):";
      for (const auto& name : p.unserved_pois) md << " " << name;
      md << "\n";
    }
    md << "\nCompleteness per POI (ground truth): frontel-eval's eval.md, table \"Per POI\".\n\n";
  }
  md << "## Views (paper Table II phases, s)\n\n"
     << "| view | station | gain | best gain | POI | candidate | attempts | score | ik | planning | execution | observe | map | "
        "unknown voxels | surfels | frontels |\n"
     << "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  auto phase = [](const IterationRecord& r, const char* name) {
    const auto it = r.phase_s.find(name);
    return it == r.phase_s.end() ? std::string("-") : Fixed(it->second, 2);
  };
  for (const auto& r : p.iterations) {
    const std::string station = r.station >= 0 && static_cast<size_t>(r.station) < p.stations.size()
                                    ? p.stations[static_cast<size_t>(r.station)].name
                                    : std::string("-");
    md << "| " << r.iteration << " | " << station << " | " << r.chosen_gain << " | " << r.best_gain << " | " << r.chosen_poi << " | "
       << r.chosen_view << " | " << r.attempts << " | " << phase(r, "score") << " | " << phase(r, "ik") << " | "
       << phase(r, "planning") << " | " << phase(r, "execution") << " | " << phase(r, "observe") << " | "
       << phase(r, "map") << " | " << r.unknown_voxels << " | " << r.surfels << " | " << r.frontels << " |\n";
  }
  md << "\nScoring phases per view (the scorer's own timings):\n\n";
  for (const auto& r : p.iterations) {
    md << "- view " << r.iteration << ":";
    for (const auto& [name, s] : r.phase_s) {
      if (name.rfind("score.", 0) == 0) md << " " << name.substr(6) << " " << Fixed(s, 3) << " s;";
    }
    if (!r.failures.empty()) {
      md << " refused candidates:";
      for (const auto& [why, n] : r.failures) md << " " << why << " x" << n << ";";
    }
    md << "\n";
  }
  md << "\n## Unknown voxels in the POIs (paper Fig. 7)\n\n![unknown voxels](unknown_voxels.png)\n\n"
     << "Renders of the surfels and frontels after each view (paper Fig. 6, 8: `map_<i>.png`) and of each "
        "chosen view's predicted o_ij (Fig. 10: `view_<i>_oij.png`) are frontel-scorer report-renders' "
        "(services/scorer/README.md), in its --out folder with its renders.md (the demo: "
        "`$FRONTEL_RUN_DIR/renders/`).\n";
  if (!md) throw std::runtime_error("cannot write " + folder + "/report.md");
}

}  // namespace frontel::executive
