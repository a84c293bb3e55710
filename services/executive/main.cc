// frontel-executive: the NBV task (paper Sec. III; DESIGN §2).
//
//   frontel-executive run TASK.yaml [--config FILE] [--method srp|rcp|rcv|random|oracle] [--seed N]
//                     [--max-iterations N] [--fresh] [--report-dir DIR] [--state-dir DIR]
//                     [--hold-when-done]
//       runs the task; resumes an unfinished run of the same task and method
//       from its saved progress unless --fresh; exit 0 when the task ended
//       (stop rule or view limit), 1 when it failed, 3 when aborted.
//       --hold-when-done (for a supervisor that respawns whatever ends, as
//       procman's auto_respawn does): once the task has ended, or when the
//       state folder already holds its finished run, stay up (READY) until
//       SIGINT/SIGTERM instead of exiting or starting the task afresh
//   frontel-executive serve [--config FILE]
//       waits for TASK_COMMAND start (task_file) and runs each task it is sent
//   frontel-executive camera-pose Q1 .. Q6 [--config FILE]
//       where the camera is at a joint position (for writing scan paths)
//   frontel-executive views TASK.yaml [--config FILE]
//       the task's candidate views: IK solutions and which are free of the
//       fixtures and the arm itself (what the collision map cannot change)
//   frontel-executive slices FILE.bt [--step M]
//       a collision map as text, one horizontal slice per step
//   frontel-executive report PROGRESS.json TASK.yaml
//       writes the report again from saved progress

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <octomap/OcTree.h>

#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/task_command_t.hpp"
#include "services/executive/service/nbv_task.h"
#include "services/executive/service/task_report.h"

namespace frontel::executive {
namespace {

constexpr char kProcess[] = "frontel-executive";
constexpr char kUsage[] =
    "usage: frontel-executive run TASK.yaml [--config FILE] [--method srp|rcp|rcv|random|oracle] [--seed N]\n"
    "                         [--max-iterations N] [--fresh] [--report-dir DIR] [--state-dir DIR]\n"
    "                         [--hold-when-done]\n"
    "           run the task (resuming its saved progress unless --fresh); exit 0 when it\n"
    "           ended, 1 when it failed, 3 when aborted; --hold-when-done: once it ended (or\n"
    "           the state folder holds its finished run) stay up until SIGINT/SIGTERM\n"
    "       frontel-executive serve [--config FILE] [--method M] [--max-iterations N] [--fresh]\n"
    "           run each task a TASK_COMMAND start names\n"
    "       frontel-executive camera-pose Q1 .. Q6 [--config FILE]\n"
    "           where the camera is at a joint position\n"
    "       frontel-executive views TASK.yaml [--config FILE]\n"
    "           the task's candidate views, their IK solutions and which are free of the fixtures\n"
    "       frontel-executive slices FILE.bt [--step M]\n"
    "           a collision map as text, one horizontal slice per step\n"
    "       frontel-executive report PROGRESS.json TASK.yaml\n"
    "           write the report again from saved progress\n";

struct Setup {
  SystemConfig system;
  ExecutiveParams params;
  robot::RobotParams robot_params;
  std::unique_ptr<robot::RobotModel> robot;
};

Setup LoadSetup(const std::string& config_file) {
  Setup s;
  s.system = SystemConfig::LoadFile(FindSystemConfig(config_file));
  s.params = s.system.ServiceParams<ExecutiveParams>(kProcess);
  s.robot_params = s.system.RobotParams<robot::RobotParams>();
  s.robot = std::make_unique<robot::RobotModel>(robot::RobotModel::FromUrdfFile(
      s.system.ResolvePath(s.robot_params.urdf), s.robot_params.base_link, s.robot_params.flange_link));
  FRONTEL_LOG(Info) << "config " << s.system.source() << "\n"
                    << config::ToString(s.params, "services.frontel-executive");
  return s;
}

/// Whether the state folder holds a finished run of this task and method
/// (NbvTask's progress file); if so its report is written again (a kill
/// between saving the finished progress and writing the report leaves none).
bool FinishedBefore(const ExecutiveParams& params, const TaskSpec& task) {
  const std::filesystem::path file =
      std::filesystem::path(params.state_dir) / (task.task_id + "-" + task.method + ".json");
  if (!std::filesystem::exists(file)) return false;
  TaskProgress saved;
  try {
    saved = LoadProgress(file.string());
  } catch (const std::exception& e) {
    FRONTEL_LOG(Warn) << e.what();
    return false;
  }
  if (!saved.finished || saved.task_id != task.task_id || saved.method != task.method) return false;
  try {
    std::filesystem::create_directories(saved.run_folder);
    WriteReport(saved, task, saved.run_folder);
  } catch (const std::exception& e) {
    // Finished all the same: never start it afresh over its results.
    FRONTEL_LOG(Error) << "the finished task's report: " << e.what();
  }
  return true;
}

/// Runs one task; returns the exit status.
int RunTask(Bus& bus, Heartbeat& heartbeat, const Setup& setup, TaskSpec task, bool resume) {
  TaskWorld world;
  world.robot = setup.robot.get();
  world.X_FC = setup.robot_params.HandEye();
  world.fixtures = FixtureBoxes(task.fixtures);
  FRONTEL_LOG(Info) << "task " << task.task_id << ": " << task.pois.size()
                    << " POIs, method " << task.method << ", " << world.fixtures.size() << " fixtures\n"
                    << config::ToString(task, "task");
  NbvTask nbv(bus, setup.system.channels, task, setup.params, std::move(world));
  heartbeat.SetState(heartbeat_t::STATE_BUSY);
  try {
    const TaskProgress p = nbv.Run(resume);
    std::printf("frontel-executive: task %s done after %zu views (%s): %d contacts, %.1f s\n"
                "frontel-executive: report %s/report.md\n",
                task.task_id.c_str(), p.iterations.size(), p.stop_reason.c_str(), p.contacts, p.wall_s,
                p.run_folder.c_str());
    std::fflush(stdout);
    heartbeat.SetState(heartbeat_t::STATE_READY);
    return 0;
  } catch (const TaskAborted& e) {
    std::printf("frontel-executive: task %s %s; progress kept in %s\n", task.task_id.c_str(), e.what(),
                nbv.progress_file().c_str());
    return 3;
  } catch (const std::exception& e) {
    FRONTEL_LOG(Error) << "task " << task.task_id << " failed: " << e.what() << " (progress in "
                       << nbv.progress_file() << "; run again to resume)";
    heartbeat.SetState(heartbeat_t::STATE_DEGRADED);
    return 1;
  }
}

/// `report PROGRESS.json TASK.yaml`: the report again from saved progress.
int ReportCommand(int argc, char** argv) {
  CommandLine args(argc, argv, 2, {});
  const auto files = args.Positional(2, 2, "PROGRESS.json and TASK.yaml");
  args.Finish();
  const TaskProgress p = LoadProgress(files[0]);
  WriteReport(p, LoadTask(files[1]), p.run_folder);
  std::printf("%s/report.md\n", p.run_folder.c_str());
  return 0;
}

/// `camera-pose Q1 .. Q6`: where the camera is at a joint position.
int CameraPoseCommand(int argc, char** argv) {
  CommandLine args(argc, argv, 2, {});
  const Setup setup = LoadSetup(args.String("config", ""));
  const auto joints = static_cast<size_t>(setup.robot->num_joints());
  const auto& values = args.Positional(joints, joints, std::to_string(joints) + " joint positions (rad)");
  args.Finish();
  Eigen::VectorXd q(values.size());
  for (size_t i = 0; i < values.size(); ++i) {
    size_t used = 0;
    try {
      q[static_cast<Eigen::Index>(i)] = std::stod(values[i], &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != values[i].size() || !std::isfinite(q[static_cast<Eigen::Index>(i)]))
      throw UsageError("joint position '" + values[i] + "' is not a finite number");
  }
  const std::string problem = setup.robot->CheckPosition(q);
  if (!problem.empty()) throw std::invalid_argument(problem);
  const Eigen::Isometry3d X_WC = setup.robot->Flange(q) * setup.robot_params.HandEye();
  const Eigen::Vector3d p = X_WC.translation(), z = X_WC.linear().col(2), y = X_WC.linear().col(1);
  std::printf("camera at [%.3f, %.3f, %.3f] m, looking along [%.3f, %.3f, %.3f], image down [%.3f, %.3f, %.3f]\n",
              p.x(), p.y(), p.z(), z.x(), z.y(), z.z(), y.x(), y.y(), y.z());
  return 0;
}

/// `slices FILE.bt`: a collision map as text, one horizontal slice per step.
int SlicesCommand(int argc, char** argv) {
  CommandLine args(argc, argv, 2, {});
  const double step = args.Double("step", 0.1);
  const std::string file = args.Positional(1, 1, "one FILE.bt")[0];
  args.Finish();
  if (!(step > 0)) throw UsageError("--step must be > 0");
  octomap::OcTree tree(0.05);
  if (!tree.readBinary(file)) throw std::runtime_error("cannot read " + file);
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  const double cell = tree.getResolution();
  for (double z = z0 + cell / 2; z < z1; z += step) {
    std::printf("z = %.2f m (x down from %.2f, y right from %.2f; # obstacle, . free or absent)\n", z, x0, y0);
    for (double x = x0 + cell / 2; x < x1; x += cell) {
      std::string row;
      for (double y = y0 + cell / 2; y < y1; y += cell) {
        const octomap::OcTreeNode* n = tree.search(x, y, z);
        row += n != nullptr && tree.isNodeOccupied(n) ? '#' : '.';
      }
      std::printf("  %s\n", row.c_str());
    }
  }
  return 0;
}

/// `views TASK.yaml`: the candidate views, their IK solutions and which are free of the fixtures.
int ViewsCommand(int argc, char** argv) {
  CommandLine args(argc, argv, 2, {});
  const Setup setup = LoadSetup(args.String("config", ""));
  const std::string task_file = args.Positional(1, 1, "one TASK.yaml")[0];
  args.Finish();
  const TaskSpec task = LoadTask(task_file);
  InverseKinematics ik(*setup.robot, setup.robot_params.HandEye(), setup.params.ik);
  CollisionChecker checker(*setup.robot, setup.params.collision);
  checker.SetFixtures(FixtureBoxes(task.fixtures));
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(setup.robot->num_joints());
  if (!task.start_positions_rad.empty()) q0 = Eigen::Map<const Eigen::VectorXd>(task.start_positions_rad.data(), q0.size());
  int index = 0, reachable = 0, free = 0;
  for (size_t p = 0; p < task.pois.size(); ++p) {
    for (const auto& v : SampleViewSphere(task.pois[p].center_W, static_cast<int>(p), task.views)) {
      const auto solutions = ik.Solve(v.X_WC, q0);
      int free_solutions = 0;
      std::string why;
      for (const auto& q : solutions) {
        std::string w;
        if (!checker.InCollision(q, &w)) ++free_solutions; else why = w;
      }
      reachable += !solutions.empty();
      free += free_solutions > 0;
      const Eigen::Vector3d t = v.X_WC.translation();
      std::printf("%5d %s lat %d lon %2d roll %d camera [%6.3f %6.3f %6.3f]  IK %zu, %d free of fixtures%s%s\n", index,
                  task.pois[p].name.c_str(), v.latitude_index, v.longitude_index, v.roll_index, t.x(), t.y(), t.z(),
                  solutions.size(), free_solutions, why.empty() ? "" : ": ", why.c_str());
      ++index;
    }
  }
  std::printf("%d views: %d with IK, %d with a solution free of the fixtures and the arm itself\n", index, reachable, free);
  return 0;
}

/// `run TASK.yaml` (one task) or `serve` (each task a TASK_COMMAND start names).
int RunOrServeCommand(const std::string& mode, int argc, char** argv) {
  CommandLine args(argc, argv, 2, {"fresh", "hold-when-done"});
  const std::string config_file = args.String("config", "");
  const std::string method = args.String("method", "");
  const long max_iterations = args.Int("max-iterations", 0);
  const long seed = args.Int("seed", -1);
  const bool fresh = args.Flag("fresh");
  const bool hold = args.Flag("hold-when-done");
  const std::string report_dir = args.String("report-dir", "");
  const std::string state_dir = args.String("state-dir", "");
  const std::string task_file = mode == "run" ? args.Positional(1, 1, "one TASK.yaml")[0] : "";
  args.Finish();
  Setup setup = LoadSetup(config_file);
  if (!report_dir.empty()) setup.params.report_dir = report_dir;
  if (!state_dir.empty()) setup.params.state_dir = state_dir;
  auto load_task = [&](const std::string& file) {
    TaskSpec task = LoadTask(file);
    if (!method.empty()) {
      const auto methods = TaskSpec::kMethods();
      if (std::find(methods.begin(), methods.end(), method) == methods.end()) {
        throw UsageError("--method must be srp, rcp, rcv, random or oracle, got '" + method + "'");
      }
      task.method = method;
    }
    if (seed >= 0) task.seed = seed;
    if (max_iterations > 0) task.max_iterations = static_cast<int>(max_iterations);
    return task;
  };
  std::optional<TaskSpec> first;
  if (mode == "run") first = load_task(task_file);  // bad task files fail before touching the bus
  InstallStopSignals();
  Bus bus(setup.system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, setup.system.channels.heartbeat, kProcess, setup.system.bus.heartbeat_period_s);
  heartbeat.SetState(heartbeat_t::STATE_READY);
  if (first && hold) {
    if (FinishedBefore(setup.params, *first)) {
      FRONTEL_LOG(Info) << "task " << first->task_id << " (" << first->method << ") has finished already in "
                        << setup.params.state_dir << "; holding until stopped (--hold-when-done)";
    } else {
      const int status = RunTask(bus, heartbeat, setup, *first, !fresh);
      if (status != 0) return status;
      FRONTEL_LOG(Info) << "holding until stopped (--hold-when-done)";
    }
    while (!StopRequested()) bus.SpinOnce(0.1);
    return 0;
  }
  if (first) return RunTask(bus, heartbeat, setup, *first, !fresh);

  // serve: one task per TASK_COMMAND start.
  std::optional<task_command_t> start;
  int64_t last_command = 0;
  const auto sub = bus.Subscribe<task_command_t>(
      setup.system.channels.task_command, [&](const task_command_t& c, const MessageInfo&) {
        if (c.command == task_command_t::COMMAND_START && c.command_id != last_command) start = c;
      });
  while (!StopRequested()) {
    bus.SpinOnce(0.1);
    if (!start) continue;
    last_command = start->command_id;
    const std::string file = start->task_file;
    start.reset();
    try {
      RunTask(bus, heartbeat, setup, load_task(file), !fresh);
    } catch (const std::exception& e) {
      FRONTEL_LOG(Error) << "TASK_COMMAND start " << file << ": " << e.what();
    }
  }
  bus.Unsubscribe(sub);
  return 0;
}


int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "report") return ReportCommand(argc, argv);
  if (mode == "camera-pose") return CameraPoseCommand(argc, argv);
  if (mode == "slices") return SlicesCommand(argc, argv);
  if (mode == "views") return ViewsCommand(argc, argv);
  if (mode == "run" || mode == "serve") return RunOrServeCommand(mode, argc, argv);
  throw UsageError(mode.empty() ? "no command given" : "unknown command '" + mode + "'");
}

}  // namespace
}  // namespace frontel::executive

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::executive::kProcess, frontel::executive::kUsage, argc, argv,
                          [&] { return frontel::executive::Main(argc, argv); });
}
