// frontel-scorer: SRP view scoring (paper Sec. III-C/D) for a shard of each
// SCORE_REQUEST, on a replica of Σ/Φ kept through the map sync client.
//
//   frontel-scorer [--config FILE] [--shard-index I]
//   frontel-scorer image SNAPSHOT.fmap --eye X,Y,Z --look-at X,Y,Z --out FILE.png
//       [--roll DEG] [--volume-center X,Y,Z] [--volume-size M] [--config FILE]
//       [--width PX --height PX --f PX --min-range M --max-range M]
//     o_ij of one view of a frontel-map snapshot as a colour PNG (Fig. 10:
//     surfels blue, frontels red to yellow by depth) and its gain; the
//     camera defaults to the paper's virtual sensor, the predicted volume to
//     a 1.5 m cube on the point looked at.
//   frontel-scorer report-renders --out DIR [--config FILE]
//     follows the task on the bus (TASK_STATUS) with a map replica and writes
//     its pictures into DIR: map_<i>.png (the map after view i), view_<i>_oij.png
//     (the predicted o_ij of view i) and renders.md (render_follower.h)

#include <cmath>
#include <cstdio>
#include <sstream>

#include "frontel/common/cli.h"
#include "frontel/common/geometry.h"
#include "frontel/common/log.h"
#include "frontel/common/process.h"
#include "frontel/common/system_config.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/scorer/view_image_png.h"
#include "services/scorer/service/render_follower.h"
#include "services/scorer/service/scorer_service.h"

namespace frontel::scorer {
namespace {

constexpr char kProcess[] = "frontel-scorer";
constexpr char kUsage[] =
    "usage: frontel-scorer [--config FILE] [--shard-index I]\n"
    "           the SRP scoring service (SCORE_REQUEST in, SCORE_RESULT out); --shard-index\n"
    "           overrides services.frontel-scorer.shard_index (0 <= I < num_shards), so that\n"
    "           the shards of a multi-host set share one system.yaml\n"
    "       frontel-scorer image SNAPSHOT.fmap --eye X,Y,Z --look-at X,Y,Z --out FILE.png\n"
    "                      [--roll DEG] [--volume-center X,Y,Z] [--volume-size M] [--config FILE]\n"
    "                      [--width PX --height PX --f PX --min-range M --max-range M]\n"
    "           o_ij of one view of a map snapshot as a PNG, and its gain\n"
    "       frontel-scorer report-renders --out DIR [--config FILE]\n"
    "           follow the task on the bus and write its map and o_ij pictures into DIR\n";

// --name X,Y,Z as a point; throws UsageError naming the option.
Eigen::Vector3d Point(CommandLine& args, const std::string& name, const std::optional<Eigen::Vector3d>& fallback) {
  const std::string text = args.String(name, "");
  if (text.empty()) {
    if (fallback) return *fallback;
    throw UsageError("--" + name + " X,Y,Z is required");
  }
  std::istringstream in(text);
  Eigen::Vector3d p;
  char comma1 = 0, comma2 = 0;
  in >> p.x() >> comma1 >> p.y() >> comma2 >> p.z();
  if (!in || comma1 != ',' || comma2 != ',' || !in.eof() || !p.allFinite())
    throw UsageError("--" + name + " must be three finite numbers X,Y,Z, not '" + text + "'");
  return p;
}

int Image(int argc, char** argv) {
  CommandLine args(argc, argv, 2, {});
  const std::string snapshot = args.Positional(1, 1, "one SNAPSHOT.fmap")[0];
  const Eigen::Vector3d eye = Point(args, "eye", std::nullopt), target = Point(args, "look-at", std::nullopt);
  const double roll_rad = args.Double("roll", 0) * M_PI / 180;
  const std::string out = args.String("out", "");
  if (out.empty()) throw UsageError("--out FILE.png is required");
  View view;
  view.volume_center_W = Point(args, "volume-center", target);
  view.volume_size_m = args.Double("volume-size", 1.5);
  if (!(view.volume_size_m > 0) || !std::isfinite(view.volume_size_m))
    throw std::invalid_argument("--volume-size must be a finite number > 0");
  PinholeCamera camera = PaperVirtualCamera();
  camera.width = static_cast<int>(args.Int("width", camera.width));
  camera.height = static_cast<int>(args.Int("height", camera.height));
  camera.fx = camera.fy = args.Double("f", camera.fx);
  camera.cx = (camera.width - 1) / 2.0;
  camera.cy = (camera.height - 1) / 2.0;
  camera.min_range_m = args.Double("min-range", camera.min_range_m);
  camera.max_range_m = args.Double("max-range", camera.max_range_m);
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  args.Finish();
  const auto params = system.ServiceParams<ScorerParams>(kProcess);
  params.Check();
  view.X_WC = LookAt(eye, target, roll_rad);
  const CpuSplatter splatter(camera, params.threads);  // throws for a bad camera
  const map::MapStore store = [&] {
    try {
      return map::ReadSnapshot(snapshot);
    } catch (const map::SnapshotError& e) {
      throw map::SnapshotError(snapshot + ": " + e.what());
    }
  }();
  const ViewImage image = splatter.Render(DiskBlocksOf(store.blocks(), params.cull_cell_m), view, true);
  WriteViewImagePng(image, out, camera.min_range_m, camera.max_range_m);
  int64_t surfel_px = 0, frontel_px = 0;
  for (float o : image.o) {
    surfel_px += o > 0;
    frontel_px += o < 0;
  }
  const auto counts = store.Counts();
  std::printf("%s: %lld surfels, %lld frontels; view from [%.3f, %.3f, %.3f] at [%.3f, %.3f, %.3f], roll %.1f deg: "
              "gain %.6f m^2, %lld frontel and %lld surfel pixels counted; wrote %s\n",
              snapshot.c_str(), static_cast<long long>(counts.surfels), static_cast<long long>(counts.frontels),
              eye.x(), eye.y(), eye.z(), target.x(), target.y(), target.z(), roll_rad * 180 / M_PI,
              splatter.Gain(image), static_cast<long long>(frontel_px), static_cast<long long>(surfel_px),
              out.c_str());
  return 0;
}

int ReportRenders(int argc, char** argv) {
  constexpr char kRenders[] = "frontel-scorer-renders";
  log::SetProcessName(kRenders);
  CommandLine args(argc, argv, 2, {});
  const std::string out = args.String("out", "");
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  args.Finish();
  if (out.empty()) throw UsageError("--out DIR is required");
  InstallStopSignals();
  const auto params = system.ServiceParams<ScorerParams>(kProcess);
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params.report_renders, "services.frontel-scorer.report_renders");
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kRenders, system.bus.heartbeat_period_s);
  RenderFollower follower(bus, system.channels, params, out, heartbeat.instance(), &heartbeat);
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested()) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  const auto& c = follower.counters();
  std::printf("frontel-scorer report-renders: %lld map and %lld o_ij pictures in %s (%lld left out, %lld failed)\n",
              static_cast<long long>(c.maps_written), static_cast<long long>(c.views_written), out.c_str(),
              static_cast<long long>(c.missed), static_cast<long long>(c.failed));
  return 0;
}

int Main(int argc, char** argv) {
  log::SetProcessName(kProcess);
  if (argc > 1 && std::string(argv[1]) == "image") return Image(argc, argv);
  if (argc > 1 && std::string(argv[1]) == "report-renders") return ReportRenders(argc, argv);
  CommandLine args(argc, argv, 1, {});
  const SystemConfig system = SystemConfig::LoadFile(FindSystemConfig(args.String("config", "")));
  constexpr long kNotGiven = -1;
  const long shard_index = args.Int("shard-index", kNotGiven);
  args.Finish();
  auto params = system.ServiceParams<ScorerParams>(kProcess);
  if (shard_index != kNotGiven) {
    if (shard_index < 0 || shard_index >= params.num_shards) {
      throw UsageError("--shard-index " + std::to_string(shard_index) +
                       " must be >= 0 and below services.frontel-scorer.num_shards (" +
                       std::to_string(params.num_shards) + " in " + system.source() + ")");
    }
    params.shard_index = static_cast<int>(shard_index);
  }
  params.Check();
  InstallStopSignals();
  FRONTEL_LOG(Info) << "config " << system.source() << "\n"
                    << config::ToString(params, "services.frontel-scorer");
  Bus bus(system.EffectiveLcmUrl());
  Heartbeat heartbeat(bus, system.channels.heartbeat, kProcess, system.bus.heartbeat_period_s);
  ScorerService service(bus, system.channels, params, heartbeat.instance(), &heartbeat);
  FRONTEL_LOG(Info) << "backend " << service.backend() << " (" << service.backend_description() << "), shard "
                    << params.shard_index << " of " << params.num_shards << ", culling "
                    << (params.culling ? "on" : "off") << ", roll sharing " << (params.roll_sharing ? "on" : "off");
  heartbeat.SetState(heartbeat_t::STATE_READY);
  while (!StopRequested()) bus.SpinOnce(0.1);
  heartbeat.SetState(heartbeat_t::STATE_STOPPING);
  return 0;
}

}  // namespace
}  // namespace frontel::scorer

int main(int argc, char** argv) {
  return frontel::RunMain(frontel::scorer::kProcess, frontel::scorer::kUsage, argc, argv,
                          [&] { return frontel::scorer::Main(argc, argv); });
}
