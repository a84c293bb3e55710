#pragma once
// frontel-scorer report-renders: follows an NBV task on the bus and writes
// the pictures of its report (paper Fig. 6, 8, 10) from a replica of Σ/Φ:
//
//   map_<i>.png       the map after view i (0: the first view, before any
//                     chosen one), when TASK_STATUS says view i is done and
//                     names the map version holding it
//   view_<i>_oij.png  the predicted o_ij of view i (eq. 7, colours as Fig.
//                     10), rendered with the virtual sensor, pose and
//                     predicted volume TASK_STATUS gives for it, on the map
//                     version it was scored on (the map before the view);
//                     a refused trajectory's next candidate overwrites it
//   renders.md        the pictures with what they show
//
// A picture is drawn only from the replica at exactly the version asked
// for: one whose version the map has already passed (the follower started
// late, or a sync took longer than the arm's motion) is left out, logged
// and counted (`missed`), never drawn from another map.

#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/config_checks.h"
#include "frontel/common/system_config.h"
#include "frontel/map/map_node.h"
#include "frontel/scorer/map_render.h"
#include "frontel/task_status_t.hpp"
#include "services/scorer/service/scorer_service.h"

namespace frontel::scorer {

struct RenderFollowerCounters {
  int64_t statuses = 0;       ///< TASK_STATUS messages received
  int64_t maps_written = 0;   ///< map_<i>.png
  int64_t views_written = 0;  ///< view_<i>_oij.png (a replaced target counts again)
  int64_t missed = 0;         ///< pictures left out: the map had passed their version
  int64_t failed = 0;         ///< pictures that could not be drawn or written (logged)
};

class RenderFollower {
 public:
  /// Writes into out_dir (created); params.report_renders, with the
  /// replica's params.sync and culling cells params.cull_cell_m.
  /// client_id: the replica's sync client id.
  RenderFollower(Bus& bus, const ChannelNames& channels, const ScorerParams& params, std::string out_dir,
                 std::string client_id, Heartbeat* heartbeat = nullptr);
  ~RenderFollower();
  RenderFollower(const RenderFollower&) = delete;
  RenderFollower& operator=(const RenderFollower&) = delete;

  /// Draws what is due and whose map version the replica holds (a bus timer
  /// calls it; tests may too).
  void Poll();

  const RenderFollowerCounters& counters() const { return counters_; }
  map::SyncClientNode& sync() { return *sync_; }
  const std::string& out_dir() const { return out_dir_; }

 private:
  /// One view of the task as renders.md lists it.
  struct Entry {
    int64_t map_version = -1;  ///< of map_<i>.png, -1: not drawn
    bool map_missed = false;
    bool has_view = false;  ///< view_<i>_oij.png drawn
    bool view_missed = false;
    std::string poi;
    int32_t view = -1;
    float gain = 0;
    int64_t scored_version = -1;
  };
  struct DueView {
    int iteration = 0;
    task_status_t status;
  };
  void OnStatus(const task_status_t& status);
  bool DrawMap(int iteration, int64_t version);
  bool DrawView(const DueView& due);
  void WriteIndex() const;
  void PutCounters(const Heartbeat::CounterSink& put) const;

  Bus& bus_;
  ChannelNames channels_;
  ScorerParams params_;
  std::string out_dir_;
  Heartbeat* heartbeat_;
  std::unique_ptr<map::SyncClientNode> sync_;
  std::string task_id_;
  std::vector<Sphere> spheres_;
  std::map<int, int64_t> maps_due_;    ///< iteration -> map version
  std::map<int, int32_t> views_done_;  ///< iteration -> candidate drawn (or missed)
  std::optional<DueView> view_due_;
  std::map<int, Entry> entries_;
  RenderFollowerCounters counters_;
  Bus::SubscriptionId subscription_;
  Bus::TimerId poll_timer_;
  Heartbeat::CounterRegistration counters_registration_;  // last: reads the fields above
};

}  // namespace frontel::scorer
