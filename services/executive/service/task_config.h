#pragma once
// How the executive does its task (services.frontel-executive in
// system.yaml), and the task's wire forms. The task file itself is
// frontel/executive/task_spec.h.

#include <string>
#include <vector>

#include "frontel/bus/request.h"
#include "frontel/executive/ik.h"
#include "frontel/executive/planner.h"
#include "frontel/executive/task_spec.h"
#include "frontel/executive/time_parametrization.h"
#include "frontel/poi_t.hpp"
#include "frontel/score_request_t.hpp"

namespace frontel::executive {

/// services.frontel-executive.
struct ExecutiveParams {
  IkParams ik;
  CollisionParams collision;
  PlannerParams planner;
  TimingParams timing;
  // Each request is re-sent at its period until answered (frontel-tsdf and
  // the scorers ignore a repeat of one in progress and answer a finished one
  // from their reply caches), so a lost request or reply costs one period,
  // not the whole wait; period x attempts is how long the executive waits
  // in all. At 10 % datagram loss a 30 s period made every lost OBSERVE or
  // TSDF_ACK (about one exchange in five) a 30 s stall.
  RetryPolicy poi_init{2.0, 45};   ///< POI_INIT until TSDF_ACK
  RetryPolicy observe{2.0, 45};    ///< OBSERVE until TSDF_ACK
  int observe_failed_retries = 2;  ///< a failed OBSERVE (too few frames at rest) sent again, new ids
  RetryPolicy score{10.0, 36};     ///< SCORE_REQUEST until every shard answered
  RetryPolicy trajectory{1.0, 5};  ///< ARM_TRAJECTORY until an ARM_STATUS names it
  double map_version_timeout_s = 20.0;  ///< wait for MAP_STATUS to list a delta
  double collision_map_timeout_s = 5.0; ///< wait for the COLLISION_MAP of an OBSERVE
  double arm_timeout_margin_s = 10.0;   ///< beyond the trajectory's duration
  RetryPolicy base_move{5.0, 3};        ///< BASE_MOVE until BASE_STATE names it done or rejected
  double joint_state_timeout_s = 5.0;
  double tsdf_status_timeout_s = 5.0;  ///< wait for TSDF_STATUS (the volume grid) before scoring
  int score_shards = 1;  ///< SRP answers expected per request (services.frontel-scorer.num_shards)
  std::string state_dir = "/tmp/frontel-executive";   ///< resume state per task
  std::string report_dir = "/tmp/frontel-reports";    ///< a folder per run
  double status_period_s = 1.0;

  template <class V>
  void Visit(V& v) {
    v("ik", ik, "inverse kinematics");
    v("collision", collision, "collision checking");
    v("planner", planner, "RRT-Connect");
    v("timing", timing, "trajectory time parametrisation");
    v("poi_init", poi_init, "POI_INIT retries");
    v("observe", observe, "OBSERVE retries");
    v("observe_failed_retries", observe_failed_retries,
      "an OBSERVE frontel-tsdf answers failed (too few frames at rest in time, e.g. a loaded machine) is sent "
      "again this many times under new request ids before the task fails",
      config::InRange<int>(0, 100));
    v("score", score, "SCORE_REQUEST retries");
    v("trajectory", trajectory,
      "ARM_TRAJECTORY re-sends until an ARM_STATUS names it (the arm answers a repeated id with its status, "
      "never runs it twice)");
    v("map_version_timeout_s", map_version_timeout_s, "wait for MAP_STATUS to list a delta id, s",
      config::Positive<double>());
    v("collision_map_timeout_s", collision_map_timeout_s,
      "wait this long for an OBSERVE's COLLISION_MAP, then plan on the previous one, s",
      config::Positive<double>());
    v("arm_timeout_margin_s", arm_timeout_margin_s, "a trajectory may overrun its duration by this, s",
      config::Positive<double>());
    v("base_move", base_move, "BASE_MOVE retries (a mobile base: the task's stations)");
    v("joint_state_timeout_s", joint_state_timeout_s, "wait for JOINT_STATE, s", config::Positive<double>());
    v("tsdf_status_timeout_s", tsdf_status_timeout_s,
      "wait for TSDF_STATUS (frontel-tsdf's volume grid, announced at 1 Hz) before scoring, s",
      config::Positive<double>());
    v("score_shards", score_shards, "SRP scorer shards answering each request", config::InRange<int>(1, 1024));
    v("state_dir", state_dir, "task progress for resuming after a restart", config::NonEmpty());
    v("report_dir", report_dir, "task reports, one folder per run", config::NonEmpty());
    v("status_period_s", status_period_s, "TASK_STATUS period, s", config::Positive<double>());
  }
};

std::vector<poi_t> PoisToLcm(const std::vector<Poi>& pois);

/// score_request_t::METHOD_* of a scoring (METHOD_INVALID for random: nothing scores).
int8_t MethodToLcm(ScoringMethod method);

}  // namespace frontel::executive
