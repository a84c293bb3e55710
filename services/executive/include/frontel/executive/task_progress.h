#pragma once
// What the NBV task has done so far: written after every completed step to
// a JSON file, so a restarted executive carries on from its last completed
// iteration (DESIGN §7) and the report is made from the same records.

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace frontel::executive {

/// One view taken (the paper's Table II row, plus what the report shows).
struct IterationRecord {
  int iteration = 0;         ///< 1-based view number
  double best_gain = 0;      ///< best predicted gain of the scoring, m^2 or voxels
  std::map<std::string, double> best_gain_by_poi;  ///< the same per POI
  double chosen_gain = 0;    ///< gain of the view taken
  int chosen_view = -1;      ///< index in the scored candidates
  std::string chosen_poi;    ///< POI the view looks at
  std::vector<double> X_WC;  ///< camera pose taken: x y z qw qx qy qz
  std::vector<double> q;     ///< joint positions at the view, rad
  int attempts = 0;          ///< candidates tried, the successful one included
  std::map<std::string, int> failures;  ///< why candidates were refused, by reason
  int64_t unknown_voxels = -1;          ///< unknown voxels left in the POIs after the view
  int64_t map_version = -1;             ///< map version holding the view
  int frames_integrated = 0;
  /// Seconds per phase: "score" (the whole request), its own phases
  /// ("score.render", ...), "ik", "planning", "execution", "observe", "map".
  std::map<std::string, double> phase_s;
  int64_t surfels = -1, frontels = -1;  ///< map size after the view
  int station = 0;                      ///< index of the station the view was taken from
};

/// One station of the base (task_spec.h TaskStation) as visited.
struct StationRecord {
  std::string name;
  std::vector<std::string> pois;        ///< the POIs it served
  int views = 0;                        ///< views taken there
  int64_t initial_unknown_voxels = -1;  ///< unknown voxels in its POIs at its first view
  int64_t final_unknown_voxels = -1;    ///< after its last view
  std::string stop_reason;              ///< why it ended, "" while it runs
  bool done = false;
};

struct TaskProgress {
  std::string task_id;
  std::string method;
  std::string run_folder;    ///< the report folder of this run
  int64_t poi_init_request_id = 0;        ///< of the current station
  int64_t initial_observe_request_id = 0; ///< of the current station
  bool initialised = false;  ///< the current station's POI_INIT and first view done
  int64_t initial_unknown_voxels = -1;
  int64_t map_version = -1;  ///< latest map version the task waited for
  std::vector<IterationRecord> iterations;
  int contacts = 0;            ///< ARM_STATUS contacts reported by the simulator
  double wall_s = 0;           ///< task time across restarts, s
  int restarts = 0;            ///< times the task was resumed
  bool finished = false;
  std::string stop_reason;     ///< why it stopped, "" while running
  size_t station = 0;                 ///< the station being served (index in the task's; 0 without stations)
  std::vector<StationRecord> stations;  ///< those begun so far
  std::vector<std::string> unserved_pois;  ///< POIs no station served (reachable from none)
};

/// One record as JSON (the progress file's and the report's form).
nlohmann::json ToJson(const IterationRecord& record);

/// Writes atomically (temp file + rename). Throws std::runtime_error.
void SaveProgress(const TaskProgress& progress, const std::string& file);
/// Reads a progress file; throws std::runtime_error naming what is wrong.
TaskProgress LoadProgress(const std::string& file);

}  // namespace frontel::executive
