// `frontel-tsdf fuse DIR --out DIR` on a few living-room frames writes Σ/Φ as
// PLY files whose headers match their sizes and, with --snapshot, a map
// snapshot holding the same elements; bad usage exits 2.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "frontel/map_model/snapshot.h"
#include "support/test_support.h"

namespace frontel::tsdf {
namespace {

constexpr size_t kPlyRecordBytes = 7 * sizeof(float);  // x y z nx ny nz radius

int RunTsdf(const std::string& args) {
  const std::string command = frontel::test::BinaryDir() + "/bin/frontel-tsdf " + args + " 2>/dev/null";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Vertex count from the header, and the bytes after it.
std::pair<size_t, size_t> ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  size_t vertices = 0;
  while (std::getline(in, line) && line != "end_header")
    if (line.rfind("element vertex ", 0) == 0) vertices = std::stoul(line.substr(15));
  const auto body_start = in.tellg();
  in.seekg(0, std::ios::end);
  return {vertices, static_cast<size_t>(in.tellg() - body_start)};
}

TEST(FuseCli, WritesSurfelsAndFrontelsAsPly) {
  const std::string out = std::filesystem::temp_directory_path() / "frontel_fuse_cli_test";
  std::filesystem::remove_all(out);
  ASSERT_EQ(RunTsdf("fuse " + frontel::test::DataDir() + "/livingroom1-clean-micro --out " + out +
                    " --frames 3 --resolution 128 --voxel-m 0.02 --truncation-m 0.06 --snapshot " + out +
                    "/map.fmap"),
            0);
  size_t counts[2] = {0, 0};
  int i = 0;
  for (const char* name : {"surfels.ply", "frontels.ply"}) {
    const auto [vertices, bytes] = ReadPly(out + "/" + name);
    EXPECT_GT(vertices, 1000u) << name;
    EXPECT_EQ(bytes, vertices * kPlyRecordBytes) << name;
    counts[i++] = vertices;
  }
  const map::MapStore snapshot = map::ReadSnapshot(out + "/map.fmap");
  const auto map_counts = snapshot.Counts();
  EXPECT_EQ(static_cast<size_t>(map_counts.surfels), counts[0]);
  EXPECT_EQ(static_cast<size_t>(map_counts.frontels), counts[1]);
  std::filesystem::remove_all(out);
}

TEST(FuseCli, BadUsageExitsTwo) {
  EXPECT_EQ(RunTsdf("fuse"), 2);
  EXPECT_EQ(RunTsdf("fuse /nonexistent --out /tmp/x --resolution 100"), 2);  // not a multiple of 8
  EXPECT_EQ(RunTsdf("fuse /nonexistent --out /tmp/x"), 1);                   // no dataset there
  // The service mode fails before it touches a bus.
  EXPECT_EQ(RunTsdf("bogus"), 2);
  EXPECT_EQ(RunTsdf("run --config /nonexistent/system.yaml"), 2);
  EXPECT_EQ(RunTsdf("run --bogus 1 --config /nonexistent/system.yaml"), 2);
}

}  // namespace
}  // namespace frontel::tsdf
