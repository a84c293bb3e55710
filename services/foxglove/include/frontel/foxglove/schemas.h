#pragma once
// JSON Schemas of the Foxglove message types the bridge sends (written from
// Foxglove's schema definitions: same names, fields and types; the
// @foxglove/schemas package's JSON schemas check ours and our messages in
// test/foxglove). No LCM here.

#include <string>
#include <vector>

namespace frontel::foxglove {

/// "foxglove.SceneUpdate", "foxglove.FrameTransforms", "foxglove.RawImage",
/// "foxglove.Log": the JSON Schema text; throws std::invalid_argument for
/// another name.
std::string FoxgloveSchema(const std::string& name);
/// The names FoxgloveSchema knows.
std::vector<std::string> FoxgloveSchemaNames();

}  // namespace frontel::foxglove
