// frontel-executive run --hold-when-done, as chaos.cfg runs it under
// auto_respawn (procman restarts whatever ends): respawned over a state
// folder whose task has finished, it neither exits (the deputy would start it
// again and again) nor starts the task afresh (a new POI_INIT would clear the
// POIs of the finished map); it writes the finished run's report again (a
// kill between saving the finished progress and the report leaves none) and
// holds until SIGTERM, then exits 0.

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "frontel/executive/task_progress.h"
#include "support/test_support.h"

namespace frontel::executive {
namespace {

namespace fs = std::filesystem;

TEST(HoldWhenDone, ARespawnOverAFinishedTaskHoldsAndWritesItsReportAgain) {
  const fs::path dir = fs::path(testing::TempDir()) / "hold_when_done_test";
  fs::remove_all(dir);
  fs::create_directories(dir / "state");
  TaskProgress done;
  done.task_id = "e2e_small";  // test/executive/e2e/task_small.yaml
  done.method = "srp";
  done.run_folder = (dir / "reports" / "e2e_small-srp-1").string();
  done.initialised = true;
  done.initial_unknown_voxels = 1000;
  IterationRecord view;
  view.iteration = 1;
  view.unknown_voxels = 600;
  done.iterations = {view};
  done.finished = true;
  done.stop_reason = "reached 1 views";
  const std::string progress_file = (dir / "state" / "e2e_small-srp.json").string();
  SaveProgress(done, progress_file);

  test::ChildProcess executive({test::BinaryDir() + "/bin/frontel-executive", "run",
                                test::SourceDir() + "/test/executive/e2e/task_small.yaml", "--config",
                                test::SourceDir() + "/config/system.yaml", "--state-dir", (dir / "state").string(),
                                "--report-dir", (dir / "reports").string(), "--hold-when-done"});
  const fs::path report = fs::path(done.run_folder) / "report.json";
  for (int i = 0; i < 300 && !fs::exists(report) && executive.Running(); ++i) {
    ::usleep(100000);
  }
  ASSERT_TRUE(fs::exists(report)) << "the finished run's report was not written again";
  EXPECT_TRUE(executive.Running()) << "exited instead of holding";
  executive.Signal(SIGTERM);
  EXPECT_EQ(executive.Wait(30.0), 0);
  // Nothing started afresh: the same finished progress, no other run folder.
  const TaskProgress after = LoadProgress(progress_file);
  EXPECT_TRUE(after.finished);
  EXPECT_EQ(after.run_folder, done.run_folder);
  EXPECT_EQ(after.iterations.size(), 1u);
  size_t folders = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir / "reports")) ++folders;
  EXPECT_EQ(folders, 1u);
  std::ifstream in(report);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_NE(text.str().find("reached 1 views"), std::string::npos) << text.str();
}

}  // namespace
}  // namespace frontel::executive
