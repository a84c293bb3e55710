#include "services/foxglove/service/bridge.h"

#include <algorithm>
#include <opencv2/core.hpp>

#include "frontel/bus/depth_image.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"
#include "frontel/foxglove/schemas.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/joint_state_t.hpp"
#include "frontel/joint_trajectory_t.hpp"
#include "frontel/poi_init_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "frontel/wire/wire_check.h"
#include "services/foxglove/service/lcm_json.h"

namespace frontel::foxglove {

using nlohmann::json;

namespace {

constexpr char kSceneUpdate[] = "foxglove.SceneUpdate";

template <class Msg>
bool DecodeAs(const uint8_t* data, size_t size, Msg& msg, std::string* why) {
  if (!wire::CheckEncoded<Msg>(data, size, why)) return false;
  try {
    if (msg.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size)) return true;
  } catch (const std::exception& e) {
    *why = e.what();
    return false;
  }
  *why = "truncated or trailing bytes";
  return false;
}

uint64_t Fingerprint(const uint8_t* data, size_t size) {
  uint64_t hash = 0;
  for (size_t i = 0; i < 8 && i < size; ++i) hash = (hash << 8) | data[i];
  return hash;
}

template <class Msg>
bool Is(const uint8_t* data, size_t size) {
  return size >= 8 && Fingerprint(data, size) == static_cast<uint64_t>(Msg::getHash());
}

Eigen::Isometry3d PoseOf(const pose_t& p) {
  Eigen::Quaterniond q(p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3]);
  if (!(q.norm() > 0.5)) q = Eigen::Quaterniond::Identity();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = q.normalized().toRotationMatrix();
  X.translation() = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]);
  return X;
}

}  // namespace

Bridge::Bridge(Sink& sink, const ChannelNames& channels, BridgeParams params, const robot::RobotModel* robot,
               const Eigen::Isometry3d& X_FC)
    : sink_(sink),
      channels_(channels),
      params_(std::move(params)),
      generic_(params_.generic_channels, std::regex::ECMAScript),
      robot_(params_.robot ? robot : nullptr),
      X_FC_(X_FC) {
  for (const char* t : {"/map", "/pois", "/tsdf_volume", "/views", "/camera_path"}) Topic(t, kSceneUpdate);
  if (robot_) {
    Topic("/tf", "foxglove.FrameTransforms");
    Topic("/robot", kSceneUpdate);
  }
  Topic("/depth", "foxglove.RawImage");
  Topic("/log", "foxglove.Log");
}

int Bridge::Topic(const std::string& topic, const std::string& schema_name) {
  auto it = topics_.find(topic);
  if (it != topics_.end()) return it->second;
  return topics_[topic] = sink_.Channel(topic, schema_name, FoxgloveSchema(schema_name));
}

void Bridge::OnMessage(const std::string& channel, const uint8_t* data, size_t size, uint64_t log_ns) {
  ++counters_.messages;
  try {
    Dispatch(channel, data, size, log_ns);
  } catch (const std::exception& e) {
    ++counters_.handler_errors;
    counters_.last_error = channel + ": " + e.what();
  }
}

void Bridge::Dispatch(const std::string& channel, const uint8_t* data, size_t size, uint64_t log_ns) {
  const LcmJsonType* type = FindLcmType(data, size);
  if (!type) {
    ++counters_.unknown_type;
    counters_.last_error = channel + ": fingerprint of no frontel type";
    return;
  }
  std::string why;
  auto bad = [&](const char* what) {
    ++counters_.undecodable;
    counters_.last_error =
        channel + ": " + std::to_string(size) + " bytes do not decode as " + what + ": " + why;
  };

  if (std::regex_match(channel, generic_)) {
    if (size > static_cast<size_t>(params_.generic_max_message_bytes)) {
      ++counters_.generic_skipped;
    } else {
      auto it = generic_topics_.find(channel);
      const int topic = it != generic_topics_.end()
                            ? it->second
                            : (generic_topics_[channel] = sink_.Channel(channel, type->name, type->schema));
      if (sink_.Wanted(topic)) {
        json j;
        if (!type->to_json(data, size, &j, &why)) {
          bad(type->name.c_str());
          return;
        }
        const uint64_t time_ns = j.is_object() && j.contains("utime") && j["utime"].is_number_integer()
                                     ? UtimeToNs(j["utime"])
                                     : log_ns;
        sink_.Publish(topic, log_ns, time_ns, j.dump(), "latest");
      }
    }
  }

  if (Is<task_status_t>(data, size)) {
    task_status_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("task_status_t");
    std::vector<PoiView> pois;
    for (const poi_t& p : m.pois)
      pois.push_back({p.name, {p.center_W[0], p.center_W[1], p.center_W[2]}, p.radius_m});
    if (!pois.empty()) PublishPois(log_ns, UtimeToNs(m.utime), pois);
    PublishChosen(log_ns, m);
  } else if (Is<poi_init_t>(data, size)) {
    poi_init_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("poi_init_t");
    std::vector<PoiView> pois;
    for (const poi_t& p : m.pois)
      pois.push_back({p.name, {p.center_W[0], p.center_W[1], p.center_W[2]}, p.radius_m});
    PublishPois(log_ns, UtimeToNs(m.utime), pois);
  } else if (Is<tsdf_status_t>(data, size)) {
    tsdf_status_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("tsdf_status_t");
    const Eigen::Vector3d c(m.center_W[0], m.center_W[1], m.center_W[2]);
    const json update =
        SceneUpdateJson({VolumeEntity(UtimeToNs(m.utime), c, m.resolution * m.voxel_m, palette_)});
    sink_.Publish(Topic("/tsdf_volume", kSceneUpdate), log_ns, UtimeToNs(m.utime), update.dump(), "volume");
  } else if (Is<score_request_t>(data, size)) {
    score_request_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("score_request_t");
    if (!request_ || request_->request_id != m.request_id) {
      request_ = std::move(m);
      gains_.clear();
    }
  } else if (Is<score_result_t>(data, size)) {
    score_result_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("score_result_t");
    if (request_ && m.request_id == request_->request_id && m.status == score_result_t::STATUS_OK) {
      for (int i = 0; i < m.num_views; ++i) {
        if (m.view_indices[i] >= 0 && m.view_indices[i] < request_->num_views)
          gains_[m.view_indices[i]] = m.gains[i];
      }
      PublishViews(log_ns, m.request_id);
    }
  } else if (Is<joint_state_t>(data, size) && robot_) {
    joint_state_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("joint_state_t");
    const uint64_t t = UtimeToNs(m.utime);
    if (!robot_geometry_sent_) PublishRobotGeometry(log_ns, t);
    const int topic = Topic("/tf", "foxglove.FrameTransforms");
    if (last_tf_ns_ && log_ns < last_tf_ns_ + static_cast<uint64_t>(1e9 / params_.transforms_rate_hz)) return;
    if (!sink_.Wanted(topic)) return;
    Eigen::VectorXd q(robot_->num_joints());
    const auto names = robot_->joint_names();
    for (int j = 0; j < robot_->num_joints(); ++j) {
      auto it = std::find(m.names.begin(), m.names.end(), names[j]);
      if (it == m.names.end()) {
        why = "no joint " + names[j];
        return bad("the robot's joint state");
      }
      q[j] = m.position[static_cast<size_t>(it - m.names.begin())];
    }
    last_tf_ns_ = log_ns;
    std::vector<Transform> transforms;
    const auto poses = robot_->LinkPoses(q);
    for (size_t i = 0; i < poses.size(); ++i)
      transforms.push_back({kWorldFrame, robot_->links()[i].link, poses[i]});
    transforms.push_back({kWorldFrame, "camera", robot_->Flange(q) * X_FC_});
    sink_.Publish(topic, log_ns, t, FrameTransformsJson(t, transforms).dump(), "latest");
  } else if (Is<joint_trajectory_t>(data, size) && robot_) {
    joint_trajectory_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("joint_trajectory_t");
    const auto names = robot_->joint_names();
    std::vector<int> index;
    for (const auto& n : names) {
      auto it = std::find(m.joint_names.begin(), m.joint_names.end(), n);
      if (it == m.joint_names.end()) {
        why = "no joint " + n;
        return bad("the robot's trajectory");
      }
      index.push_back(static_cast<int>(it - m.joint_names.begin()));
    }
    std::vector<Eigen::Vector3d> path;
    for (const auto& point : m.points) {
      Eigen::VectorXd q(robot_->num_joints());
      for (int j = 0; j < robot_->num_joints(); ++j) q[j] = point.positions[static_cast<size_t>(index[j])];
      path.push_back((robot_->Flange(q) * X_FC_).translation());
    }
    const uint64_t t = UtimeToNs(m.utime);
    sink_.Publish(Topic("/camera_path", kSceneUpdate), log_ns, t,
                  SceneUpdateJson({PathEntity(t, path, palette_)}).dump(), "path");
  } else if (Is<heartbeat_t>(data, size)) {
    heartbeat_t m;
    if (!DecodeAs(data, size, m, &why)) return bad("heartbeat_t");
    std::string& shown = last_errors_[m.instance];
    if (!m.last_error.empty() && m.last_error != shown) {
      const LogLevel level = m.state == heartbeat_t::STATE_DEGRADED ? LogLevel::kError : LogLevel::kWarning;
      const uint64_t t = UtimeToNs(m.utime);
      sink_.Publish(Topic("/log", "foxglove.Log"), log_ns, t,
                    LogJson(t, level, m.last_error, m.instance).dump(),
                    m.instance);  // retained: a viewer joining later sees each process's latest error
    }
    shown = m.last_error;
  } else if (Is<depth_frame_t>(data, size) || Is<depth_image_t>(data, size)) {
    const int topic = Topic("/depth", "foxglove.RawImage");
    if (last_depth_ns_ && log_ns < last_depth_ns_ + static_cast<uint64_t>(1e9 / params_.depth_rate_hz))
      return;
    if (!sink_.Wanted(topic)) return;
    depth_image_t image;
    if (Is<depth_frame_t>(data, size)) {
      depth_frame_t m;
      if (!DecodeAs(data, size, m, &why)) return bad("depth_frame_t");
      image = std::move(m.image);
    } else if (!DecodeAs(data, size, image, &why)) {
      return bad("depth_image_t");
    }
    const cv::Mat depth = DecodeDepth(image);  // validates sizes against the intrinsics first
    last_depth_ns_ = log_ns;
    const cv::Mat continuous = depth.isContinuous() ? depth : depth.clone();
    const uint64_t t = UtimeToNs(image.sensor_utime > 0 ? image.sensor_utime : image.utime);
    sink_.Publish(
        topic, log_ns, t,
        RawImage16Json(t, "camera", continuous.cols, continuous.rows, continuous.ptr<uint16_t>()).dump(),
        "latest");
  }
}

void Bridge::OnBlock(const map::BlockKey& key, const map::Block* block, uint64_t log_ns, bool always) {
  const std::string id = BlockId(key[0], key[1], key[2]);
  const int topic = Topic("/map", kSceneUpdate);
  if (!always && !sink_.Wanted(topic)) return;
  json update;
  if (!block || block->empty()) {
    update = SceneUpdateJson(json::array(), json::array({DeletionJson(log_ns, id)}));
  } else {
    std::vector<Disk> surfels, frontels;
    surfels.reserve(block->surfels.size());
    frontels.reserve(block->frontels.size());
    for (const auto& e : block->surfels) surfels.push_back({e.position_W, e.normal_W, e.radius_m});
    for (const auto& e : block->frontels) frontels.push_back({e.position_W, e.normal_W, e.radius_m});
    update = SceneUpdateJson({BlockEntity(log_ns, id, surfels, frontels, block->version, palette_)});
  }
  ++counters_.blocks_sent;
  sink_.Publish(topic, log_ns, log_ns, update.dump(), id);
}

void Bridge::PublishPois(uint64_t log_ns, uint64_t time_ns, const std::vector<PoiView>& pois) {
  const json update = SceneUpdateJson({PoiEntity(time_ns, pois, palette_)});
  json without_time = update;
  without_time["entities"][0].erase("timestamp");
  for (auto& t : without_time["entities"][0]["texts"]) t.erase("pose");
  const std::string shown = without_time.dump();
  if (shown == pois_shown_) return;
  pois_shown_ = shown;
  sink_.Publish(Topic("/pois", kSceneUpdate), log_ns, time_ns, update.dump(), "pois");
}

void Bridge::PublishViews(uint64_t log_ns, int64_t request_id) {
  std::vector<std::pair<float, int32_t>> ranked;
  for (const auto& [view, gain] : gains_) ranked.push_back({gain, view});
  std::sort(ranked.begin(), ranked.end(), [](const auto& a, const auto& b) { return a.first > b.first; });
  if (ranked.size() > static_cast<size_t>(params_.max_views_drawn)) ranked.resize(params_.max_views_drawn);
  std::vector<Frustum> views;
  for (const auto& [gain, view] : ranked) {
    views.push_back({PoseOf(request_->X_WC[static_cast<size_t>(view)]), gain});
  }
  const auto& k = request_->intrinsics;
  const uint64_t t = UtimeToNs(request_->utime);
  json entity =
      ViewsEntity(t, "candidates", views, k.fx, k.fy, k.width, k.height, params_.frustum_depth_m, 1.0);
  entity["metadata"].push_back({{"key", "request_id"}, {"value", std::to_string(request_id)}});
  entity["metadata"].push_back({{"key", "answered"}, {"value", std::to_string(gains_.size())}});
  sink_.Publish(Topic("/views", kSceneUpdate), log_ns, t, SceneUpdateJson({entity}).dump(), "candidates");
}

void Bridge::PublishChosen(uint64_t log_ns, const task_status_t& m) {
  const uint64_t t = UtimeToNs(m.utime);
  json update;
  std::string shown;
  if (m.has_target) {
    const auto& k = m.target_intrinsics;
    if (!(k.fx > 0 && k.fy > 0 && k.width > 0 && k.height > 0)) return;
    std::vector<Frustum> one{{PoseOf(m.target_X_WC), m.target_gain}};
    json entity = ViewsEntity(t, "chosen", one, k.fx, k.fy, k.width, k.height, 3 * params_.frustum_depth_m,
                              4.0, &palette_.chosen);
    entity["metadata"] = json::array({{{"key", "view"}, {"value", std::to_string(m.target_view)}},
                                      {{"key", "poi"}, {"value", m.target_poi}},
                                      {{"key", "gain"}, {"value", std::to_string(m.target_gain)}}});
    shown = entity["lines"].dump() + entity["metadata"].dump();
    update = SceneUpdateJson({entity});
  } else {
    shown = "none";
    update = SceneUpdateJson(json::array(), json::array({DeletionJson(t, "chosen")}));
  }
  if (shown == chosen_shown_) return;
  chosen_shown_ = shown;
  sink_.Publish(Topic("/views", kSceneUpdate), log_ns, t, update.dump(), "chosen");
}

void Bridge::PublishRobotGeometry(uint64_t log_ns, uint64_t time_ns) {
  robot_geometry_sent_ = true;
  json entities = json::array();
  for (const robot::LinkGeometry& link : robot_->links()) {
    json e = EmptyEntity(time_ns, link.link, "link/" + link.link);
    e["frame_locked"] = true;
    for (const robot::CollisionShape& s : link.shapes) {
      const json pose = PoseJson(s.X_LS), color = ColorJson(palette_.link);
      switch (s.type) {
        case robot::CollisionShape::Type::kBox:
          e["cubes"].push_back({{"pose", pose},
                                {"size", {{"x", s.size.x()}, {"y", s.size.y()}, {"z", s.size.z()}}},
                                {"color", color}});
          break;
        case robot::CollisionShape::Type::kCylinder:
          e["cylinders"].push_back(
              {{"pose", pose},
               {"size", {{"x", 2 * s.size.x()}, {"y", 2 * s.size.x()}, {"z", s.size.y()}}},
               {"bottom_scale", 1.0},
               {"top_scale", 1.0},
               {"color", color}});
          break;
        case robot::CollisionShape::Type::kSphere:
          e["spheres"].push_back(
              {{"pose", pose},
               {"size", {{"x", 2 * s.size.x()}, {"y", 2 * s.size.x()}, {"z", 2 * s.size.x()}}},
               {"color", color}});
          break;
      }
    }
    entities.push_back(std::move(e));
  }
  sink_.Publish(Topic("/robot", kSceneUpdate), log_ns, time_ns, SceneUpdateJson(entities).dump(), "links");
}

}  // namespace frontel::foxglove
