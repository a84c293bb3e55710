// `frontel-tsdf fuse DIR --out DIR` on a few living-room frames writes Σ/Φ as
// PLY files whose headers match their sizes and, with --snapshot, a map
// snapshot holding the same elements; so does `frontel-tsdf fuse RUN.lcmlog`
// on a log of posed frames, printing the map's digest line; bad usage exits 2.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "frontel/common/system_config.h"
#include "frontel/map_model/snapshot.h"
#include "log_writer.h"
#include "plane_frame.h"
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

// stdout of `frontel-tsdf ARGS` into `out`, and the exit status.
int RunTsdfOutput(const std::string& args, std::string* out) {
  const std::string file = testing::TempDir() + "/fuse_cli_test.stdout";
  const int status = RunTsdf(args + " >" + file);
  std::ifstream in(file);
  out->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return status;
}

TEST(FuseCli, FusesAnLcmLogLikeAFolder) {
  const std::string out = testing::TempDir() + "/frontel_fuse_cli_log_test";
  std::filesystem::remove_all(out);
  const ChannelNames ch;
  std::vector<Event> events;
  for (int i = 1; i <= 4; ++i) {
    const depth_frame_t frame = PlaneFrame(i, 0.01 * i);
    events.push_back(Encoded(frame.utime, ch.depth_frame, frame));
  }
  const std::string log = WriteLog("fuse_cli_test", events);
  const std::string small = " --config " + frontel::test::SourceDir() +
                            "/config/system.yaml --resolution 64 --voxel-m 0.01 --truncation-m 0.03";
  std::string printed;
  ASSERT_EQ(RunTsdfOutput("fuse " + log + " --out " + out + " --snapshot " + out + "/map.fmap" + small, &printed), 0);
  size_t counts[2] = {0, 0};
  int i = 0;
  for (const char* name : {"surfels.ply", "frontels.ply"}) {
    const auto [vertices, bytes] = ReadPly(out + "/" + name);
    EXPECT_GT(vertices, 500u) << name;
    EXPECT_EQ(bytes, vertices * kPlyRecordBytes) << name;
    counts[i++] = vertices;
  }
  const map::MapStore snapshot = map::ReadSnapshot(out + "/map.fmap");
  EXPECT_EQ(static_cast<size_t>(snapshot.Counts().surfels), counts[0]);
  EXPECT_EQ(static_cast<size_t>(snapshot.Counts().frontels), counts[1]);
  // The line a script reads: the numbers frontel-map's heartbeat would report.
  const std::string line = "map_version " + std::to_string(snapshot.version()) + " map_digest " +
                           std::to_string(map::DigestCounter(map::DigestHash(snapshot.blocks()))) + " surfels " +
                           std::to_string(counts[0]) + " frontels " + std::to_string(counts[1]) + " frames_fused 4";
  EXPECT_NE(printed.find(line), std::string::npos) << printed;
  // Wrong frames for this log, or a bad --source: usage errors, nothing written.
  EXPECT_EQ(RunTsdf("fuse " + log + " --out " + out + "/raw --source raw" + small), 2);
  EXPECT_EQ(RunTsdf("fuse " + log + " --out " + out + "/bad --source sideways" + small), 2);
  EXPECT_EQ(RunTsdf("fuse " + log + " --snapshot " + out + "/x.fmap" + small), 2);  // no --out
  EXPECT_FALSE(std::filesystem::exists(out + "/raw"));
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
  EXPECT_EQ(RunTsdf("run --max-pending-frames 0 --config /nonexistent/system.yaml"), 2);
  EXPECT_EQ(RunTsdf("run --max-pending-frames 65 --config " + frontel::test::SourceDir() + "/config/system.yaml"), 2);
}

}  // namespace
}  // namespace frontel::tsdf
