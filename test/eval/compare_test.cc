// The NBV experiment's table (frontel-eval compare) on run folders with known
// figures: the merged per-run report, means over seeds, the views needed to
// reach 90 % / 95 %, and errors that name the file and key.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "frontel/eval/compare.h"

namespace frontel::eval {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// A run folder whose views reach the given ground-truth completeness at 5 mm.
std::string MakeRun(const std::string& name, const std::string& method, int seed, const std::vector<double>& gt5) {
  const std::string dir = testing::TempDir() + "/compare_test/" + name;
  fs::remove_all(dir);
  fs::create_directories(dir + "/eval");
  fs::create_directories(dir + "/reports/task-" + method + "-100");
  json per_view = json::array(), per_iteration = json::array();
  for (size_t i = 0; i < gt5.size(); ++i) {
    per_view.push_back({{"iteration", i},
                        {"completeness_paper", 1.0},
                        {"mean_qt", 100.0 * (i + 1)},
                        {"std_qt", 10.0},
                        {"completeness_gt_5mm", gt5[i]},
                        {"completeness_gt_20mm", std::min(1.0, gt5[i] + 0.05)},
                        {"accuracy_5mm", 0.99}});
    if (i > 0) {
      per_iteration.push_back({{"iteration", i},
                               {"gain", 0.01 * i},
                               {"unknown_voxels", 1000 - 100 * static_cast<int>(i)},
                               {"phase_s", {{"score", 2.0}, {"score.render", 1.5}, {"planning", 1.0}}}});
    }
  }
  std::ofstream(dir + "/eval/eval.json") << json{{"per_view", per_view}}.dump();
  std::ofstream(dir + "/reports/task-" + method + "-100/report.json")
      << json{{"scenario", "scenario1"}, {"method", method}, {"seed", seed},
              {"iterations", static_cast<int>(gt5.size()) - 1}, {"finished", true}, {"stop_reason", "reached"},
              {"contacts", 0}, {"wall_s", 100.0 * seed}, {"machine", "test"}, {"initial_unknown_voxels", 1000},
              {"per_iteration", per_iteration}}
             .dump();
  return dir;
}

TEST(Compare, MergesARunAndFindsTheViewsToReachAShare) {
  const RunResult r = LoadRun(MakeRun("a", "srp", 1, {0.5, 0.8, 0.92, 0.96}));
  EXPECT_EQ(r.method, "srp");
  EXPECT_EQ(r.seed, 1);
  ASSERT_EQ(r.per_view.size(), 4u);
  EXPECT_EQ(r.per_view[0].unknown_voxels, 1000) << "view 0: the report's initial count";
  EXPECT_EQ(r.per_view[2].unknown_voxels, 800);
  EXPECT_DOUBLE_EQ(r.per_view[2].gain, 0.02);
  EXPECT_DOUBLE_EQ(r.per_view[1].phase_s, 3.0) << "score + planning; the scorer's parts are inside score";
  EXPECT_EQ(r.ViewsToReach(0.9), 2);
  EXPECT_EQ(r.ViewsToReach(0.95), 3);
  EXPECT_FALSE(r.ViewsToReach(0.99).has_value());
}

TEST(Compare, TheTableAveragesOverSeedsAndSaysHowManyRunsReachedAShare) {
  const std::vector<RunResult> runs = {LoadRun(MakeRun("s1", "random", 1, {0.5, 0.7, 0.91})),
                                       LoadRun(MakeRun("s2", "random", 2, {0.5, 0.6, 0.8})),
                                       LoadRun(MakeRun("o1", "oracle", 1, {0.5, 0.95, 0.99}))};
  const std::string md = CompareMarkdown(runs);
  // random: final GT 5 mm (91 + 80) / 2 = 85.5 %, range 80.0-91.0; one of two reached 90 % (at view 2).
  EXPECT_NE(md.find("| scenario1 | random | 2 | 2.0 | 100.0 % | 300 | 10 | 85.5 % (80.0-91.0) | "),
            std::string::npos)
      << md;
  EXPECT_NE(md.find("| 2.0 (1/2) | - (0/2) | 0 | 150 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| scenario1 | oracle | 1 | 2.0 | 100.0 % | 300 | 10 | 99.0 % | 100.0 % | 99.0 % | 1.0 | 1.0 | 0 | 100 |"),
            std::string::npos)
      << md;
  const json results = json::parse(CompareJson(runs));
  ASSERT_EQ(results.at("runs").size(), 3u);
  EXPECT_EQ(results.at("runs")[0].at("views_to_90"), 2);
  EXPECT_TRUE(results.at("runs")[1].at("views_to_90").is_null());
  EXPECT_DOUBLE_EQ(results.at("runs")[2].at("final").at("completeness_gt_5mm").get<double>(), 0.99);
  const std::string png = testing::TempDir() + "/compare_test/nbv.png";
  PlotMethods(runs, png);
  EXPECT_GT(fs::file_size(png), 1000u);
}

TEST(Compare, AMissingFileOrKeyIsNamed) {
  const std::string dir = MakeRun("bad", "srp", 1, {0.5, 0.6});
  try {
    LoadRun(dir + "/nowhere");
    ADD_FAILURE() << "a folder without reports loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("report.json"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/eval/eval.json") << R"({"per_view": [{"iteration": 0}]})";
  try {
    LoadRun(dir);
    ADD_FAILURE() << "a view without figures loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("eval.json: no key 'completeness_paper'"), std::string::npos) << e.what();
  }
  std::ofstream(dir + "/eval/eval.json") << "{not json";
  EXPECT_THROW(LoadRun(dir), std::runtime_error);
}

}  // namespace
}  // namespace frontel::eval
