// The YAML loaders of the config files: the first byte picks one, the rest is
// the file it reads (written to a scratch folder, so the loaders run as the
// processes run them, from a path):
//   0  common's SystemConfig::LoadFile (config/system.yaml: the bus, the
//      channels, the services' sections kept for their own loaders);
//   1  the simulated world's scene loader sim::LoadScene (config/scenes);
//   2  the executive's task loader executive::LoadTask (config/tasks; the
//      scene named by a task resolves against config/scenes).
// Property: bad input is refused with config::ConfigError (naming the key
// or the line); nothing else escapes.

#include <cstdlib>
#include <filesystem>

#include "frontel/common/config.h"
#include "frontel/common/system_config.h"
#include "frontel/executive/task_spec.h"
#include "frontel/sim_world/scene_loader.h"
#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

const char* const kNames[] = {"system.yaml", "scene.yaml", "task.yaml"};

void Load(uint8_t which, const std::string& path) {
  switch (which) {
    case 0:
      (void)SystemConfig::LoadFile(path);
      break;
    case 1:
      (void)sim::LoadScene(path);
      break;
    default:
      (void)executive::LoadTask(path);
      break;
  }
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  namespace fs = std::filesystem;
  std::vector<Seed> seeds;
  const std::pair<uint8_t, const char*> folders[] = {{0, "config"}, {1, "config/scenes"}, {2, "config/tasks"}};
  for (const auto& [which, folder] : folders) {
    for (const auto& entry : fs::directory_iterator(SourcePath(folder))) {
      if (entry.path().extension() != ".yaml") continue;
      seeds.push_back({std::to_string(which) + "-" + entry.path().filename().string(),
                       Concat({which}, ReadFileBytes(entry.path().string()))});
    }
  }
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  static const bool scene_dir_set = [] {
    // Task files name their scene under config/scenes.
    setenv("FRONTEL_SCENE_DIR", SourcePath("config/scenes").c_str(), 0);
    return true;
  }();
  (void)scene_dir_set;
  if (size < 1 || data[0] > 2) return 0;
  const std::string path = ScratchDir() + "/" + kNames[data[0]];
  WriteFileBytes(path, data + 1, size - 1);
  try {
    Load(data[0], path);
  } catch (const config::ConfigError&) {
    // refused, naming what was wrong
  }
  return 0;
}
