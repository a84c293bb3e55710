// frontel-foxglove: the Foxglove WebSocket bridge and the built-in browser
// view of a live run (services/foxglove/README.md).
//
//   frontel-foxglove run [--config FILE] [--port N] [--host ADDR] [--unix-socket PATH]
//   frontel-foxglove forward --unix-socket PATH [--port N] [--host ADDR]

#include <cstdio>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/resources.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/foxglove/forwarder.h"
#include "frontel/foxglove/sink.h"
#include "frontel/foxglove/ws_server.h"
#include "frontel/map/map_node.h"
#include "frontel/robot/robot_model.h"
#include "services/foxglove/service/bridge.h"
#include "services/foxglove/service/foxglove_params.h"

namespace frontel::foxglove {
namespace {

constexpr char kProcess[] = "frontel-foxglove";
constexpr char kUsage[] =
    "usage: frontel-foxglove run [--config FILE] [--port N] [--host ADDR] [--unix-socket PATH]\n"
    "           serve the bus to Foxglove (ws://HOST:PORT, subprotocol foxglove.websocket.v1)\n"
    "           and the built-in view at http://HOST:PORT/ (defaults: services.frontel-foxglove.server,\n"
    "           127.0.0.1:8765), and on the Unix socket PATH too if given\n"
    "       frontel-foxglove forward --unix-socket PATH [--port N] [--host ADDR]\n"
    "           forward HOST:PORT (default 127.0.0.1:8765) to a bridge's Unix socket: how a browser\n"
    "           outside a private network namespace reaches a bridge inside it (no bus)\n";

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "forward") {
    CommandLine args(argc, argv, 2, {});
    const std::string socket = args.String("unix-socket", "");
    const std::string host = args.String("host", "127.0.0.1");
    const long port = args.Int("port", 8765);
    args.Finish();
    if (socket.empty()) throw UsageError("--unix-socket PATH is required");
    if (port < 1 || port > 65535) throw UsageError("--port must be in [1, 65535]");
    InstallStopSignals();
    std::printf("frontel-foxglove forward: http://%s:%ld/ and ws://%s:%ld -> %s\n", host.c_str(), port,
                host.c_str(), port, socket.c_str());
    std::fflush(stdout);
    const long n = ForwardTcpToUnix(host, static_cast<int>(port), socket, [] { return StopRequested(); });
    std::printf("frontel-foxglove forward: %ld connections forwarded\n", n);
    return 0;
  }
  if (mode != "run") throw UsageError(mode.empty() ? "no command given" : "unknown command '" + mode + "'");
  CommandLine args(argc, argv, 2, {});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  auto params = system.ServiceParams<FoxgloveParams>(kProcess);
  params.server.port = static_cast<int>(args.Int("port", params.server.port));
  params.server.host = args.String("host", params.server.host);
  params.server.unix_socket = args.String("unix-socket", params.server.unix_socket);
  args.Finish();
  if (params.server.port < 0 || params.server.port > 65535) throw UsageError("--port must be in [0, 65535]");
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-foxglove");

  std::unique_ptr<robot::RobotModel> robot;
  Eigen::Isometry3d X_FC = Eigen::Isometry3d::Identity();
  if (params.bridge.robot) {
    const auto robot_params = system.RobotParams<robot::RobotParams>();
    robot = std::make_unique<robot::RobotModel>(robot::RobotModel::FromUrdfFile(
        system.ResolvePath(robot_params.urdf), robot_params.base_link, robot_params.flange_link));
    X_FC = robot_params.HandEye();
  }

  InstallStopSignals();
  FoxgloveServer server(params.server, kProcess);
  const std::string web = params.web_dir.empty()
                              ? FindResourceDir("", "FRONTEL_WEB_DIR", "services/foxglove/web")
                              : system.ResolvePath(params.web_dir);
  server.AddStaticFile("/", {web + "/index.html", "text/html; charset=utf-8"});
  server.AddStaticFile("/index.html", {web + "/index.html", "text/html; charset=utf-8"});
  server.AddStaticFile("/viewer.js", {web + "/viewer.js", "text/javascript; charset=utf-8"});
  server.AddStaticFile("/three.min.js",
                       {params.three_js_dir + "/three.min.js", "text/javascript; charset=utf-8"});
  server.AddStaticFile("/OrbitControls.js", {params.three_js_dir + "/examples/js/controls/OrbitControls.js",
                                             "text/javascript; charset=utf-8"});
  ServerSink sink(server);

  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  Bridge bridge(sink, system.channels, params.bridge, robot.get(), X_FC);
  map::SyncClientNode sync(bus, system.channels, params.sync, heartbeat.instance());
  sync.client().on_block_changed = [&](const map::BlockKey& key) {
    const auto& blocks = sync.client().blocks();
    auto it = blocks.find(key);
    bridge.OnBlock(key, it == blocks.end() ? nullptr : &it->second,
                   static_cast<uint64_t>(NowUtime()) * 1000ull);
  };
  // A client subscribing to /map gets the whole replica, built now (blocks
  // are built only while someone watches): the retained blocks of an
  // earlier watcher may be stale.
  server.on_subscribe = [&](FoxgloveServer::ChannelId channel) {
    if (static_cast<int>(channel) != bridge.map_topic()) return;
    server.ClearRetained(channel);
    const uint64_t now_ns = static_cast<uint64_t>(NowUtime()) * 1000ull;
    for (const auto& [key, block] : sync.client().blocks()) {
      if (!block.empty()) bridge.OnBlock(key, &block, now_ns, true);
    }
  };
  bus.SubscribeRaw(".*", [&](const uint8_t* data, size_t size, const MessageInfo& info) {
    bridge.OnMessage(info.channel, data, size, static_cast<uint64_t>(info.recv_utime) * 1000ull);
  });
  const Heartbeat::CounterRegistration counters =
      heartbeat.AddCounters([&](const Heartbeat::CounterSink& put) {
        put("clients", static_cast<int64_t>(server.num_clients()));
        put("connections", server.stats().connections);
        put("messages_sent", server.stats().messages_sent);
        put("messages_replaced", server.stats().messages_replaced);
        put("messages_dropped", server.stats().messages_dropped);
        put("protocol_errors", server.stats().protocol_errors);
        put("blocks_sent", bridge.counters().blocks_sent);
        put("undecodable", bridge.counters().undecodable);
        put("bridge_errors", bridge.counters().handler_errors);
        put("map_version", sync.client().synced_version());
      });
  heartbeat.SetState(heartbeat_t::STATE_READY);
  std::printf("frontel-foxglove: Foxglove at ws://%s:%d, the built-in view at http://%s:%d/%s%s\n",
              params.server.host.c_str(), server.port(), params.server.host.c_str(), server.port(),
              params.server.unix_socket.empty() ? "" : ", and on ", params.server.unix_socket.c_str());
  std::fflush(stdout);
  sync.RequestUpdate();
  while (!StopRequested()) {
    bus.SpinOnce(0.01);
    server.Poll(0);
  }
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  return 0;
}

}  // namespace
}  // namespace frontel::foxglove

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::foxglove::kProcess, frontel::foxglove::kUsage, argc, argv,
                          [&] { return frontel::foxglove::Main(argc, argv); });
}
