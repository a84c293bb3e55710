#include "services/executive/service/nbv_task.h"

#include <cstdio>

#include "services/executive/service/task_report.h"

namespace frontel::executive {

NbvTask::NbvTask(Bus& bus, const ChannelNames& channels, TaskSpec task, ExecutiveParams params, TaskWorld world)
    : task_(std::move(task)), params_(std::move(params)), world_(std::move(world)) {
  if (world_.robot == nullptr) throw std::invalid_argument("NbvTask: no robot model");
  if (task_.pois.empty()) throw std::invalid_argument("task " + task_.task_id + ": no POIs");
  bus_ports_ = std::make_unique<NbvBusPorts>(bus, channels, task_, params_, *world_.robot);
  motion_ = std::make_unique<ArmMotion>(*world_.robot, world_.X_FC, world_.fixtures, task_.known_free, params_.ik,
                                        params_.collision, params_.planner);
  NbvLoopSettings settings;
  settings.timing = params_.timing;
  settings.state_dir = params_.state_dir;
  settings.report_dir = params_.report_dir;
  loop_ = std::make_unique<NbvLoop>(task_, *world_.robot, settings,
                                    NbvPorts{*bus_ports_, *motion_, *bus_ports_, *bus_ports_, *bus_ports_});
}

TaskProgress NbvTask::Run(bool resume) {
  loop_->on_first_view = [this](int64_t unknown) {
    std::printf("frontel-executive: task %s (%s): first view: %ld unknown voxels in the POIs%s\n",
                task_.task_id.c_str(), task_.method.c_str(), static_cast<long>(unknown),
                task_.stations.empty() ? "" : " of the station");
    std::fflush(stdout);
  };
  loop_->on_iteration = [this](const IterationRecord& r) {
    std::printf(
        "frontel-executive: view %d/%d  best gain %.5g  view %d (%s) gain %.5g  tried %d  planning %.2f s  "
        "unknown voxels %ld\n",
        r.iteration, task_.max_iterations, r.best_gain, r.chosen_view, r.chosen_poi.c_str(), r.chosen_gain,
        r.attempts, r.phase_s.count("planning") ? r.phase_s.at("planning") : 0.0, static_cast<long>(r.unknown_voxels));
    std::fflush(stdout);
    if (on_iteration) on_iteration(r);
  };
  loop_->on_end = [this](const TaskProgress& progress) { WriteReport(progress, task_, progress.run_folder); };
  return loop_->Run(resume);
}

}  // namespace frontel::executive
