// frontel's log lines: with FRONTEL_LOG_DIR set, each process also writes
// them, complete, to DIR/<process>-<pid>.log (under a supervisor the copy
// that reaches the sheriff over a lossy bus may miss lines).

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "frontel/common/log.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;

TEST(Log, FrontelLogDirKeepsEveryLineOfTheProcessInItsOwnFile) {
  const fs::path dir = fs::path(testing::TempDir()) / "log_test";
  fs::remove_all(dir);
  fs::create_directories(dir);
  // In a child, so the file is opened at its first line (as in a process
  // that sets the variable before starting, what the deputy does).
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    setenv("FRONTEL_LOG_DIR", dir.c_str(), 1);
    log::SetProcessName("frontel-logtest");
    for (int i = 0; i < 100; ++i) FRONTEL_LOG(Warn) << "line " << i;
    FRONTEL_LOG(Debug) << "below the level";
    _exit(0);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  const fs::path file = dir / ("frontel-logtest-" + std::to_string(child) + ".log");
  std::ifstream in(file);
  ASSERT_TRUE(in) << "no " << file;
  int n = 0;
  for (std::string line; std::getline(in, line); ++n) {
    EXPECT_NE(line.find("[frontel-logtest "), std::string::npos) << line;
    EXPECT_NE(line.find(" W] line " + std::to_string(n)), std::string::npos) << line;
  }
  EXPECT_EQ(n, 100);
}

}  // namespace
}  // namespace frontel
