#pragma once
// The system.yaml of the end-to-end bus tests (nbv_bus_test, chaos_bus_test):
// the repository's, with the small scene, a 128^3 volume, a 15 Hz camera and
// absolute paths, so the services find their files from any folder.

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <string>

#include "support/test_support.h"

namespace frontel::test {

inline void WriteSmallTaskSystem(const std::string& path) {
  const std::string src = SourceDir();
  YAML::Node root = YAML::LoadFile(src + "/config/system.yaml");
  root["robot"]["urdf"] = src + "/config/robots/comau_smart_six.urdf";
  root["services"]["frontel-sim"]["scene"] = src + "/config/scenes/test_small.yaml";
  root["services"]["frontel-sim"]["camera"]["rate_hz"] = 15.0;
  root["services"]["frontel-sim"]["camera"]["renderer"]["shader_dir"] = src + "/shaders";
  root["services"]["frontel-tsdf"]["volume"]["resolution"] = 128;
  root["services"]["frontel-tsdf"]["volume"]["voxel_m"] = 0.0117;
  root["services"]["frontel-executive"]["score"]["timeout_s"] = 20.0;
  std::ofstream(path) << root;
}

}  // namespace frontel::test
