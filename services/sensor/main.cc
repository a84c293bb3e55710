// frontel-sensor: sensor ingestion.
//
//   frontel-sensor [--config FILE]
//       DEPTH_RAW + JOINT_STATE -> DEPTH_FRAME (X_WC from FK and hand-eye)
//   frontel-sensor play DIR [--rate HZ] [--encoding raw|png] [--loop] [--config FILE]
//       publish a dataset folder (Open3D or TUM layout) as DEPTH_FRAME
//       TUM camera: --fx --fy --cx --cy (default 525, 525, 319.5, 239.5)

#include <cstdio>

#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "services/sensor/service/sensor_service.h"

namespace frontel::sensor {
namespace {

constexpr char kProcess[] = "frontel-sensor";
constexpr char kUsage[] =
    "usage: frontel-sensor [--config FILE]\n"
    "           DEPTH_RAW + JOINT_STATE -> DEPTH_FRAME (X_WC from FK and hand-eye)\n"
    "       frontel-sensor play DIR [--rate HZ] [--encoding raw|png] [--loop] [--config FILE]\n"
    "                      [--fx F --fy F --cx C --cy C]\n"
    "           publish a dataset folder (Open3D or TUM layout) as DEPTH_FRAME;\n"
    "           the TUM camera defaults to 525, 525, 319.5, 239.5\n";

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const bool play = argc > 1 && std::string(argv[1]) == "play";
  CommandLine args(argc, argv, play ? 2 : 1, {"loop"});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  InstallStopSignals();

  if (play) {
    const std::string folder = args.Positional(1, 1, "one dataset folder")[0];
    const double rate = args.Double("rate", 30.0);
    const std::string encoding = args.String("encoding", "raw");
    const bool loop = args.Flag("loop");
    PinholeCamera tum;
    tum.fx = args.Double("fx", 525.0);
    tum.fy = args.Double("fy", 525.0);
    tum.cx = args.Double("cx", 319.5);
    tum.cy = args.Double("cy", 239.5);
    tum.min_range_m = 0.1;
    tum.max_range_m = 10.0;
    args.Finish();
    if (rate < 0) throw std::invalid_argument("--rate must be >= 0");
    if (encoding != "raw" && encoding != "png") throw std::invalid_argument("--encoding must be raw or png");
    const Dataset dataset = LoadDataset(folder, tum);
    Bus bus(system.EffectiveLcmUrl());
    FRONTEL_LOG(Info) << "playing " << dataset.frames.size() << " frames (" << dataset.layout << ") at "
                      << rate << " Hz on " << system.channels.depth_frame;
    int64_t total = 0;
    do {
      total +=
          PlayDataset(bus, system.channels.depth_frame, dataset, rate,
                      encoding == "png" ? depth_image_t::ENCODING_PNG16 : depth_image_t::ENCODING_RAW_U16,
                      [] { return StopRequested(); });
    } while (loop && !StopRequested());
    std::printf("frontel-sensor: published %lld frames\n", static_cast<long long>(total));
    return 0;
  }

  args.Finish();
  const auto params = system.ServiceParams<SensorParams>(kProcess);
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot = robot::RobotModel::FromUrdfFile(system.ResolvePath(robot_params.urdf),
                                                     robot_params.base_link, robot_params.flange_link);
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-sensor")
                    << config::ToString(robot_params, "robot");
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  SensorService service(bus, system.channels, robot, robot_params.HandEye(), params, heartbeat);
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested()) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  return 0;
}

}  // namespace
}  // namespace frontel::sensor

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::sensor::kProcess, frontel::sensor::kUsage, argc, argv,
                          [&] { return frontel::sensor::Main(argc, argv); });
}
