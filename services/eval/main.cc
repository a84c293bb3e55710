// frontel-eval: the reconstruction figures of an NBV run (services/eval/README.md).
//
//   frontel-eval run --scene FILE --out DIR [--config FILE] [--no-record]
//       on the bus until the task is DONE or FAILED: eval.json and eval.md in
//       DIR after every view, and eval_input.lcmlog (what it used) unless --no-record
//   frontel-eval offline LOG.lcmlog --scene FILE --out DIR [--config FILE]
//       the same figures from a recorded run (its eval_input.lcmlog, or an
//       lcm-logger log holding DEPTH_FRAME, OBSERVE, TSDF_ACK, TASK_STATUS, POI_INIT and CANDIDATE_VIEWS)
//   frontel-eval compare RUN_DIR... --out DIR
//       the experiment's table from run folders (eval/eval.json and
//       reports/*/report.json in each): nbv.json, nbv.md, nbv.png in DIR

#include <cstdio>
#include <filesystem>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/common/cli.h"
#include "frontel/common/durable_file.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/eval/compare.h"
#include "frontel/sim_world/scene_loader.h"
#include "services/eval/service/eval_node.h"
#ifdef FRONTEL_SIM_WITH_GL
#include "frontel/sim_world/depth_renderer.h"
#endif

namespace frontel::eval {
namespace {

constexpr char kProcess[] = "frontel-eval";
constexpr char kUsage[] =
    "usage: frontel-eval run --scene FILE --out DIR [--config FILE] [--no-record]\n"
    "           evaluate the task on the bus until it ends: eval.json and eval.md in DIR after\n"
    "           every view, and eval_input.lcmlog (the messages used) unless --no-record\n"
    "       frontel-eval offline LOG.lcmlog --scene FILE --out DIR [--config FILE]\n"
    "           the same figures from a recorded run\n"
    "       frontel-eval compare RUN_DIR... --out DIR\n"
    "           the table of several runs (./frontel bench nbv): nbv.json, nbv.md, nbv.png\n";

/// The true scene's depth from the candidate views, with the sensor's camera.
std::function<DepthRender(const PinholeCamera&)> RendererFactory(const sim::Scene& scene) {
  return [&scene](const PinholeCamera& camera) -> DepthRender {
#ifdef FRONTEL_SIM_WITH_GL
    auto renderer = std::make_shared<sim::DepthRenderer>(camera);
    renderer->SetScene(scene);
    FRONTEL_LOG(Info) << "observability: rendering the candidate views with "
                      << renderer->device_description();
    return [renderer](const Eigen::Isometry3d& X_WC) { return renderer->Render(X_WC); };
#else
    (void)scene;
    (void)camera;
    throw std::runtime_error("observability needs the GL build (services.frontel-eval.observability: false)");
#endif
  };
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  const std::string mode = argc > 1 ? argv[1] : "";
  if (mode == "compare") {
    CommandLine args(argc, argv, 2, {});
    const std::string out = args.String("out", "");
    const auto dirs = args.Positional(1, 100000, "RUN_DIR...");
    args.Finish();
    if (out.empty()) throw UsageError("--out DIR is required");
    std::vector<RunResult> runs;
    for (const auto& dir : dirs) runs.push_back(LoadRun(dir));
    std::filesystem::create_directories(out);
    auto write = [](const std::string& file, const std::string& text) {
      WriteFileDurably(file, {{text.data(), text.size()}});
    };
    write(out + "/nbv.json", CompareJson(runs) + "\n");
    write(out + "/nbv.md", CompareMarkdown(runs));
    PlotMethods(runs, out + "/nbv.png");
    std::printf("%s\nfrontel-eval: %zu runs -> %s/nbv.json, nbv.md, nbv.png\n", CompareMarkdown(runs).c_str(),
                runs.size(), out.c_str());
    return 0;
  }
  if (mode != "run" && mode != "offline")
    throw UsageError(mode.empty() ? "no command given" : "unknown command '" + mode + "'");
  CommandLine args(argc, argv, 2, {"no-record"});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  const std::string scene_file = args.String("scene", "");
  const std::string out = args.String("out", "");
  const bool record = mode == "run" && !args.Flag("no-record");
  const std::string log_file = mode == "offline" ? args.Positional(1, 1, "one LOG.lcmlog")[0] : "";
  args.Finish();
  if (scene_file.empty() || out.empty()) throw UsageError("--scene FILE and --out DIR are required");
  const auto params = system.ServiceParams<EvalParams>(kProcess);
  params.Check();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-eval");
  const sim::Scene scene = sim::LoadScene(scene_file);
  Evaluator evaluator(scene, params);

  if (mode == "offline") {
    Bus bus("memq://");
    EvalNode node(bus, system.channels, evaluator, out, RendererFactory(scene), "");
    const int64_t events = PlayLog(bus, log_file, [&] { node.Poll(false); });
    node.Finish();
    std::printf("frontel-eval: %lld events of %s, %lld frames used, %zu views -> %s/eval.json\n",
                static_cast<long long>(events), log_file.c_str(), static_cast<long long>(node.frames_used()),
                evaluator.records().size(), out.c_str());
    return 0;
  }
  InstallStopSignals();
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  EvalNode node(bus, system.channels, evaluator, out, RendererFactory(scene),
                record ? out + "/eval_input.lcmlog" : "");
  const Heartbeat::CounterRegistration counters = heartbeat.AddCounters([&](const Heartbeat::CounterSink& put) {
    put("frames_used", node.frames_used());
    put("views_evaluated", static_cast<int64_t>(evaluator.records().size()));
  });
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested() && !node.done()) {
    bus.SpinOnce(0.1);
    node.Poll(false);
  }
  node.Finish();
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  std::printf("frontel-eval: %zu views evaluated -> %s/eval.json\n", evaluator.records().size(), out.c_str());
  return 0;
}

}  // namespace
}  // namespace frontel::eval

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::eval::kProcess, frontel::eval::kUsage, argc, argv,
                          [&] { return frontel::eval::Main(argc, argv); });
}
