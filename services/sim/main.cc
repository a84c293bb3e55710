// frontel-sim: the simulated robot controller and wrist camera.
//
//   frontel-sim [--config FILE] [--scene FILE] [--no-camera] [--state-file FILE]
//       --state-file: the arm's joint position is kept in FILE (rewritten,
//       by rename, whenever it changed, at most 20 times a second) and a
//       restarted simulator puts the arm back there: a controller that is
//       restarted leaves the arm where it stood instead of teleporting it home
//   frontel-sim ground-truth [--scene FILE] --out FILE.ply [--spacing M]
//       points on the true surfaces inside the scene's POIs (evaluation)
//   frontel-sim record-fakenect DIR [--frames N] [--rate HZ] [--scene FILE]
//       renders the camera at the arm's initial position into a fakenect
//       recording (Kinect 11-bit raw, INDEX.txt + d-*.pgm) that Debian's
//       fakenect replays through the libfreenect API (frontel-camera's tests)

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "frontel/common/cli.h"
#include "frontel/common/fakenect_folder.h"
#include "frontel/common/kinect_depth.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/sim/arm_state.h"
#include "frontel/sim_world/ground_truth.h"
#include "frontel/sim_world/scene_loader.h"
#include "services/sim/service/sim_service.h"

namespace frontel::sim {
namespace {

constexpr char kProcess[] = "frontel-sim";
constexpr char kUsage[] =
    "usage: frontel-sim [--config FILE] [--scene FILE] [--no-camera] [--state-file FILE]\n"
    "           the simulated arm controller and wrist camera (ARM_TRAJECTORY in;\n"
    "           JOINT_STATE, ARM_STATUS, DEPTH_RAW out); --state-file: keep the arm's\n"
    "           position there and start from it after a restart\n"
    "       frontel-sim ground-truth --out FILE.ply [--scene FILE] [--spacing M] [--config FILE]\n"
    "           points on the true surfaces inside the scene's POIs (evaluation)\n"
    "       frontel-sim record-fakenect DIR [--frames N] [--rate HZ] [--scene FILE] [--config FILE]\n"
    "           the camera's view from the initial arm position as a fakenect recording\n"
    "           (Kinect v1 11-bit raw at 640x480; the camera must be configured 640x480)\n";

/// The Kinect's frame timestamps tick at 60 MHz in 32 bits; a recording
/// starts one second before the counter wraps, so every replay crosses a wrap.
constexpr double kKinectClockHz = 60e6;
constexpr uint64_t kKinectClockWrap = uint64_t{1} << 32;

int RecordFakenect(const std::string& dir, const SystemConfig& system, const SimParams& params,
                   const std::string& scene_file, int frames, double rate_hz) {
  if (params.camera.width != kKinectWidth || params.camera.height != kKinectHeight) {
    throw UsageError(
        "record-fakenect needs services.frontel-sim.camera at 640x480 (the Kinect's depth size), not " +
        std::to_string(params.camera.width) + "x" + std::to_string(params.camera.height));
  }
  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot = robot::RobotModel::FromUrdfFile(system.ResolvePath(robot_params.urdf),
                                                     robot_params.base_link, robot_params.flange_link);
  const ArmDriver arm(robot, params.arm);
  const Scene scene = LoadScene(scene_file);
  SimDepthCamera camera(params.camera);
  camera.SetScene(scene);
  const Eigen::Isometry3d X_WC = robot.Flange(arm.position()) * robot_params.HandEye();
  const KinectDepthConstants
      constants;  // what frontel-camera assumes when fakenect cannot tell it the device's
  FakenectWriter writer(dir);
  const uint64_t first_tick = kKinectClockWrap - static_cast<uint64_t>(kKinectClockHz);
  int64_t no_return = 0;
  for (int i = 0; i < frames; ++i) {
    const cv::Mat metres = camera.Capture(X_WC);
    cv::Mat raw(metres.rows, metres.cols, CV_16UC1);
    for (int v = 0; v < metres.rows; ++v) {
      for (int u = 0; u < metres.cols; ++u) {
        const float z = metres.at<float>(v, u);
        const uint16_t r = z > 0 ? KinectMillimetresToRaw(z * 1000.0, constants) : kKinectRawNoValue;
        raw.at<uint16_t>(v, u) = r;
        no_return += r == kKinectRawNoValue;
      }
    }
    const double t = i / rate_hz;
    const auto tick = static_cast<uint32_t>(
        (first_tick + static_cast<uint64_t>(std::llround(t * kKinectClockHz))) % kKinectClockWrap);
    writer.AddDepth(1e6 + t, tick, raw);  // the host time only paces the replay: any epoch
  }
  std::printf("frontel-sim: %d fakenect depth frames at %.1f Hz -> %s (%.1f%% no return)\n", writer.frames(),
              rate_hz, dir.c_str(),
              100.0 * no_return / (static_cast<double>(frames) * kKinectWidth * kKinectHeight));
  return 0;
}

/// ASCII PLY with x y z.
void WritePointsPly(const std::string& file, const std::vector<Eigen::Vector3d>& points) {
  std::ofstream out(file);
  if (!out) throw std::runtime_error("cannot write " + file);
  out << "ply\nformat ascii 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : points) out << p.x() << ' ' << p.y() << ' ' << p.z() << '\n';
  if (!out) throw std::runtime_error("error writing " + file);
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const bool ground_truth = argc > 1 && std::string(argv[1]) == "ground-truth";
  const bool record = argc > 1 && std::string(argv[1]) == "record-fakenect";
  CommandLine args(argc, argv, ground_truth || record ? 2 : 1, {"no-camera"});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  SimParams params = system.ServiceParams<SimParams>(kProcess);
  const std::string scene_arg = args.String("scene", "");
  const std::string scene_file = scene_arg.empty() ? system.ResolvePath(params.scene) : scene_arg;

  if (record) {
    const int frames = static_cast<int>(args.Int("frames", 30));
    const double rate_hz = args.Double("rate", params.camera.rate_hz);
    const std::string dir = args.Positional(1, 1, "one recording folder").front();
    args.Finish();
    if (frames < 1 || frames > 100000) throw UsageError("--frames must be in 1..100000");
    if (!(rate_hz > 0 && rate_hz <= 1000)) throw UsageError("--rate must be in (0, 1000] Hz");
    return RecordFakenect(dir, system, params, scene_file, frames, rate_hz);
  }
  if (ground_truth) {
    const std::string out = args.String("out", "");
    const double spacing = args.Double("spacing", 0.002);
    args.Finish();
    if (out.empty()) throw UsageError("ground-truth needs --out FILE.ply");
    if (!(spacing > 0)) throw UsageError("--spacing must be > 0");
    const Scene scene = LoadScene(scene_file);
    const auto surface = SampleSceneSurface(scene, spacing, 1);
    std::vector<Eigen::Vector3d> points;
    for (const auto& poi : scene.pois) {
      const auto inside = InsidePoi(surface, poi);
      points.insert(points.end(), inside.begin(), inside.end());
    }
    WritePointsPly(out, points);
    std::printf("frontel-sim: %zu ground-truth points in %zu POIs -> %s\n", points.size(), scene.pois.size(),
                out.c_str());
    return 0;
  }
  if (args.Flag("no-camera")) params.camera_enabled = false;
  const std::string state_file = args.String("state-file", "");
  args.Finish();

  const auto robot_params = system.RobotParams<robot::RobotParams>();
  const auto robot = robot::RobotModel::FromUrdfFile(system.ResolvePath(robot_params.urdf),
                                                     robot_params.base_link, robot_params.flange_link);
  if (!state_file.empty()) {
    std::filesystem::create_directories(std::filesystem::path(state_file).parent_path());
    if (std::filesystem::exists(state_file)) {
      params.arm.initial_positions_rad = ReadArmState(state_file, robot);
      FRONTEL_LOG(Info) << "arm restored from " << state_file;
    }
  }
  const Scene scene = LoadScene(scene_file);
  FRONTEL_LOG(Info) << "config " << system.source() << ", scene " << scene_file << " ("
                    << scene.objects.size() << " objects, " << scene.pois.size() << " POIs)\n"
                    << config::ToString(params, "services.frontel-sim")
                    << config::ToString(robot_params, "robot");
  std::unique_ptr<SimDepthCamera> camera;
  if (params.camera_enabled) {
    camera = std::make_unique<SimDepthCamera>(params.camera);
    camera->SetScene(scene);
    FRONTEL_LOG(Info) << "depth camera: " << camera->renderer().device_description();
  }
  InstallStopSignals();
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  SimService service(bus, system.channels, robot, robot_params.HandEye(), scene, params, heartbeat,
                     camera.get());
  if (!state_file.empty()) {
    Eigen::VectorXd saved;
    bus.AddTimer(0.05, [&] {
      const Eigen::VectorXd& q = service.arm().position();
      if (saved.size() == q.size() && saved == q) return;
      WriteArmState(state_file, q);
      saved = q;
    });
  }
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested()) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  std::printf("frontel-sim: %lld contacts with the true scene\n", static_cast<long long>(service.contacts()));
  return 0;
}

}  // namespace
}  // namespace frontel::sim

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::sim::kProcess, frontel::sim::kUsage, argc, argv,
                          [&] { return frontel::sim::Main(argc, argv); });
}
