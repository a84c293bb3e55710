// Depth image codec and validation, on a real frame of the ICL-NUIM living room.

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/depth_png.h"
#include "support/test_support.h"

namespace frontel {
namespace {

std::string FramePath(int i) {
  char name[32];
  std::snprintf(name, sizeof(name), "/%05d.png", i);
  return test::DataDir() + "/livingroom1-clean-micro/depth" + name;
}

PinholeCamera Icl() {  // camera_intrinsics.json of the dataset
  PinholeCamera c;
  c.fx = c.fy = 525.0;
  c.cx = 319.5;
  c.cy = 239.5;
  return c;
}

std::string Problem(const depth_image_t& image) {
  try {
    ValidateDepthImage(image);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

TEST(DepthImage, DatasetFrameRoundTripsExactly) {
  const cv::Mat depth = ReadDepthPng(FramePath(10));
  ASSERT_EQ(depth.cols, 640);
  ASSERT_EQ(depth.rows, 480);
  ASSERT_GT(cv::countNonZero(depth), 1000);
  for (int8_t encoding : {depth_image_t::ENCODING_RAW_U16, depth_image_t::ENCODING_PNG16}) {
    const depth_image_t msg = EncodeDepth(depth, Icl(), encoding);
    const cv::Mat back = DecodeDepth(msg);
    EXPECT_EQ(cv::norm(back, depth, cv::NORM_INF), 0) << "encoding " << int(encoding);
    if (encoding == depth_image_t::ENCODING_PNG16) {
      EXPECT_LT(msg.data_size, 640 * 480 * 2) << "PNG should compress a depth frame";
    }
  }
}

TEST(DepthImage, ValidationSaysWhatIsWrong) {
  const depth_image_t good =
      EncodeDepth(cv::Mat(480, 640, CV_16UC1, cv::Scalar(1000)), Icl(), depth_image_t::ENCODING_RAW_U16);
  EXPECT_EQ(Problem(good), "");

  depth_image_t bad = good;
  bad.data.pop_back();
  bad.data_size -= 1;
  EXPECT_NE(Problem(bad).find("needs 614400 bytes"), std::string::npos) << Problem(bad);

  bad = good;
  bad.data_size += 1;
  EXPECT_NE(Problem(bad).find("data_size disagrees"), std::string::npos);

  bad = good;
  bad.encoding = 9;
  EXPECT_NE(Problem(bad).find("unknown encoding 9"), std::string::npos);

  bad = good;
  bad.depth_unit_m = std::nanf("");
  EXPECT_NE(Problem(bad).find("depth_unit_m"), std::string::npos);

  bad = good;
  bad.intrinsics.fx = 0;
  EXPECT_NE(Problem(bad).find("fx"), std::string::npos);

  bad = good;
  bad.intrinsics.width = 1 << 20;
  EXPECT_NE(Problem(bad).find("size"), std::string::npos);
}

TEST(DepthImage, BadPngIsRejected) {
  const cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(1500));
  depth_image_t msg = EncodeDepth(depth, Icl(), depth_image_t::ENCODING_PNG16);
  depth_image_t truncated = msg;
  truncated.data.resize(msg.data.size() / 2);
  truncated.data_size = static_cast<int32_t>(truncated.data.size());
  EXPECT_THROW(DecodeDepth(truncated), std::invalid_argument);

  depth_image_t wrong_size = msg;
  wrong_size.intrinsics.width = 320;
  EXPECT_THROW(DecodeDepth(wrong_size), std::invalid_argument);

  depth_image_t eight_bit = msg;
  cv::imencode(".png", cv::Mat(480, 640, CV_8UC1, cv::Scalar(7)), eight_bit.data);
  eight_bit.data_size = static_cast<int32_t>(eight_bit.data.size());
  try {
    DecodeDepth(eight_bit);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("16-bit"), std::string::npos);
  }
}

std::string DecodeProblem(const depth_image_t& image) {
  try {
    DecodeDepth(image);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// A decompression bomb: a PNG whose header claims 60000 x 60000 (7.2 GB of
// uint16 once inflated) in a message whose intrinsics say 640 x 480. The
// header is read and refused before the decoder runs.
TEST(DepthImage, PngHeaderIsCheckedBeforeDecoding) {
  const cv::Mat depth(480, 640, CV_16UC1, cv::Scalar(1500));
  const depth_image_t msg = EncodeDepth(depth, Icl(), depth_image_t::ENCODING_PNG16);
  depth_image_t bomb = msg;
  for (int at : {16, 20}) {  // IHDR width and height, big-endian
    bomb.data[at] = 0x00;
    bomb.data[at + 1] = 0x00;
    bomb.data[at + 2] = 0xea;  // 60000 = 0xea60
    bomb.data[at + 3] = 0x60;
  }
  EXPECT_EQ(DecodeProblem(bomb), "depth image: PNG header says 60000x60000 but intrinsics say 640x480");

  // A well-formed PNG of another size is refused from its header too.
  depth_image_t larger = msg;
  cv::imencode(".png", cv::Mat(960, 1280, CV_16UC1, cv::Scalar(9)), larger.data);
  larger.data_size = static_cast<int32_t>(larger.data.size());
  EXPECT_EQ(DecodeProblem(larger), "depth image: PNG header says 1280x960 but intrinsics say 640x480");

  depth_image_t not_png = msg;
  not_png.data[1] = 'X';
  EXPECT_EQ(DecodeProblem(not_png), "depth image: PNG data does not start with the PNG signature");
  depth_image_t short_png = msg;
  short_png.data.resize(20);
  short_png.data_size = 20;
  EXPECT_EQ(DecodeProblem(short_png), "depth image: PNG data of 20 bytes is shorter than its header (29)");
  EXPECT_EQ(DecodeProblem(msg), "");
}

TEST(DepthImage, PixelCountIsCapped) {
  depth_image_t image = EncodeDepth(cv::Mat(480, 640, CV_16UC1, cv::Scalar(1)), Icl(), depth_image_t::ENCODING_PNG16);
  image.intrinsics.width = 5000;  // each side under 16384, 25 M pixels
  image.intrinsics.height = 5000;
  image.intrinsics.cx = 2499.5;
  image.intrinsics.cy = 2499.5;
  EXPECT_EQ(Problem(image), "depth image: size 5000x5000 is over 16777216 pixels");
}

TEST(DepthFrame, PoseAndSourceAreChecked) {
  depth_frame_t frame{};
  frame.image =
      EncodeDepth(cv::Mat(480, 640, CV_16UC1, cv::Scalar(1)), Icl(), depth_image_t::ENCODING_RAW_U16);
  frame.X_WC.orientation[0] = 1;
  frame.pose_source = depth_frame_t::POSE_SOURCE_DATASET;
  EXPECT_NO_THROW(ValidateDepthFrame(frame));
  frame.X_WC.position[2] = INFINITY;
  EXPECT_THROW(ValidateDepthFrame(frame), std::invalid_argument);
  frame.X_WC.position[2] = 0;
  frame.pose_source = depth_frame_t::POSE_SOURCE_INVALID;
  EXPECT_THROW(ValidateDepthFrame(frame), std::invalid_argument);
}

TEST(DepthImage, MissingFileIsAClearError) {
  try {
    ReadDepthPng("/nonexistent/depth.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/depth.png"), std::string::npos);
  }
}

}  // namespace
}  // namespace frontel
