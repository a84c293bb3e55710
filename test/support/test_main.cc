#include <gtest/gtest.h>

#include <cstdio>
#include <string>
#include <vector>

#include "frontel/common/log.h"

namespace {

// Prints every failed assertion once more after the last test. The bus
// tests print their processes' logs (thousands of lines) around the
// failures, and CI keeps only a log's head and tail: without this a flaky
// failure there leaves only its test's name.
class FailureRecap : public testing::EmptyTestEventListener {
 public:
  // The name is kept here: UnitTest::current_test_info() takes the lock
  // gtest holds while it reports a result (asking for it there deadlocks).
  void OnTestStart(const testing::TestInfo& test) override {
    test_ = std::string(test.test_suite_name()) + "." + test.name();
  }
  void OnTestEnd(const testing::TestInfo&) override { test_ = "(outside a test)"; }
  void OnTestPartResult(const testing::TestPartResult& result) override {
    if (!result.failed()) return;
    const std::string where = test_ + " at " + (result.file_name() ? result.file_name() : "unknown file") + ":" +
                              std::to_string(result.line_number());
    failures_.push_back(where + "\n" + result.message());
  }
  void OnTestProgramEnd(const testing::UnitTest&) override {
    if (failures_.empty()) return;
    std::printf("\nfailed assertions (%zu, repeated from above):\n", failures_.size());
    for (const std::string& f : failures_) std::printf("--- %s\n", f.c_str());
    std::fflush(stdout);
  }

 private:
  std::string test_ = "(outside a test)";
  std::vector<std::string> failures_;
};

}  // namespace

int main(int argc, char** argv) {
  testing::InitGoogleTest(&argc, argv);
  frontel::log::SetProcessName("test");
  testing::UnitTest::GetInstance()->listeners().Append(new FailureRecap);  // gtest owns it
  return RUN_ALL_TESTS();
}
