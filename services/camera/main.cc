// frontel-camera: a real depth camera on the bus (DEPTH_RAW).
//
//   frontel-camera [--config FILE] [--driver freenect|openni2] [--device SERIAL|URI|FILE.oni]
//       --driver and --device override services.frontel-camera.driver and
//       its freenect.serial / openni2.uri
//   frontel-camera list [--config FILE] [--driver ...]
//       opens the configured device once, prints what it is and its
//       intrinsics, and exits (0: found, 1: no device)

#include <cstdio>

#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/resources.h"
#include "frontel/common/system_config.h"
#include "services/camera/service/camera_service.h"

namespace frontel::camera {
namespace {

constexpr char kProcess[] = "frontel-camera";
constexpr char kUsage[] =
    "usage: frontel-camera [--config FILE] [--driver freenect|openni2] [--device SERIAL|URI|FILE.oni]\n"
    "           a depth camera on DEPTH_RAW (libfreenect: Kinect v1, fakenect recordings;\n"
    "           OpenNI2: Kinect v1, Xtion, Astra, .oni files)\n"
    "       frontel-camera list [--config FILE] [--driver ...] [--device ...]\n"
    "           open the device once, print it and its intrinsics\n";

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const bool list = argc > 1 && std::string(argv[1]) == "list";
  CommandLine args(argc, argv, list ? 2 : 1, {});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  CameraParams params = system.ServiceParams<CameraParams>(kProcess);
  const std::string driver = args.String("driver", "");
  const std::string device = args.String("device", "");
  args.Finish();
  if (!driver.empty()) {
    if (driver != "freenect" && driver != "openni2") throw UsageError("--driver must be freenect or openni2");
    params.driver = driver;
  }
  if (!device.empty()) (params.driver == "freenect" ? params.freenect.serial : params.openni2.uri) = device;
  params.Validate();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-camera");

  if (list) {
    try {
      const auto opened = OpenDevice(params);
      const PinholeCamera c = PublishedIntrinsics(params, opened->DeviceIntrinsics());
      std::printf("%s\nintrinsics: %dx%d fx %.3f fy %.3f cx %.3f cy %.3f range %.2f-%.2f m\n",
                  opened->Describe().c_str(), c.width, c.height, c.fx, c.fy, c.cx, c.cy, c.min_range_m,
                  c.max_range_m);
      return 0;
    } catch (const NoDeviceError& e) {
      std::fprintf(stderr, "frontel-camera: %s\n", e.what());
      return 1;
    }
  }

  InstallStopSignals();
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  CameraService service(bus, system.channels, params, heartbeat, [&] { return OpenDevice(params); });
  while (!StopRequested()) {
    bus.SpinOnce(service.has_device() ? 0.0 : 0.05);
    service.Step(0.05);
  }
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  std::printf("frontel-camera: %lld frames, %lld reconnects\n", static_cast<long long>(service.frames()),
              static_cast<long long>(service.reconnects()));
  return 0;
}

}  // namespace
}  // namespace frontel::camera

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::camera::kProcess, frontel::camera::kUsage, argc, argv,
                          [&] { return frontel::camera::Main(argc, argv); });
}
