#pragma once
// frontel's bus presented to Foxglove: the LCM messages a run publishes (live,
// or read from a log) turned into Foxglove messages on a Sink.
//
//   /map            foxglove.SceneUpdate  one entity per map block ("block/i_j_k"): surfels and frontels
//                                          as triangle lists, frontels coloured apart; only changed
//                                          blocks are sent, an emptied block as a deletion
//   /pois           foxglove.SceneUpdate  POI spheres with their names (TASK_STATUS, POI_INIT)
//   /tsdf_volume    foxglove.SceneUpdate  the TSDF volume's box (TSDF_STATUS)
//   /views          foxglove.SceneUpdate  candidate views of the last scoring as frusta coloured by
//                                          gain (the best max_views_drawn; SCORE_REQUEST + SCORE_RESULT),
//                                          and the chosen view (TASK_STATUS target)
//   /camera_path    foxglove.SceneUpdate  the planned camera path (ARM_TRAJECTORY through FK + hand-eye)
//   /tf             foxglove.FrameTransforms  world -> every URDF link and the camera (JOINT_STATE, FK)
//   /robot          foxglove.SceneUpdate  the links' collision shapes, locked to their frames
//   /depth          foxglove.RawImage     16UC1 depth of DEPTH_FRAME (or DEPTH_RAW), frame "camera"
//   /log            foxglove.Log          heartbeats' new last_error texts (the latest per process retained)
//   <LCM channel>   frontel.<type>        every message of a channel matching generic_channels, as
//                                          JSON of all its fields (lcm_json.h): TASK_STATUS, HEARTBEAT, ...
//
// Times: the Foxglove timestamps are the messages' utime; the log time
// (MCAP) is when the message was received or recorded.

#include <Eigen/Geometry>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <string>

#include "frontel/common/config_checks.h"
#include "frontel/common/system_config.h"
#include "frontel/foxglove/scene.h"
#include "frontel/foxglove/sink.h"
#include "frontel/map/sync_client.h"
#include "frontel/robot/robot_model.h"
#include "frontel/score_request_t.hpp"
#include "frontel/score_result_t.hpp"
#include "frontel/task_status_t.hpp"

namespace frontel::foxglove {

struct BridgeParams {
  double transforms_rate_hz = 20;       ///< /tf at most this often
  double depth_rate_hz = 2;             ///< /depth at most this often
  int max_views_drawn = 300;            ///< /views: the best this-many candidates
  double frustum_depth_m = 0.05;        ///< /views: frustum length
  std::string generic_channels = ".*";  ///< LCM channels (regex) also shown as JSON of all their fields
  int generic_max_message_bytes =
      4 * 1024 * 1024;  ///< larger messages are not shown as generic JSON (counted)
  bool robot = true;    ///< /tf and /robot from the URDF of the `robot` config section

  template <class V>
  void Visit(V& v) {
    v("transforms_rate_hz", transforms_rate_hz, "/tf (arm link transforms) at most this often, Hz",
      config::Positive<double>());
    v("depth_rate_hz", depth_rate_hz, "/depth images at most this often, Hz", config::Positive<double>());
    v("max_views_drawn", max_views_drawn, "/views: draw the best this-many candidate views",
      config::InRange<int>(0, 100000));
    v("frustum_depth_m", frustum_depth_m, "/views: length of a drawn view frustum, m",
      config::Positive<double>());
    v("generic_channels", generic_channels,
      "LCM channels (an ECMAScript regex) also shown as JSON of every field", config::NonEmpty());
    v("generic_max_message_bytes", generic_max_message_bytes,
      "messages larger than this are not shown as generic JSON, bytes", config::Positive<int>());
    v("robot", robot, "show the arm (/tf, /robot) from the URDF of the robot section");
  }
};

struct BridgeCounters {
  int64_t messages = 0;         ///< LCM messages seen
  int64_t undecodable = 0;      ///< of a known type but failing its check or decode
  int64_t unknown_type = 0;     ///< no frontel type has the fingerprint
  int64_t generic_skipped = 0;  ///< over generic_max_message_bytes
  int64_t blocks_sent = 0;      ///< map block entities (and deletions) published
  int64_t handler_errors = 0;   ///< exceptions while presenting a message
  std::string last_error;
};

class Bridge {
 public:
  /// robot: nullptr = no arm shown. X_FC: hand-eye (camera in the flange frame).
  Bridge(Sink& sink, const ChannelNames& channels, BridgeParams params, const robot::RobotModel* robot,
         const Eigen::Isometry3d& X_FC);

  /// One LCM message (whole, fingerprint first). Never throws: a bad message is counted.
  void OnMessage(const std::string& channel, const uint8_t* data, size_t size, uint64_t log_time_ns);
  /// A map block changed (block: its new contents, nullptr or empty = gone).
  /// Built only while the sink wants /map (a live client subscribed; always
  /// for a file) unless `always`: the live bridge sends the whole replica
  /// again when a client subscribes (main.cc), so an unwatched map costs nothing.
  void OnBlock(const map::BlockKey& key, const map::Block* block, uint64_t log_time_ns, bool always = false);
  /// The sink's channel of /map.
  int map_topic() { return Topic("/map", "foxglove.SceneUpdate"); }

  const BridgeCounters& counters() const { return counters_; }

 private:
  void Dispatch(const std::string& channel, const uint8_t* data, size_t size, uint64_t log_ns);
  void PublishPois(uint64_t log_ns, uint64_t time_ns, const std::vector<PoiView>& pois);
  void PublishViews(uint64_t log_ns, int64_t request_id);
  void PublishChosen(uint64_t log_ns, const task_status_t& status);
  void PublishRobotGeometry(uint64_t log_ns, uint64_t time_ns);
  int Topic(const std::string& topic, const std::string& schema_name);

  Sink& sink_;
  ChannelNames channels_;
  BridgeParams params_;
  std::regex generic_;
  const robot::RobotModel* robot_;
  Eigen::Isometry3d X_FC_;
  Palette palette_;
  BridgeCounters counters_;
  std::map<std::string, int> generic_topics_;       // LCM channel -> its generic topic
  std::map<std::string, int> topics_;               // the typed topics
  std::map<std::string, std::string> last_errors_;  // heartbeat instance -> last_error shown
  std::string pois_shown_;                          // the POIs last published (JSON), to send changes only
  uint64_t last_tf_ns_ = 0, last_depth_ns_ = 0;
  bool robot_geometry_sent_ = false;
  std::optional<score_request_t> request_;  // the last scoring's views
  std::map<int32_t, float> gains_;          // its gains so far, by view index
  std::string chosen_shown_ = "none";       // nothing to delete before a first chosen view
};

/// µs -> ns (0 and negative: 0).
inline uint64_t UtimeToNs(int64_t utime) { return utime > 0 ? static_cast<uint64_t>(utime) * 1000ull : 0; }

}  // namespace frontel::foxglove
