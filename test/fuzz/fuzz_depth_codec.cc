// The depth codec: DecodeDepth on a depth_image_t built from the input
// ([u8 encoding][u16 width][u16 height][f32 depth unit][the data]), with a
// pinhole camera of that size. Properties: a bad image is refused with
// std::invalid_argument; an accepted one is CV_16UC1 of the declared size,
// holds the raw bytes as they came, and survives a PNG round trip.

#include <stdexcept>

#include "frontel/bus/depth_image.h"
#include "frontel/bus/lcm_conversions.h"
#include "frontel/common/depth_png.h"
#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

PinholeCamera CameraOf(int width, int height) {
  PinholeCamera camera;
  camera.width = width;
  camera.height = height;
  camera.fx = camera.fy = width > 0 ? width : 1;
  camera.cx = (width - 1) / 2.0;
  camera.cy = (height - 1) / 2.0;
  return camera;
}

std::vector<uint8_t> Header(int8_t encoding, uint16_t width, uint16_t height, float unit) {
  std::vector<uint8_t> out;
  AppendPod(out, encoding);
  AppendPod(out, width);
  AppendPod(out, height);
  AppendPod(out, unit);
  return out;
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  std::vector<Seed> seeds;
  for (const auto& [w, h] : {std::pair{1, 1}, std::pair{8, 6}, std::pair{33, 7}}) {
    cv::Mat depth(h, w, CV_16UC1);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) depth.at<uint16_t>(v, u) = static_cast<uint16_t>((u * 977 + v * 131) % 65536);
    for (int8_t enc : {depth_image_t::ENCODING_RAW_U16, depth_image_t::ENCODING_PNG16}) {
      const depth_image_t image = EncodeDepth(depth, CameraOf(w, h), enc);
      seeds.push_back({"depth-" + std::to_string(w) + "x" + std::to_string(h) + "-" + std::to_string(enc),
                       Concat(Header(enc, static_cast<uint16_t>(w), static_cast<uint16_t>(h), 0.001f), image.data)});
    }
  }
  // A piece of a dataset frame (the tests' living room), kept small so the
  // fuzzer stays fast.
  try {
    const cv::Mat real =
        ReadDepthPng(SourcePath("test/data/livingroom1-clean-micro/depth/00000.png"))(cv::Rect(300, 200, 40, 30)).clone();
    const depth_image_t image = EncodeDepth(real, CameraOf(real.cols, real.rows), depth_image_t::ENCODING_PNG16);
    seeds.push_back({"livingroom-00000-crop",
                     Concat(Header(depth_image_t::ENCODING_PNG16, static_cast<uint16_t>(real.cols),
                                   static_cast<uint16_t>(real.rows), 0.001f),
                            image.data)});
  } catch (const std::exception&) {
    // the synthetic ones suffice where the data is not there
  }
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  Input in(data, size);
  const auto encoding = in.Get<int8_t>();
  const int width = in.Get<uint16_t>(), height = in.Get<uint16_t>();
  const float unit = in.Get<float>();
  depth_image_t image;
  image.camera_id = "fuzz";
  image.intrinsics = CameraToLcm(CameraOf(width, height));
  image.encoding = encoding;
  image.depth_unit_m = unit;
  image.data = in.Rest();
  image.data_size = static_cast<int32_t>(image.data.size());
  cv::Mat depth;
  try {
    depth = DecodeDepth(image);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  if (depth.type() != CV_16UC1 || depth.cols != width || depth.rows != height) {
    Fail("DecodeDepth accepted a " + std::to_string(width) + "x" + std::to_string(height) + " image and gave " +
         std::to_string(depth.cols) + "x" + std::to_string(depth.rows) + " of type " + std::to_string(depth.type()));
  }
  if (encoding == depth_image_t::ENCODING_RAW_U16) {
    for (int v = 0; v < height; ++v)
      for (int u = 0; u < width; ++u) {
        const size_t i = 2 * (static_cast<size_t>(v) * width + u);
        const uint16_t expected = static_cast<uint16_t>(image.data[i] | (image.data[i + 1] << 8));
        if (depth.at<uint16_t>(v, u) != expected) Fail("raw pixel (" + std::to_string(u) + ", " + std::to_string(v) + ") changed");
      }
  }
  const depth_image_t png = EncodeDepth(depth, CameraOf(width, height), depth_image_t::ENCODING_PNG16, unit);
  const cv::Mat again = DecodeDepth(png);
  if (cv::countNonZero(again != depth) != 0) Fail("a decoded image does not survive a PNG round trip");
  return 0;
}
