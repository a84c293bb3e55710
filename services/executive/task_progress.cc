#include "services/executive/task_progress.h"

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace frontel::executive {

using nlohmann::json;

json ToJson(const IterationRecord& r) {
  return json{{"iteration", r.iteration},
              {"best_gain", r.best_gain},
              {"best_gain_by_poi", r.best_gain_by_poi},
              {"chosen_gain", r.chosen_gain},
              {"chosen_view", r.chosen_view},
              {"chosen_poi", r.chosen_poi},
              {"X_WC", r.X_WC},
              {"q", r.q},
              {"attempts", r.attempts},
              {"failures", r.failures},
              {"unknown_voxels", r.unknown_voxels},
              {"map_version", r.map_version},
              {"frames_integrated", r.frames_integrated},
              {"phase_s", r.phase_s},
              {"surfels", r.surfels},
              {"frontels", r.frontels},
              {"completeness", r.completeness},
              {"mean_quality", r.mean_quality},
              {"completeness_scan", r.completeness_scan}};
}

namespace {

IterationRecord RecordFromJson(const json& j) {
  IterationRecord r;
  j.at("iteration").get_to(r.iteration);
  j.at("best_gain").get_to(r.best_gain);
  j.at("best_gain_by_poi").get_to(r.best_gain_by_poi);
  j.at("chosen_gain").get_to(r.chosen_gain);
  j.at("chosen_view").get_to(r.chosen_view);
  j.at("chosen_poi").get_to(r.chosen_poi);
  j.at("X_WC").get_to(r.X_WC);
  j.at("q").get_to(r.q);
  j.at("attempts").get_to(r.attempts);
  j.at("failures").get_to(r.failures);
  j.at("unknown_voxels").get_to(r.unknown_voxels);
  j.at("map_version").get_to(r.map_version);
  j.at("frames_integrated").get_to(r.frames_integrated);
  j.at("phase_s").get_to(r.phase_s);
  j.at("surfels").get_to(r.surfels);
  j.at("frontels").get_to(r.frontels);
  j.at("completeness").get_to(r.completeness);
  j.at("mean_quality").get_to(r.mean_quality);
  j.at("completeness_scan").get_to(r.completeness_scan);
  return r;
}

}  // namespace

void SaveProgress(const TaskProgress& p, const std::string& file) {
  json iterations = json::array();
  for (const auto& r : p.iterations) iterations.push_back(ToJson(r));
  const json j{{"task_id", p.task_id},
               {"method", p.method},
               {"run_folder", p.run_folder},
               {"poi_init_request_id", p.poi_init_request_id},
               {"initial_observe_request_id", p.initial_observe_request_id},
               {"initialised", p.initialised},
               {"initial_unknown_voxels", p.initial_unknown_voxels},
               {"map_version", p.map_version},
               {"initial_completeness", p.initial_completeness},
               {"initial_mean_quality", p.initial_mean_quality},
               {"initial_completeness_scan", p.initial_completeness_scan},
               {"scan_truth", p.scan_truth},
               {"iterations", iterations},
               {"contacts", p.contacts},
               {"wall_s", p.wall_s},
               {"restarts", p.restarts},
               {"finished", p.finished},
               {"stop_reason", p.stop_reason}};
  const std::string temp = file + ".tmp";
  {
    std::ofstream out(temp, std::ios::trunc);
    out << j.dump(1) << '\n';
    out.flush();
    if (!out) throw std::runtime_error("cannot write task progress " + temp);
  }
  if (std::rename(temp.c_str(), file.c_str()) != 0) {
    throw std::runtime_error("cannot rename " + temp + " to " + file);
  }
}

TaskProgress LoadProgress(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read task progress " + file);
  try {
    const json j = json::parse(in);
    TaskProgress p;
    j.at("task_id").get_to(p.task_id);
    j.at("method").get_to(p.method);
    j.at("run_folder").get_to(p.run_folder);
    j.at("poi_init_request_id").get_to(p.poi_init_request_id);
    j.at("initial_observe_request_id").get_to(p.initial_observe_request_id);
    j.at("initialised").get_to(p.initialised);
    j.at("initial_unknown_voxels").get_to(p.initial_unknown_voxels);
    j.at("map_version").get_to(p.map_version);
    j.at("initial_completeness").get_to(p.initial_completeness);
    j.at("initial_mean_quality").get_to(p.initial_mean_quality);
    j.at("initial_completeness_scan").get_to(p.initial_completeness_scan);
    j.at("scan_truth").get_to(p.scan_truth);
    for (const auto& r : j.at("iterations")) p.iterations.push_back(RecordFromJson(r));
    j.at("contacts").get_to(p.contacts);
    j.at("wall_s").get_to(p.wall_s);
    j.at("restarts").get_to(p.restarts);
    j.at("finished").get_to(p.finished);
    j.at("stop_reason").get_to(p.stop_reason);
    return p;
  } catch (const json::exception& e) {
    throw std::runtime_error("task progress " + file + " is damaged: " + e.what());
  }
}

}  // namespace frontel::executive
