// The NBV task end to end on a real bus (inside the private network
// namespace): every frontel process, launched as users launch them, through
// frontel-sheriff and config/procman/nbv.cfg, on the small scene with a
// 128^3 volume and few views. The task completes, the simulator reports no
// contact with the true scene, frontel-eval's completeness rises over the
// views (and comes out the same offline from what it recorded),
// frontel-scorer report-renders writes the map after every view and each
// chosen view's o_ij; and a
// task whose executive is killed (and whose scorer dies) carries on from its
// last completed view. The views are predicted in the volume frontel-tsdf
// announces (TSDF_STATUS), and each view's OBSERVE puts the volume exactly
// where its SCORE_REQUEST predicted it.

#include <gtest/gtest.h>
#include <signal.h>

#include <cmath>
#include <algorithm>
#include <array>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <set>

#include "frontel/bus/bus.h"
#include "frontel/common/system_config.h"
#include "frontel/common/time.h"
#include "frontel/common/volume_grid.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/score_request_t.hpp"
#include "frontel/task_status_t.hpp"
#include "frontel/tsdf_status_t.hpp"
#include "e2e/small_task_system.h"
#include "procman_lcm/deputy_info_t.hpp"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

/// A run folder with a system.yaml for it: the repository's, with the small
/// scene, a 128^3 volume and absolute paths; the environment nbv.cfg reads.
std::string PrepareRun(const std::string& name) {
  const std::string dir = testing::TempDir() + "/nbv_bus_test/" + name;
  fs::remove_all(dir);
  fs::create_directories(dir + "/map");
  const std::string src = test::SourceDir();
  test::WriteSmallTaskSystem(dir + "/system.yaml");
  setenv("FRONTEL_CONFIG", (dir + "/system.yaml").c_str(), 1);
  setenv("FRONTEL_SCENE", (src + "/config/scenes/test_small.yaml").c_str(), 1);
  setenv("FRONTEL_TASK", (src + "/test/executive/e2e/task_small.yaml").c_str(), 1);
  setenv("FRONTEL_METHOD", "srp", 1);
  setenv("FRONTEL_RUN_DIR", dir.c_str(), 1);
  setenv("FRONTEL_LCM_URL", SystemConfig::LoadFile(dir + "/system.yaml").EffectiveLcmUrl().c_str(), 1);
  return dir;
}

/// frontel-sheriff running nbv.cfg's script "task" (the services, the
/// evaluation, the executive to its end) as the demo does, within 240 s.
std::vector<std::string> TaskScript() {
  return {test::BinaryDir() + "/bin/frontel-sheriff", test::SourceDir() + "/config/procman/nbv.cfg",
          "--lone", "--script", "task", "--exit-when-done", "--script-timeout", "240", "--no-table"};
}

nlohmann::json ReadReport(const std::string& run_dir) {
  for (const auto& entry : fs::directory_iterator(run_dir + "/reports")) {
    std::ifstream in(entry.path() / "report.json");
    if (in) return nlohmann::json::parse(in);
  }
  ADD_FAILURE() << "no report.json under " << run_dir << "/reports";
  return {};
}

void ExpectCompletedWithoutContact(const nlohmann::json& report) {
  ASSERT_FALSE(report.is_null());
  EXPECT_TRUE(report.at("finished").get<bool>()) << report.at("stop_reason");
  EXPECT_EQ(report.at("contacts"), 0) << "the simulator saw the arm touch the true scene";
  const auto& views = report.at("per_iteration");
  ASSERT_GE(views.size(), 2u) << report.at("stop_reason");
  EXPECT_LT(views.back().at("unknown_voxels").get<int64_t>(), report.at("initial_unknown_voxels").get<int64_t>());
}

nlohmann::json ReadJson(const std::string& file) {
  std::ifstream in(file);
  if (!in) {
    ADD_FAILURE() << "no " << file;
    return {};
  }
  return nlohmann::json::parse(in);
}

/// frontel-eval's figures: one record per view, completeness rising (G only
/// grows, so it never falls), and the same figures again offline from the
/// messages the live evaluation used.
void ExpectEvaluation(const std::string& dir) {
  const nlohmann::json live = ReadJson(dir + "/eval/eval.json");
  ASSERT_FALSE(live.is_null());
  const auto& views = live.at("per_view");
  ASSERT_GE(views.size(), 2u) << "frontel-eval recorded fewer than two views";
  EXPECT_TRUE(views.back().at("observability_known").get<bool>()) << "the candidate views were never rendered";
  EXPECT_GT(views.back().at("observable_points").get<int64_t>(), 0);
  EXPECT_LT(views.back().at("observable_points").get<int64_t>(), views.back().at("truth_points").get<int64_t>())
      << "some true points (the mug's bottom on the table) no candidate view shows";
  // The loose figures saturate on this small task (the paper's is near 100 % after the first view).
  EXPECT_GT(views.back().at("completeness_gt_5mm").get<double>(),
            views.front().at("completeness_gt_5mm").get<double>() + 0.01)
      << "the ground-truth completeness at 5 mm did not rise over the views";
  for (const char* key : {"completeness_paper", "completeness_gt_5mm", "completeness_gt_20mm"}) {
    for (size_t i = 1; i < views.size(); ++i) {
      EXPECT_GE(views[i].at(key).get<double>(), views[i - 1].at(key).get<double>()) << key << ", view " << i;
    }
  }
  EXPECT_GT(views.back().at("accuracy_5mm").get<double>(), 0.5) << "most acquired points lie on the true surface";
  EXPECT_GT(fs::file_size(dir + "/eval/completeness.png"), 1000u) << "no completeness plot";

  const std::string offline_dir = dir + "/eval_offline";
  const std::string command = test::BinaryDir() + "/bin/frontel-eval offline " + dir + "/eval/eval_input.lcmlog --scene " +
                              test::SourceDir() + "/config/scenes/test_small.yaml --out " + offline_dir +
                              " --config " + dir + "/system.yaml";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  const nlohmann::json offline = ReadJson(offline_dir + "/eval.json");
  EXPECT_EQ(offline.at("per_view"), live.at("per_view")) << "offline figures differ from the live ones";
}

/// frontel-scorer report-renders' pictures: the map after the first view and
/// after each view taken, and the o_ij of each view taken.
void ExpectRenders(const std::string& dir, const nlohmann::json& report) {
  ASSERT_FALSE(report.is_null());
  const size_t views = report.at("per_iteration").size();
  for (size_t i = 0; i <= views; ++i) {
    const std::string map = dir + "/renders/map_" + std::to_string(i) + ".png";
    ASSERT_TRUE(fs::exists(map)) << map;
    EXPECT_GT(fs::file_size(map), 1000u) << map;
    if (i == 0) continue;
    const std::string oij = dir + "/renders/view_" + std::to_string(i) + "_oij.png";
    ASSERT_TRUE(fs::exists(oij)) << oij;
    EXPECT_GT(fs::file_size(oij), 100u) << oij;
  }
  EXPECT_FALSE(fs::exists(dir + "/renders/map_" + std::to_string(views + 1) + ".png"));
  std::ifstream in(dir + "/renders/renders.md");
  std::stringstream md;
  md << in.rdbuf();
  EXPECT_NE(md.str().find("](view_" + std::to_string(views) + "_oij.png)"), std::string::npos) << md.str();
  EXPECT_EQ(md.str().find("not drawn"), std::string::npos) << "a picture was left out:\n" << md.str();
  // The executive's own report no longer draws them.
  for (const auto& entry : fs::directory_iterator(dir + "/reports")) {
    EXPECT_FALSE(fs::exists(entry.path() / "map_0.png")) << entry.path();
  }
}

TEST(NbvBus, TheTaskCompletesThroughTheSheriffWithoutContactAndCompletenessRises) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string dir = PrepareRun("sheriff");
  const SystemConfig system = SystemConfig::LoadFile(dir + "/system.yaml");
  Bus bus(system.EffectiveLcmUrl());
  std::vector<task_status_t> statuses;
  bus.Subscribe<task_status_t>(system.channels.task_status,
                               [&](const task_status_t& s, const MessageInfo&) { statuses.push_back(s); });
  // The volume contract: predicted centres (SCORE_REQUEST), re-centring
  // OBSERVEs, and where frontel-tsdf says its volume went.
  std::vector<tsdf_status_t> volumes;
  std::set<std::array<double, 3>> predicted;
  std::vector<std::array<double, 3>> recentred;
  bus.Subscribe<tsdf_status_t>(system.channels.tsdf_status,
                               [&](const tsdf_status_t& s, const MessageInfo&) { volumes.push_back(s); });
  bus.Subscribe<score_request_t>(system.channels.score_request,
                                 [&](const score_request_t& r, const MessageInfo&) {
                                   for (const auto& c : r.volume_center_W)
                                     predicted.insert({c[0], c[1], c[2]});
                                 });
  bus.Subscribe<observe_t>(system.channels.observe, [&](const observe_t& o, const MessageInfo&) {
    if (o.recenter) recentred.push_back({o.volume_center_W[0], o.volume_center_W[1], o.volume_center_W[2]});
  });
  // As the demo runs it: every command's output kept in the run folder.
  std::vector<std::string> script = TaskScript();
  script.insert(script.end(), {"--output-dir", dir + "/logs"});
  test::ChildProcess sheriff(script);
  int status = -1;
  bus.SpinUntil(
      [&] {
        status = sheriff.Wait(0.0);
        return status >= 0;
      },
      280.0);
  ASSERT_EQ(status, 0) << "the sheriff's script failed or timed out";
  ExpectCompletedWithoutContact(ReadReport(dir));
  ExpectEvaluation(dir);
  ExpectRenders(dir, ReadReport(dir));
  ASSERT_FALSE(statuses.empty()) << "no TASK_STATUS on the bus";
  EXPECT_EQ(statuses.back().state, task_status_t::STATE_DONE) << statuses.back().message;
  EXPECT_TRUE(fs::exists(dir + "/task.lcmlog")) << "lcm-logger recorded nothing";
  // The tsdf's frames per cycle, from its log in the run folder (the demo's frame_cycles.md).
  for (const char* command : {"tsdf", "map", "executive"}) {
    EXPECT_TRUE(fs::exists(dir + "/logs/" + command + ".log")) << "no output kept of " << command;
  }
  const std::string cycles = dir + "/frame_cycles.md";
  EXPECT_EQ(std::system((test::SourceDir() + "/scripts/frame_cycles.sh " + dir + " > " + cycles).c_str()), 0);
  std::ifstream cycles_in(cycles);
  const std::string table((std::istreambuf_iterator<char>(cycles_in)), {});
  EXPECT_NE(table.find("| OBSERVE | moving: received"), std::string::npos) << table;
  EXPECT_NE(table.find("dropped as stale: "), std::string::npos) << table;

  ASSERT_FALSE(volumes.empty()) << "no TSDF_STATUS on the bus";
  const VolumeGrid grid{volumes.back().resolution, volumes.back().voxel_m, volumes.back().snap_voxels};
  EXPECT_EQ(grid.voxels, 128);  // services.frontel-tsdf.volume of PrepareRun
  EXPECT_EQ(grid.voxel_m, 0.0117);
  ASSERT_FALSE(predicted.empty()) << "no SCORE_REQUEST seen";
  for (const auto& c : predicted) {
    EXPECT_TRUE(grid.IsSnappedCenter(Eigen::Vector3d(c[0], c[1], c[2])))
        << "predicted off the announced grid";
  }
  ASSERT_FALSE(recentred.empty()) << "no view's OBSERVE re-centred the volume";
  for (const auto& c : recentred) {
    EXPECT_EQ(predicted.count(c), 1u) << "an OBSERVE re-centred where no view was predicted";
    const bool announced = std::any_of(volumes.begin(), volumes.end(), [&](const tsdf_status_t& s) {
      return s.center_W[0] == c[0] && s.center_W[1] == c[1] && s.center_W[2] == c[2];
    });
    EXPECT_TRUE(announced) << "frontel-tsdf never announced its volume at the predicted centre [" << c[0]
                           << " " << c[1] << " " << c[2] << "]";
  }
}

TEST(NbvBus, TheOracleBaselineIsScoredByFrontelEvalFromTheGroundTruth) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string dir = PrepareRun("oracle");
  setenv("FRONTEL_METHOD", "oracle", 1);
  test::ChildProcess sheriff(TaskScript());
  const int status = sheriff.Wait(280.0);
  ASSERT_EQ(status, 0) << "the sheriff's script failed or timed out";
  const nlohmann::json report = ReadReport(dir);
  ExpectCompletedWithoutContact(report);
  EXPECT_EQ(report.at("method"), "oracle");
  // The oracle's gain: true points the view shows that G has not acquired
  // (counted at 2 mm): whole points, and fewer as the views add up.
  const auto& views = report.at("per_iteration");
  for (const auto& v : views) {
    const double gain = v.at("gain").get<double>();
    EXPECT_GT(gain, 0) << "view " << v.at("iteration");
    EXPECT_EQ(gain, std::floor(gain)) << "a count of true points";
  }
  EXPECT_LT(views.back().at("best_gain").get<double>(), views.front().at("best_gain").get<double>());
  ExpectEvaluation(dir);
}

TEST(NbvBus, AKilledExecutiveResumesAfterItsLastViewAndTheScorerComesBack) {
  FRONTEL_REQUIRE_ISOLATED_NETWORK();
  const std::string dir = PrepareRun("resume");
  const SystemConfig system = SystemConfig::LoadFile(dir + "/system.yaml");
  Bus bus(system.EffectiveLcmUrl());
  std::optional<task_status_t> status;
  std::map<std::string, int> pids;  // command id -> pid, from the deputy
  bus.Subscribe<task_status_t>(system.channels.task_status,
                               [&](const task_status_t& s, const MessageInfo&) { status = s; });
  bus.Subscribe<procman_lcm::deputy_info_t>(
      system.channels.pm_info, [&](const procman_lcm::deputy_info_t& info, const MessageInfo&) {
        for (const auto& c : info.cmds) pids[c.cmd.command_id] = c.pid;
      });
  // The services through the sheriff (auto_respawn brings a dead scorer back);
  // the executive by hand so the test can kill it.
  test::ChildProcess sheriff({test::BinaryDir() + "/bin/frontel-sheriff", test::SourceDir() + "/config/procman/nbv.cfg",
                              "--lone", "--start", "services", "--no-table"});
  ASSERT_TRUE(bus.SpinUntil([&] { return pids["scorer"] > 0 && pids["tsdf"] > 0 && pids["map"] > 0; }, 30.0));
  bus.SpinFor(2.0);
  const std::vector<std::string> executive = {test::BinaryDir() + "/bin/frontel-executive", "run",
                                              test::SourceDir() + "/test/executive/e2e/task_small.yaml",
                                              "--state-dir", dir + "/state", "--report-dir", dir + "/reports"};
  {
    test::ChildProcess first(executive);
    ASSERT_TRUE(bus.SpinUntil([&] { return status && status->iteration >= 1; }, 120.0)) << "no first view";
    first.Signal(SIGKILL);
    first.Wait(5.0);
  }
  const int views_before = status->iteration;
  // The scorer dies too; the deputy restarts it and its replica syncs again.
  const int scorer_pid = pids["scorer"];
  ASSERT_GT(scorer_pid, 0);
  kill(scorer_pid, SIGKILL);
  ASSERT_TRUE(bus.SpinUntil([&] { return pids["scorer"] > 0 && pids["scorer"] != scorer_pid; }, 20.0))
      << "the deputy did not respawn the scorer";
  test::ChildProcess second(executive);
  int code = -1;
  bus.SpinUntil(
      [&] {
        code = second.Wait(0.0);
        return code >= 0;
      },
      180.0);
  EXPECT_EQ(code, 0) << "the resumed executive failed";
  sheriff.Signal(SIGTERM);
  sheriff.Wait(30.0);

  const auto report = ReadReport(dir);
  ExpectCompletedWithoutContact(report);
  EXPECT_EQ(report.at("restarts"), 1);
  ASSERT_GE(report.at("per_iteration").size(), static_cast<size_t>(views_before));
  for (size_t i = 0; i < report.at("per_iteration").size(); ++i) {
    EXPECT_EQ(report.at("per_iteration")[i].at("iteration"), static_cast<int>(i) + 1) << "views renumbered";
  }
}

}  // namespace
}  // namespace frontel::executive
