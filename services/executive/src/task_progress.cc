#include "frontel/executive/task_progress.h"

#include <fstream>
#include <stdexcept>

#include "frontel/common/durable_file.h"

namespace frontel::executive {

using nlohmann::json;

// One list of fields per struct: the JSON keys are the field names, and a
// missing key on reading throws (a damaged file).
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(IterationRecord, iteration, best_gain, best_gain_by_poi, chosen_gain, chosen_view,
                                   chosen_poi, X_WC, q, attempts, failures, unknown_voxels, map_version,
                                   frames_integrated, phase_s, surfels, frontels, station)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(StationRecord, name, pois, views, initial_unknown_voxels, final_unknown_voxels,
                                   stop_reason, done)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(TaskProgress, task_id, method, run_folder, poi_init_request_id,
                                   initial_observe_request_id, initialised, initial_unknown_voxels, map_version,
                                   iterations, contacts, wall_s, restarts, finished, stop_reason, station, stations,
                                   unserved_pois)

json ToJson(const IterationRecord& r) { return r; }

void SaveProgress(const TaskProgress& p, const std::string& file) {
  const std::string text = json(p).dump(1) + '\n';
  try {
    WriteFileDurably(file, {{text.data(), text.size()}});
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("task progress: ") + e.what());
  }
}

TaskProgress LoadProgress(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw std::runtime_error("cannot read task progress " + file);
  try {
    return json::parse(in).get<TaskProgress>();
  } catch (const json::exception& e) {
    throw std::runtime_error("task progress " + file + " is damaged: " + e.what());
  }
}

}  // namespace frontel::executive
