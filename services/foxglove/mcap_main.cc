// frontel-mcap: a recorded run (an lcm-logger log) as an MCAP file with what
// frontel-foxglove would show live (services/foxglove/README.md).
//
//   frontel-mcap LOG.lcmlog --out RUN.mcap [--config FILE] [--urdf FILE] [--scene FILE] [--generic REGEX]

#include <lcm/lcm-cpp.hpp>

#include <cstdio>
#include <filesystem>
#include <map>

#include "frontel/bus/map_codec.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/foxglove/mcap_writer.h"
#include "frontel/foxglove/scene.h"
#include "frontel/foxglove/schemas.h"
#include "frontel/foxglove/sink.h"
#include "frontel/map_sync_reply_t.hpp"
#include "frontel/robot/robot_model.h"
#include "frontel/sim_world/scene_loader.h"
#include "frontel/wire/wire_check.h"
#include "services/foxglove/service/bridge.h"
#include "services/foxglove/service/foxglove_params.h"

namespace frontel::foxglove {
namespace {

constexpr char kProcess[] = "frontel-mcap";
constexpr char kUsage[] =
    "usage: frontel-mcap LOG.lcmlog --out RUN.mcap [--config FILE] [--urdf FILE] [--scene FILE]\n"
    "                    [--generic REGEX]\n"
    "           writes what frontel-foxglove shows (map blocks, POIs, volume, views, path, arm,\n"
    "           depth, logs, and every channel matching REGEX as JSON: default\n"
    "           services.frontel-foxglove.bridge.generic_channels) with schemas, channels, chunk\n"
    "           and message indexes and the summary; --urdf overrides the robot section's URDF;\n"
    "           --scene adds a simulated scene's objects (config/scenes/NAME.yaml) on /scene\n";

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  CommandLine args(argc, argv, 1, {});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  auto params = system.ServiceParams<FoxgloveParams>("frontel-foxglove");
  const std::string out = args.String("out", "");
  const std::string urdf = args.String("urdf", "");
  const std::string scene_file = args.String("scene", "");
  params.bridge.generic_channels = args.String("generic", params.bridge.generic_channels);
  std::string log_file;
  try {
    log_file = args.Positional(1, 1, "one LOG.lcmlog")[0];
  } catch (const UsageError&) {
    args.Finish();  // an unknown option is the better message
    throw;
  }
  args.Finish();
  if (!std::filesystem::is_regular_file(log_file)) throw UsageError("no log file '" + log_file + "'");
  if (out.empty()) throw UsageError("--out RUN.mcap is required");

  std::unique_ptr<robot::RobotModel> robot;
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();
  if (params.bridge.robot) {
    const auto robot_params = system.RobotParams<robot::RobotParams>();
    robot = std::make_unique<robot::RobotModel>(
        robot::RobotModel::FromUrdfFile(urdf.empty() ? system.ResolvePath(robot_params.urdf) : urdf,
                                        robot_params.base_link, robot_params.flange_link));
    X_FC = robot_params.HandEye();
  }

  // The simulated world the run took place in, if given: its objects as
  // meshes (what the map reconstructs), once at the start of the log.
  std::vector<nlohmann::json> scene_entities;
  if (!scene_file.empty()) {
    const sim::Scene scene = sim::LoadScene(scene_file);  // throws naming what is wrong
    for (const auto& object : scene.objects) {
      std::vector<Eigen::Vector3f> vertices_W;
      vertices_W.reserve(object.mesh.vertices.size());
      for (const auto& v : object.mesh.vertices) vertices_W.push_back((object.X_WO * v.cast<double>()).cast<float>());
      const Rgba color = object.is_wall ? Rgba{0.8f, 0.8f, 0.8f, 0.3f}
                         : object.is_table ? Rgba{0.6f, 0.45f, 0.3f, 0.6f}
                                           : Rgba{0.5f, 0.7f, 0.5f, 0.6f};
      scene_entities.push_back(MeshEntity(0, "scene/" + object.name, vertices_W, object.mesh.triangles, color));
    }
  }

  lcm::LogFile log(log_file, "r");
  if (!log.good()) throw std::runtime_error("cannot read the log " + log_file);
  McapWriter writer(out);
  McapSink sink(writer);
  Bridge bridge(sink, system.channels, params.bridge, robot.get(), X_FC);
  // The map of a recorded run: the blocks the map server sent its replicas
  // (MAP_SYNC_REPLY, to whichever client), newest version of each block first seen.
  std::map<map::BlockKey, int64_t> block_versions;
  int64_t events = 0, bad_replies = 0;
  uint64_t last_ns = 0;
  for (const lcm::LogEvent* e = log.readNextEvent(); e != nullptr; e = log.readNextEvent()) {
    ++events;
    // Log times are the logger's receive times; never let them step back in the file.
    const uint64_t log_ns =
        std::max<uint64_t>(last_ns, static_cast<uint64_t>(std::max<int64_t>(e->timestamp, 0)) * 1000ull);
    last_ns = log_ns;
    if (events == 1 && !scene_entities.empty()) {
      for (auto& entity : scene_entities) entity["timestamp"] = TimeJson(log_ns);
      sink.Publish(sink.Channel("/scene", "foxglove.SceneUpdate", FoxgloveSchema("foxglove.SceneUpdate")), log_ns,
                   log_ns, SceneUpdateJson(nlohmann::json(scene_entities), nlohmann::json::array()).dump(), "scene");
    }
    const auto* data = static_cast<const uint8_t*>(e->data);
    const size_t size = static_cast<size_t>(e->datalen);
    bridge.OnMessage(e->channel, data, size, log_ns);
    if (e->channel != system.channels.map_sync_reply) continue;
    map_sync_reply_t reply;
    std::string why;
    if (!wire::CheckEncoded<map_sync_reply_t>(data, size, &why) ||
        reply.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size)) {
      ++bad_replies;
      continue;
    }
    for (const map_block_t& b : reply.blocks) {
      const map::BlockKey key{b.key[0], b.key[1], b.key[2]};
      auto it = block_versions.find(key);
      if (it != block_versions.end() && it->second >= b.version) continue;
      try {
        const map::Block block = map::DecodeBlock(b);
        block_versions[key] = b.version;
        bridge.OnBlock(key, &block, log_ns);
      } catch (const std::exception& ex) {
        ++bad_replies;
      }
    }
  }
  writer.Close();
  const auto& s = writer.stats();
  std::printf(
      "frontel-mcap: %lld events of %s -> %s: %llu messages in %u chunks, %.3f s to %.3f s, %llu bytes; "
      "%lld map blocks (%lld block updates), %lld messages undecodable, %lld of no frontel type (another "
      "version's "
      "fingerprint), %lld bad map replies\n",
      static_cast<long long>(events), log_file.c_str(), out.c_str(),
      static_cast<unsigned long long>(s.messages), s.chunks, s.start_ns * 1e-9, s.end_ns * 1e-9,
      static_cast<unsigned long long>(s.bytes), static_cast<long long>(block_versions.size()),
      static_cast<long long>(bridge.counters().blocks_sent),
      static_cast<long long>(bridge.counters().undecodable),
      static_cast<long long>(bridge.counters().unknown_type), static_cast<long long>(bad_replies));
  return 0;
}

}  // namespace
}  // namespace frontel::foxglove

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::foxglove::kProcess, frontel::foxglove::kUsage, argc, argv,
                          [&] { return frontel::foxglove::Main(argc, argv); });
}
