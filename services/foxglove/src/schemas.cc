#include "frontel/foxglove/schemas.h"

#include <nlohmann/json.hpp>
#include <stdexcept>

namespace frontel::foxglove {
namespace {

using nlohmann::json;

json Num() { return {{"type", "number"}}; }
json Int() { return {{"type", "integer"}, {"minimum", 0}}; }
json Str() { return {{"type", "string"}}; }
json Bool() { return {{"type", "boolean"}}; }
json Obj(const std::string& title, json properties) {
  json required = json::array();
  for (auto it = properties.begin(); it != properties.end(); ++it) required.push_back(it.key());
  return {
      {"title", title}, {"type", "object"}, {"properties", std::move(properties)}, {"required", required}};
}
json Arr(json items) { return {{"type", "array"}, {"items", std::move(items)}}; }
json Time() {
  return {{"type", "object"},
          {"title", "time"},
          {"properties",
           {{"sec", Int()}, {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}},
          {"required", {"sec", "nsec"}}};
}
json Duration() {
  return {{"type", "object"},
          {"title", "duration"},
          {"properties",
           {{"sec", {{"type", "integer"}}},
            {"nsec", {{"type", "integer"}, {"minimum", 0}, {"maximum", 999999999}}}}},
          {"required", {"sec", "nsec"}}};
}
json Vector3() { return Obj("foxglove.Vector3", {{"x", Num()}, {"y", Num()}, {"z", Num()}}); }
json Point3() { return Obj("foxglove.Point3", {{"x", Num()}, {"y", Num()}, {"z", Num()}}); }
json Quaternion() {
  return Obj("foxglove.Quaternion", {{"x", Num()}, {"y", Num()}, {"z", Num()}, {"w", Num()}});
}
json Color() { return Obj("foxglove.Color", {{"r", Num()}, {"g", Num()}, {"b", Num()}, {"a", Num()}}); }
json Pose() { return Obj("foxglove.Pose", {{"position", Vector3()}, {"orientation", Quaternion()}}); }
json Enum(const std::string& title, const std::vector<std::pair<std::string, int>>& values) {
  json one_of = json::array();
  for (const auto& [name, value] : values) one_of.push_back({{"title", name}, {"const", value}});
  return {{"title", title}, {"oneOf", one_of}};
}

json SceneUpdate() {
  const json arrow = Obj("foxglove.ArrowPrimitive", {{"pose", Pose()},
                                                     {"shaft_length", Num()},
                                                     {"shaft_diameter", Num()},
                                                     {"head_length", Num()},
                                                     {"head_diameter", Num()},
                                                     {"color", Color()}});
  const json cube =
      Obj("foxglove.CubePrimitive", {{"pose", Pose()}, {"size", Vector3()}, {"color", Color()}});
  const json sphere =
      Obj("foxglove.SpherePrimitive", {{"pose", Pose()}, {"size", Vector3()}, {"color", Color()}});
  const json cylinder = Obj("foxglove.CylinderPrimitive", {{"pose", Pose()},
                                                           {"size", Vector3()},
                                                           {"bottom_scale", Num()},
                                                           {"top_scale", Num()},
                                                           {"color", Color()}});
  const json line =
      Obj("foxglove.LinePrimitive",
          {{"type", Enum("foxglove.LineType", {{"LINE_STRIP", 0}, {"LINE_LOOP", 1}, {"LINE_LIST", 2}})},
           {"pose", Pose()},
           {"thickness", Num()},
           {"scale_invariant", Bool()},
           {"points", Arr(Point3())},
           {"color", Color()},
           {"colors", Arr(Color())},
           {"indices", Arr(Int())}});
  const json triangles = Obj("foxglove.TriangleListPrimitive", {{"pose", Pose()},
                                                                {"points", Arr(Point3())},
                                                                {"color", Color()},
                                                                {"colors", Arr(Color())},
                                                                {"indices", Arr(Int())}});
  const json text = Obj("foxglove.TextPrimitive", {{"pose", Pose()},
                                                   {"billboard", Bool()},
                                                   {"font_size", Num()},
                                                   {"scale_invariant", Bool()},
                                                   {"color", Color()},
                                                   {"text", Str()}});
  const json model =
      Obj("foxglove.ModelPrimitive", {{"pose", Pose()},
                                      {"scale", Vector3()},
                                      {"color", Color()},
                                      {"override_color", Bool()},
                                      {"url", Str()},
                                      {"media_type", Str()},
                                      {"data", {{"type", "string"}, {"contentEncoding", "base64"}}}});
  const json entity =
      Obj("foxglove.SceneEntity",
          {{"timestamp", Time()},
           {"frame_id", Str()},
           {"id", Str()},
           {"lifetime", Duration()},
           {"frame_locked", Bool()},
           {"metadata", Arr(Obj("foxglove.KeyValuePair", {{"key", Str()}, {"value", Str()}}))},
           {"arrows", Arr(arrow)},
           {"cubes", Arr(cube)},
           {"spheres", Arr(sphere)},
           {"cylinders", Arr(cylinder)},
           {"lines", Arr(line)},
           {"triangles", Arr(triangles)},
           {"texts", Arr(text)},
           {"models", Arr(model)}});
  const json deletion =
      Obj("foxglove.SceneEntityDeletion",
          {{"timestamp", Time()},
           {"type", Enum("foxglove.SceneEntityDeletionType", {{"MATCHING_ID", 0}, {"ALL", 1}})},
           {"id", Str()}});
  return Obj("foxglove.SceneUpdate", {{"deletions", Arr(deletion)}, {"entities", Arr(entity)}});
}

json FrameTransforms() {
  const json transform = Obj("foxglove.FrameTransform", {{"timestamp", Time()},
                                                         {"parent_frame_id", Str()},
                                                         {"child_frame_id", Str()},
                                                         {"translation", Vector3()},
                                                         {"rotation", Quaternion()}});
  return Obj("foxglove.FrameTransforms", {{"transforms", Arr(transform)}});
}

json RawImage() {
  return Obj("foxglove.RawImage", {{"timestamp", Time()},
                                   {"frame_id", Str()},
                                   {"width", Int()},
                                   {"height", Int()},
                                   {"encoding", Str()},
                                   {"step", Int()},
                                   {"data", {{"type", "string"}, {"contentEncoding", "base64"}}}});
}

json Log() {
  return Obj("foxglove.Log",
             {{"timestamp", Time()},
              {"level",
               Enum("foxglove.LogLevel",
                    {{"UNKNOWN", 0}, {"DEBUG", 1}, {"INFO", 2}, {"WARNING", 3}, {"ERROR", 4}, {"FATAL", 5}})},
              {"message", Str()},
              {"name", Str()},
              {"file", Str()},
              {"line", Int()}});
}

}  // namespace

std::vector<std::string> FoxgloveSchemaNames() {
  return {"foxglove.SceneUpdate", "foxglove.FrameTransforms", "foxglove.RawImage", "foxglove.Log"};
}

std::string FoxgloveSchema(const std::string& name) {
  if (name == "foxglove.SceneUpdate") return SceneUpdate().dump();
  if (name == "foxglove.FrameTransforms") return FrameTransforms().dump();
  if (name == "foxglove.RawImage") return RawImage().dump();
  if (name == "foxglove.Log") return Log().dump();
  throw std::invalid_argument("no Foxglove schema '" + name + "' in frontel-foxglove");
}

}  // namespace frontel::foxglove
