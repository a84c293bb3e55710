// frontel-scene-gen: drops a scene's objects onto its tables (Bullet) and
// writes the settled poses.
//   frontel-scene-gen --scene config/scenes/scenario1.yaml --seed 7 --out /tmp/s1.yaml

#include <iostream>

#include "frontel/common/cli.h"
#include "frontel/common/process.h"
#include "frontel/sim/scene_generator.h"

namespace {

constexpr char kUsage[] =
    "usage: frontel-scene-gen --scene IN.yaml --seed N --out OUT.yaml\n"
    "                         [--xy-jitter M] [--yaw-jitter DEG] [--drop-height M]\n"
    "           drops the scene's objects onto its tables and writes the settled poses\n";

int Main(int argc, char** argv) {
  frontel::CommandLine cli(argc, argv, 1, {});
  frontel::sim::SceneGeneratorParams params;
  const std::string in = cli.String("scene", "");
  const std::string out = cli.String("out", "");
  params.seed = static_cast<int>(cli.Int("seed", params.seed));
  params.xy_jitter_m = cli.Double("xy-jitter", params.xy_jitter_m);
  params.yaw_jitter_deg = cli.Double("yaw-jitter", params.yaw_jitter_deg);
  params.drop_height_m = cli.Double("drop-height", params.drop_height_m);
  cli.Finish();
  if (in.empty() || out.empty()) throw frontel::UsageError("--scene and --out are required");
  // Validate through the Params checks, as a config file would be.
  YAML::Node node;
  node["seed"] = params.seed;
  node["xy_jitter_m"] = params.xy_jitter_m;
  node["yaw_jitter_deg"] = params.yaw_jitter_deg;
  node["drop_height_m"] = params.drop_height_m;
  params = frontel::config::Load<frontel::sim::SceneGeneratorParams>(node, "frontel-scene-gen");
  const auto scene = frontel::sim::GenerateScene(in, params, out);
  std::cout << "frontel-scene-gen: " << scene.objects.size() << " bodies, settled poses in " << out << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return frontel::RunMain(
      "frontel-scene-gen", kUsage, argc, argv, [&] { return Main(argc, argv); }, 1);
}
