// The fakenect recording folder: what FakenectWriter writes reads back, and
// malformed folders and files are refused with the file named.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "frontel/common/fakenect_folder.h"
#include "frontel/common/kinect_depth.h"

namespace frontel {
namespace {

namespace fs = std::filesystem;

std::string FreshDir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("fakenect_folder_test_" + name);
  fs::remove_all(dir);
  return dir.string();
}

cv::Mat Pattern(int i) {
  cv::Mat raw(kKinectHeight, kKinectWidth, CV_16UC1);
  for (int v = 0; v < raw.rows; ++v)
    for (int u = 0; u < raw.cols; ++u)
      raw.at<uint16_t>(v, u) = static_cast<uint16_t>((u * 7 + v * 3 + i) % 2048);
  return raw;
}

TEST(FakenectFolder, WritesWhatFakenectReads) {
  const std::string dir = FreshDir("roundtrip");
  {
    FakenectWriter writer(dir);
    writer.AddDepth(1000.5, 4294967000u, Pattern(0));
    writer.AddDepth(1000.5 + 1.0 / 30, 1703u, Pattern(1));
    EXPECT_EQ(writer.frames(), 2);
  }
  const auto entries = ReadFakenectIndex(dir);
  ASSERT_EQ(entries.size(), 2u);
  // record.c's names: "%c-%f-%u.%s".
  EXPECT_EQ(entries[0].file, "d-1000.500000-4294967000.pgm");
  EXPECT_EQ(entries[1].file, "d-1000.533333-1703.pgm");
  EXPECT_EQ(entries[1].type, 'd');
  EXPECT_EQ(entries[1].timestamp, 1703u);
  EXPECT_NEAR(entries[1].host_time_s, 1000.533333, 1e-6);
  // The header line, then the pixels as they are in memory (little-endian).
  std::ifstream in(dir + "/" + entries[0].file, std::ios::binary);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "P5 640 480 65535");
  uint8_t first[4];
  in.read(reinterpret_cast<char*>(first), 4);
  const cv::Mat p0 = Pattern(0);
  EXPECT_EQ(first[0] | first[1] << 8, p0.at<uint16_t>(0, 0));
  EXPECT_EQ(first[2] | first[3] << 8, p0.at<uint16_t>(0, 1));
  EXPECT_EQ(fs::file_size(dir + "/" + entries[0].file), 17u + 640u * 480u * 2u);
  const cv::Mat back = ReadFakenectDepth(dir + "/" + entries[1].file);
  EXPECT_EQ(cv::countNonZero(back != Pattern(1)), 0);
}

TEST(FakenectFolder, RefusesToMixRecordingsAndBadFrames) {
  const std::string dir = FreshDir("mix");
  { FakenectWriter writer(dir); }
  EXPECT_THROW(FakenectWriter{dir}, std::runtime_error);
  FakenectWriter other(FreshDir("bad_frames"));
  EXPECT_THROW(other.AddDepth(0, 0, cv::Mat(480, 320, CV_16UC1)), std::invalid_argument);
  EXPECT_THROW(other.AddDepth(0, 0, cv::Mat(480, 640, CV_32FC1)), std::invalid_argument);
}

void ExpectError(const std::function<void()>& fn, const std::string& needle) {
  try {
    fn();
    FAIL() << "no error; expected one naming '" << needle << "'";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(FakenectFolder, MalformedInputIsNamed) {
  const std::string dir = FreshDir("malformed");
  fs::create_directories(dir);
  ExpectError([&] { ReadFakenectIndex(dir); }, "INDEX.txt");
  std::ofstream(dir + "/INDEX.txt") << "d-1.0-5.pgm\nnonsense\n";
  ExpectError([&] { ReadFakenectIndex(dir); }, "INDEX.txt:2");
  std::ofstream(dir + "/INDEX.txt") << "d-1.0-5.pgm\n../d-1.0-6.pgm\n";
  ExpectError([&] { ReadFakenectIndex(dir); }, "INDEX.txt:2");

  const std::string file = dir + "/d-1.0-5.pgm";
  std::ofstream(file) << "P5 320 240 65535\n";
  ExpectError([&] { ReadFakenectDepth(file); }, "header");
  {
    std::ofstream out(file, std::ios::binary);
    out << "P5 640 480 65535\n" << std::string(1000, '\0');
  }
  ExpectError([&] { ReadFakenectDepth(file); }, "bytes");
  {
    std::ofstream out(file, std::ios::binary);
    out << "P5 640 480 65535\n" << std::string(640 * 480 * 2, '\xff');
  }
  ExpectError([&] { ReadFakenectDepth(file); }, "11 bits");
}

}  // namespace
}  // namespace frontel
