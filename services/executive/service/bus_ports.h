#pragma once
// The NBV loop's ports on the bus (DESIGN §4): SCORE_REQUEST to the scorer
// shards (SRP) or the tsdf (RCP/RCV), ARM_TRAJECTORY / ARM_STATUS and
// JOINT_STATE, BASE_MOVE / BASE_STATE (a mobile base), POI_INIT and OBSERVE answered by TSDF_ACK, MAP_STATUS for the
// map version holding a delta, COLLISION_MAP, TSDF_STATUS for the volume
// grid, TASK_STATUS / CANDIDATE_VIEWS / TASK_COMMAND for the operator.
// Every request goes through common's one retry mechanism (RetryUntil,
// frontel/bus/request.h) with the same id on every attempt; every wait
// ends on an abort (TASK_COMMAND abort, SIGINT/SIGTERM) with TaskAborted.

#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "frontel/arm_status_t.hpp"
#include "frontel/base_state_t.hpp"
#include "frontel/bus/bus.h"
#include "frontel/bus/request.h"
#include "frontel/collision_map_t.hpp"
#include "frontel/common/system_config.h"
#include "frontel/executive/nbv_ports.h"
#include "frontel/joint_state_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "services/executive/service/task_config.h"

namespace frontel::executive {

class NbvBusPorts final : public ScorePort, public ArmPort, public ObservePort, public StatusPort {
 public:
  NbvBusPorts(Bus& bus, const ChannelNames& channels, const TaskSpec& task, const ExecutiveParams& params,
              const robot::RobotModel& robot);
  ~NbvBusPorts() override;
  NbvBusPorts(const NbvBusPorts&) = delete;
  NbvBusPorts& operator=(const NbvBusPorts&) = delete;

  Scores Score(const ScoreQuery& query) override;

  ArmReading Read() override;
  std::string Execute(const JointTrajectory& trajectory, double* seconds) override;
  int Contacts() const override { return static_cast<int>(contact_trajectories_.size()); }
  std::string MoveBase(const Eigen::Isometry3d& X_WB, double* seconds) override;

  VolumeGrid AnnouncedGrid() override;
  ObserveAck InitPois(int64_t request_id, const std::vector<Poi>& pois) override;
  ObserveAck Observe(const ObserveQuery& query) override;
  MapVersion WaitMapVersion(int64_t delta_id) override;
  std::shared_ptr<octomap::OcTree> CollisionMap(int64_t observe_request_id) override;

  void Show(const StatusView& status, bool publish_now) override;
  void AnnounceCandidates(const std::vector<Candidate>& candidates) override;
  void WaitWhilePaused() override;

 private:
  /// Waits until done() or timeout_s; TaskAborted on an abort.
  bool Wait(const std::function<bool()>& done, double timeout_s, const char* waiting_for);
  /// Sends with `send` until a TSDF_ACK names request_id.
  request_ack_t RequestAck(const std::string& channel, int64_t request_id, const RetryPolicy& policy,
                           const std::function<void()>& send, const char* what);
  void PublishStatus();

  Bus& bus_;
  ChannelNames channels_;
  const TaskSpec& task_;
  const ExecutiveParams& params_;
  const robot::RobotModel& robot_;
  WaitHooks hooks_;          // every wait ends on an abort
  std::string waiting_for_;  // what the current wait is for (the abort's message)
  std::vector<Bus::SubscriptionId> subscriptions_;
  Bus::TimerId status_timer_ = 0;
  // The latest of each input.
  std::optional<joint_state_t> joint_state_;
  std::map<int64_t, arm_status_t> arm_status_;  // by trajectory id (latest)
  std::set<int64_t> contact_trajectories_;
  std::optional<base_state_t> base_state_;  // the latest BASE_STATE
  std::map<int64_t, request_ack_t> acks_;       // by request id
  std::map<int64_t, std::map<int32_t, score_result_t>> results_;  // request id -> shard -> result
  std::map<int64_t, int64_t> delta_versions_;                     // delta id -> map version
  int64_t map_version_ = -1;
  MapVersion map_size_;  // the latest MAP_STATUS's counts
  std::deque<collision_map_t> collision_maps_;  // the latest few, oldest first
  std::optional<observe_t> last_observe_;      // the latest OBSERVE answered (repeated to get its map again)
  std::optional<tsdf_status_t> tsdf_status_;
  // Task control.
  bool paused_ = false, abort_ = false;
  int64_t last_command_id_ = 0;
  StatusView status_;  // what TASK_STATUS shows
};

}  // namespace frontel::executive
