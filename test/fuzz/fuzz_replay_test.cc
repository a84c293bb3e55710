// A fuzz target's harness without libFuzzer (README.md): its seeds (valid
// inputs made from the tests' own data) and its committed corpus
// (corpus/<target>/: inputs that once found a bug, and a few hostile ones)
// each run once. The harness aborts on a finding, which fails the test, and
// this keeps every harness compiling and running in CI.

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>

#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

TEST(FuzzReplay, SeedsRunClean) {
  const std::vector<Seed> seeds = TargetSeeds();
  ASSERT_FALSE(seeds.empty());
  for (const Seed& seed : seeds) {
    SCOPED_TRACE(seed.name);
    EXPECT_EQ(LLVMFuzzerTestOneInput(seed.bytes.data(), seed.bytes.size()), 0);
  }
}

// Every prefix of a few seeds: the truncated inputs of every field.
TEST(FuzzReplay, TruncatedSeedsRunClean) {
  const std::vector<Seed> seeds = TargetSeeds();
  for (size_t i = 0; i < seeds.size() && i < 4; ++i) {
    const auto& bytes = seeds[i].bytes;
    const size_t step = std::max<size_t>(1, bytes.size() / 64);
    for (size_t n = 0; n < bytes.size(); n += step) {
      EXPECT_EQ(LLVMFuzzerTestOneInput(bytes.data(), n), 0) << seeds[i].name << " cut at " << n;
    }
  }
}

TEST(FuzzReplay, CommittedCorpusRunsClean) {
  namespace fs = std::filesystem;
  const fs::path dir = SourcePath("test/fuzz/corpus/" FRONTEL_FUZZ_TARGET);
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no committed corpus in " << dir;
  int n = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    SCOPED_TRACE(entry.path().string());
    const auto bytes = ReadFileBytes(entry.path().string());
    EXPECT_EQ(LLVMFuzzerTestOneInput(bytes.data(), bytes.size()), 0);
    ++n;
  }
  EXPECT_GT(n, 0) << dir << " is empty";
}

}  // namespace
}  // namespace frontel::fuzz
