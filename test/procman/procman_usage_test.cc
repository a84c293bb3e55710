// The deputy's CPU figures in procman's units (procinfo_linux.cpp and
// procman_deputy.cpp's UpdateCpuTimes): /proc/stat's "cpu" line counted as
// user + nice + system (busy) and those + idle (total), and a command's
// cpu_usage as its ticks over the host's total ticks of all cores.

#include <gtest/gtest.h>

#include "frontel/procman/proc_usage.h"

namespace frontel::procman::internal {
namespace {

TEST(ProcUsage, HostCpuCountsTheFirstFourFieldsOfTheCpuLineAsProcmanDoes) {
  const std::string stat =
      "cpu  100 20 30 400 50 5 5 0 0 0\n"
      "cpu0 50 10 15 200 25 3 2 0 0 0\n"
      "cpu1 50 10 15 200 25 2 3 0 0 0\n"
      "intr 12345\n";
  const auto host = ParseHostCpu(stat);
  ASSERT_TRUE(host);
  EXPECT_EQ(host->busy, 150u) << "user + nice + system";
  EXPECT_EQ(host->total, 550u) << "busy + idle; iowait, irq, softirq and steal are left out";
  EXPECT_FALSE(ParseHostCpu("cpu0 1 2 3 4\n")) << "only the all-cores line counts";
  EXPECT_FALSE(ParseHostCpu("cpu  1 2 x 4\n"));
  EXPECT_FALSE(ParseHostCpu(""));
}

TEST(ProcUsage, CpuUsageIsAShareOfTheWholeMachine) {
  // One thread busy for the whole interval on a 4-core host: 100 ticks of
  // every core's 100 = 400 host ticks, so 0.25, not 1.0 (one core).
  EXPECT_FLOAT_EQ(CpuFraction(1000, 1100, 50000, 50400), 0.25f);
  EXPECT_FLOAT_EQ(CpuFraction(0, 0, 10, 20), 0.0f);
  EXPECT_FLOAT_EQ(CpuFraction(0, 20, 10, 20), 0.0f) << "more than the host had: inconsistent, 0";
  EXPECT_FLOAT_EQ(CpuFraction(5, 4, 10, 20), 0.0f) << "a counter going back (pid reused): 0";
  EXPECT_FLOAT_EQ(CpuFraction(0, 0, 20, 20), 0.0f) << "an empty interval";
  EXPECT_FLOAT_EQ(CpuFraction(0, 10, 0, 10), 1.0f);
}

TEST(ProcUsage, TheLiveHostCpuLineParses) {
  const auto host = ReadHostCpu();
  ASSERT_TRUE(host);
  EXPECT_GT(host->total, host->busy);
}

}  // namespace
}  // namespace frontel::procman::internal
