// `frontel-scorer image SNAPSHOT --eye --look-at --out` renders one view of a
// frontel-map snapshot: a square of frontels facing the camera gives its
// area as the gain and a PNG of the requested size; bad usage names the
// option and exits 2.

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "frontel/map_model/map_store.h"
#include "frontel/map_model/snapshot.h"
#include "support/test_support.h"

namespace frontel::scorer {
namespace {

struct CliRun {
  int status = -1;
  std::string output;  // stdout and stderr
};

CliRun RunScorer(const std::string& args) {
  const std::string command = frontel::test::BinaryDir() + "/bin/frontel-scorer " + args + " 2>&1";
  CliRun run;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return run;
  std::array<char, 512> buffer;
  while (fgets(buffer.data(), buffer.size(), pipe)) run.output += buffer.data();
  const int status = pclose(pipe);
  run.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

// Width and height from a PNG's IHDR chunk.
std::pair<int, int> PngSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char header[24] = {};
  in.read(reinterpret_cast<char*>(header), sizeof header);
  auto be32 = [&](int at) { return (header[at] << 24) | (header[at + 1] << 16) | (header[at + 2] << 8) | header[at + 3]; };
  return {be32(16), be32(20)};
}

class ImageCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / "frontel_scorer_image_cli_test";
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    // Frontels every 5 mm (radius 5 mm) on a 0.2 m square at x = 1 m,
    // facing -x; one surfel block far behind it.
    map::MapDelta delta;
    delta.source = "test";
    delta.delta_id = 1;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) {
        map::Element e;
        e.position_W = Eigen::Vector3f(1.0f, -0.0975f + 0.005f * i, 1.0f - 0.0975f + 0.005f * j);
        e.normal_W = Eigen::Vector3f(-1, 0, 0);
        e.radius_m = 0.005f;
        delta.frontels.push_back(e);
      }
    map::Element wall;
    wall.position_W = Eigen::Vector3f(3.0f, 0, 1.0f);
    wall.normal_W = Eigen::Vector3f(-1, 0, 0);
    wall.radius_m = 0.3f;
    delta.surfels.push_back(wall);
    map::MapStore store(0.25);
    store.Apply(delta);
    snapshot_ = dir_ + "/map.fmap";
    map::WriteSnapshot(store, snapshot_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string dir_, snapshot_;
};

TEST_F(ImageCli, RendersTheViewAndPrintsItsGain) {
  const std::string png = dir_ + "/view.png";
  const CliRun run = RunScorer("image " + snapshot_ + " --eye 0,0,1 --look-at 1,0,1 --width 200 --height 150 --out " + png);
  ASSERT_EQ(run.status, 0) << run.output;
  EXPECT_EQ(PngSize(png), std::make_pair(200, 150));
  const auto at = run.output.find("gain ");
  ASSERT_NE(at, std::string::npos) << run.output;
  const double gain = std::stod(run.output.substr(at + 5));
  // The square's 0.2 m plus the disks' rim of r on each side.
  EXPECT_GT(gain, 0.2 * 0.2);
  EXPECT_LT(gain, 0.21 * 0.21 * 1.02);
  // Looking away from it: nothing counted.
  const CliRun away = RunScorer("image " + snapshot_ + " --eye 0,0,1 --look-at -1,0,1 --out " + png);
  ASSERT_EQ(away.status, 0) << away.output;
  EXPECT_NE(away.output.find("gain 0.000000 m^2"), std::string::npos) << away.output;
}

TEST_F(ImageCli, BadUsageNamesTheOption) {
  const std::string png = dir_ + "/view.png";
  CliRun run = RunScorer("image " + snapshot_ + " --look-at 1,0,1 --out " + png);
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("--eye"), std::string::npos) << run.output;
  run = RunScorer("image " + snapshot_ + " --eye 0,0 --look-at 1,0,1 --out " + png);
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("--eye must be three finite numbers"), std::string::npos) << run.output;
  run = RunScorer("image " + snapshot_ + " --eye 0,0,1 --look-at 1,0,1 --out " + png + " --bogus 3");
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("bogus"), std::string::npos) << run.output;
  run = RunScorer("image " + dir_ + "/missing.fmap --eye 0,0,1 --look-at 1,0,1 --out " + png);
  EXPECT_EQ(run.status, 2);
  EXPECT_NE(run.output.find("missing.fmap"), std::string::npos) << run.output;
  EXPECT_FALSE(std::filesystem::exists(png)) << "no image from a failed run";
}

}  // namespace
}  // namespace frontel::scorer
