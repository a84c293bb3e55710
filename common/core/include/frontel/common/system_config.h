#pragma once
// The system configuration, config/system.yaml: the LCM bus, every channel
// name, and one section per process under `services:` that each process reads
// into its own Params.

#include <string>
#include <vector>

#include "frontel/common/config.h"

namespace frontel {

/// The LCM bus and how large messages travel on it.
struct BusParams {
  /// ttl=0 keeps traffic on this host; recv_buf_size lets 1 MB messages
  /// through (LCM 1.3.1 otherwise keeps the kernel's small default).
  std::string lcm_url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
  double heartbeat_period_s = 1.0;
  int chunk_size_bytes = 262144;
  double chunk_timeout_s = 5.0;
  int max_payload_bytes = 256 * 1024 * 1024;
  int max_pending_chunk_bytes = 512 * 1024 * 1024;

  template <class V>
  void Visit(V& v) {
    v("lcm_url", lcm_url, "LCM provider URL (LCM_DEFAULT_URL in the environment overrides it)",
      config::NonEmpty());
    v("heartbeat_period_s", heartbeat_period_s, "HEARTBEAT publication period, s",
      config::Positive<double>());
    v("chunk_size_bytes", chunk_size_bytes, "largest piece of a chunked payload, bytes (keep under 1 MB)",
      config::InRange<int>(1024, 1000000));
    v("chunk_timeout_s", chunk_timeout_s, "an incomplete chunked payload is dropped after this, s",
      config::Positive<double>());
    v("max_payload_bytes", max_payload_bytes, "largest chunked payload accepted, bytes",
      config::Positive<int>());
    v("max_pending_chunk_bytes", max_pending_chunk_bytes,
      "memory held by incomplete chunked payloads before the oldest is dropped, bytes",
      config::Positive<int>());
  }
};

/// Every LCM channel name (DESIGN.md §1-2).
struct ChannelNames {
  std::string heartbeat = "HEARTBEAT";
  std::string joint_state = "JOINT_STATE";
  std::string arm_trajectory = "ARM_TRAJECTORY";
  std::string arm_status = "ARM_STATUS";
  std::string arm_stop = "ARM_STOP";
  std::string base_move = "BASE_MOVE";
  std::string base_state = "BASE_STATE";
  std::string depth_raw = "DEPTH_RAW";
  std::string depth_frame = "DEPTH_FRAME";
  std::string poi_init = "POI_INIT";
  std::string observe = "OBSERVE";
  std::string tsdf_ack = "TSDF_ACK";
  std::string tsdf_status = "TSDF_STATUS";
  std::string map_delta = "MAP_DELTA";
  std::string map_status = "MAP_STATUS";
  std::string map_sync_request = "MAP_SYNC_REQUEST";
  std::string map_sync_reply = "MAP_SYNC_REPLY";
  std::string map_digest = "MAP_DIGEST";
  std::string candidate_views = "CANDIDATE_VIEWS";
  std::string score_request = "SCORE_REQUEST";
  std::string score_result = "SCORE_RESULT";
  std::string collision_map = "COLLISION_MAP";
  std::string task_command = "TASK_COMMAND";
  std::string task_status = "TASK_STATUS";
  std::string bus_probe = "BUS_PROBE";
  std::string bus_probe_large = "BUS_PROBE_LARGE";
  std::string bus_probe_reply = "BUS_PROBE_REPLY";
  std::string pm_info = "PM_INFO";
  std::string pm_orders = "PM_ORDERS";
  std::string pm_orders_sig = "PM_ORDERS_SIG";
  std::string pm_info_sig = "PM_INFO_SIG";
  std::string pm_discover = "PM_DISCOVER";
  std::string pm_output = "PM_OUTPUT";

  template <class V>
  void Visit(V& v) {
    const auto name = config::NonEmpty();
    v("heartbeat", heartbeat, "heartbeat_t, every process at 1 Hz", name);
    v("joint_state", joint_state, "joint_state_t, arm -> sensor, executive", name);
    v("arm_trajectory", arm_trajectory, "joint_trajectory_t, executive -> arm", name);
    v("arm_status", arm_status, "arm_status_t, arm -> executive", name);
    v("arm_stop", arm_stop, "arm_stop_t, operator / arm-check -> arm", name);
    v("base_move", base_move, "base_move_t, executive -> mobile base (frontel-sim)", name);
    v("base_state", base_state, "base_state_t, mobile base -> sensor, executive (none on a fixed base)", name);
    v("depth_raw", depth_raw, "depth_image_t, camera -> sensor", name);
    v("depth_frame", depth_frame, "depth_frame_t, sensor -> tsdf", name);
    v("poi_init", poi_init, "poi_init_t, executive -> tsdf", name);
    v("observe", observe, "observe_t, executive -> tsdf", name);
    v("tsdf_ack", tsdf_ack, "request_ack_t, tsdf -> executive", name);
    v("tsdf_status", tsdf_status, "tsdf_status_t, tsdf at 1 Hz and on a move: the volume and its grid", name);
    v("map_delta", map_delta, "map_delta_t, tsdf -> map", name);
    v("map_status", map_status, "map_status_t, map at 1 Hz", name);
    v("map_sync_request", map_sync_request, "map_sync_request_t, replica -> map", name);
    v("map_sync_reply", map_sync_reply, "map_sync_reply_t, map -> replica", name);
    v("map_digest", map_digest, "map_digest_t, map -> replica", name);
    v("candidate_views", candidate_views, "candidate_views_t, executive -> eval", name);
    v("score_request", score_request, "score_request_t, executive -> scorer, tsdf, eval (oracle)", name);
    v("score_result", score_result, "score_result_t, scorer, tsdf, eval -> executive", name);
    v("collision_map", collision_map, "collision_map_t, tsdf -> executive", name);
    v("task_command", task_command, "task_command_t, user -> executive", name);
    v("task_status", task_status, "task_status_t, executive", name);
    v("bus_probe", bus_probe, "bus_probe_t requests, frontel-bustool ping -> echo", name);
    v("bus_probe_large", bus_probe_large, "chunk_t pieces of large bus_probe_t requests", name);
    v("bus_probe_reply", bus_probe_reply, "bus_probe_t replies, echo -> ping", name);
    v("pm_info", pm_info, "procman deputy_info_t, deputy -> sheriff", name);
    v("pm_orders", pm_orders, "procman orders_t, sheriff -> deputy", name);
    v("pm_orders_sig", pm_orders_sig, "frontel orders_sig_t: HMAC of each orders_t, sheriff -> deputy", name);
    v("pm_info_sig", pm_info_sig, "frontel info_sig_t: HMAC of each deputy_info_t, keyed deputy -> sheriff",
      name);
    v("pm_discover", pm_discover, "procman discovery_t, deputy and sheriff announcements", name);
    v("pm_output", pm_output, "procman output_t, command output, deputy -> sheriff", name);
  }
};

/// The process names that may have a section under `services:`.
const std::vector<std::string>& KnownServices();

class SystemConfig {
 public:
  BusParams bus;
  ChannelNames channels;

  /// Defaults only (no file).
  SystemConfig() = default;

  /// Reads and validates a system.yaml; throws config::ConfigError.
  static SystemConfig LoadFile(const std::string& file);
  static SystemConfig FromYaml(const YAML::Node& root, const std::string& source);

  /// The file it came from, "" for defaults.
  const std::string& source() const { return source_; }

  /// The LCM URL in effect: LCM_DEFAULT_URL from the environment if set, else bus.lcm_url.
  std::string EffectiveLcmUrl() const;

  /// Loads one process's Params from services.<process> (defaults if absent).
  template <class P>
  P ServiceParams(const std::string& process) const {
    return config::Load<P>(services_[process], "services." + process);
  }

  /// Loads the top-level `robot` section (the arm and its camera) into P.
  template <class P>
  P RobotParams() const {
    return config::Load<P>(robot_, "robot");
  }

  /// A path from the config: absolute as is, relative to the folder of
  /// system.yaml (or the working directory for defaults).
  std::string ResolvePath(const std::string& path) const;

  /// "path = value  # doc" lines of the bus and channel settings.
  std::string ToString() const;

 private:
  std::string source_;
  YAML::Node services_ = YAML::Node(YAML::NodeType::Map);
  YAML::Node robot_;
};

/// Finds system.yaml: an explicit path if given, else $FRONTEL_CONFIG, else
/// ./config/system.yaml, else config/system.yaml in the nearest folder above
/// the running executable that has one (the repository, for build/bin). Throws
/// config::ConfigError listing the places tried.
std::string FindSystemConfig(const std::string& explicit_path = "");

}  // namespace frontel
