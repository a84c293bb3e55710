#include "frontel/bus/depth_image.h"

#include <cmath>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "frontel/bus/lcm_conversions.h"

namespace frontel {
namespace {

// Sane upper bounds on image size: reject hostile dimensions before any
// allocation (a 16384 x 16384 uint16 image alone would be 512 MiB).
constexpr int kMaxImageSide = 16384;
constexpr int64_t kMaxImagePixels = int64_t{4096} * 4096;  // 32 MiB of uint16

[[noreturn]] void Fail(const std::string& what) { throw std::invalid_argument("depth image: " + what); }

uint32_t BigEndian32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

// The PNG facts that bound its decoding, read from the header before the
// decoder runs: the 8-byte signature, then the IHDR chunk (length 13, type
// "IHDR", width and height big-endian, bit depth, colour type). A PNG whose
// header disagrees with the intrinsics is refused here, so a small message
// cannot make the decoder inflate a huge image.
void CheckPngHeader(const std::vector<uint8_t>& data, int width, int height) {
  static constexpr uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  constexpr size_t kHeaderBytes = 8 + 4 + 4 + 13;  // signature, IHDR length and type, IHDR data
  if (data.size() < kHeaderBytes) {
    Fail("PNG data of " + std::to_string(data.size()) + " bytes is shorter than its header (" +
         std::to_string(kHeaderBytes) + ")");
  }
  if (std::memcmp(data.data(), kSignature, 8) != 0) Fail("PNG data does not start with the PNG signature");
  if (BigEndian32(data.data() + 8) != 13 || std::memcmp(data.data() + 12, "IHDR", 4) != 0) {
    Fail("PNG does not start with a 13-byte IHDR chunk");
  }
  const uint32_t png_width = BigEndian32(data.data() + 16), png_height = BigEndian32(data.data() + 20);
  const int bit_depth = data[24], colour_type = data[25];
  if (png_width != static_cast<uint32_t>(width) || png_height != static_cast<uint32_t>(height)) {
    Fail("PNG header says " + std::to_string(png_width) + "x" + std::to_string(png_height) +
         " but intrinsics say " + std::to_string(width) + "x" + std::to_string(height));
  }
  if (bit_depth != 16 || colour_type != 0) {
    Fail("PNG header says bit depth " + std::to_string(bit_depth) + ", colour type " + std::to_string(colour_type) +
         "; a depth image is 16-bit greyscale (16, 0)");
  }
}

}  // namespace

void ValidateDepthImage(const depth_image_t& image) {
  const auto& k = image.intrinsics;
  if (k.width <= 0 || k.height <= 0 || k.width > kMaxImageSide || k.height > kMaxImageSide) {
    Fail("size " + std::to_string(k.width) + "x" + std::to_string(k.height) + " is not in 1.." +
         std::to_string(kMaxImageSide));
  }
  if (int64_t{k.width} * k.height > kMaxImagePixels) {
    Fail("size " + std::to_string(k.width) + "x" + std::to_string(k.height) + " is over " +
         std::to_string(kMaxImagePixels) + " pixels");
  }
  try {
    CameraFromLcm(k);
  } catch (const std::invalid_argument& e) {
    Fail(e.what());
  }
  if (!(std::isfinite(image.depth_unit_m) && image.depth_unit_m > 0)) {
    Fail("depth_unit_m = " + std::to_string(image.depth_unit_m) + " must be finite and > 0");
  }
  if (image.data_size != static_cast<int32_t>(image.data.size())) Fail("data_size disagrees with the data");
  switch (image.encoding) {
    case depth_image_t::ENCODING_RAW_U16: {
      const int64_t expected = int64_t{k.width} * k.height * 2;
      if (image.data_size != expected) {
        Fail("raw uint16 image of " + std::to_string(k.width) + "x" + std::to_string(k.height) + " needs " +
             std::to_string(expected) + " bytes, got " + std::to_string(image.data_size));
      }
      break;
    }
    case depth_image_t::ENCODING_PNG16:
      if (image.data_size < 8) Fail("PNG data of " + std::to_string(image.data_size) + " bytes is truncated");
      break;
    default:
      Fail("unknown encoding " + std::to_string(image.encoding));
  }
}

void ValidateDepthFrame(const depth_frame_t& frame) {
  try {
    PoseFromLcm(frame.X_WC);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("depth frame X_WC: ") + e.what());
  }
  if (frame.pose_source != depth_frame_t::POSE_SOURCE_ARM_FK &&
      frame.pose_source != depth_frame_t::POSE_SOURCE_DATASET &&
      frame.pose_source != depth_frame_t::POSE_SOURCE_GROUND_TRUTH) {
    throw std::invalid_argument("depth frame: unknown pose_source " + std::to_string(frame.pose_source));
  }
  ValidateDepthImage(frame.image);
}

cv::Mat DecodeDepth(const depth_image_t& image) {
  ValidateDepthImage(image);
  const int w = image.intrinsics.width, h = image.intrinsics.height;
  if (image.encoding == depth_image_t::ENCODING_RAW_U16) {
    cv::Mat depth(h, w, CV_16UC1);
    // Little-endian on the wire; every platform we build for is little-endian.
    std::memcpy(depth.data, image.data.data(), image.data.size());
    return depth;
  }
  CheckPngHeader(image.data, w, h);
  cv::Mat decoded;
  try {
    decoded = cv::imdecode(cv::Mat(1, image.data_size, CV_8UC1, const_cast<uint8_t*>(image.data.data())),
                           cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    Fail(std::string("PNG does not decode: ") + e.what());
  }
  if (decoded.empty()) Fail("PNG data does not decode");
  if (decoded.type() != CV_16UC1) Fail("PNG is not 16-bit single-channel");
  if (decoded.cols != w || decoded.rows != h) {
    Fail("PNG is " + std::to_string(decoded.cols) + "x" + std::to_string(decoded.rows) +
         " but intrinsics say " + std::to_string(w) + "x" + std::to_string(h));
  }
  return decoded;
}

depth_image_t EncodeDepth(const cv::Mat& depth_u16, const PinholeCamera& camera, int8_t encoding,
                          float depth_unit_m) {
  if (depth_u16.type() != CV_16UC1) throw std::invalid_argument("EncodeDepth needs a CV_16UC1 image");
  if (depth_u16.cols != camera.width || depth_u16.rows != camera.height) {
    throw std::invalid_argument("EncodeDepth: image size differs from the camera's");
  }
  depth_image_t image{};
  image.intrinsics = CameraToLcm(camera);
  image.depth_unit_m = depth_unit_m;
  image.encoding = encoding;
  if (encoding == depth_image_t::ENCODING_RAW_U16) {
    const cv::Mat continuous = depth_u16.isContinuous() ? depth_u16 : depth_u16.clone();
    image.data.assign(continuous.data, continuous.data + continuous.total() * continuous.elemSize());
  } else if (encoding == depth_image_t::ENCODING_PNG16) {
    // Level 1: most of the size gain of PNG at a fraction of the time of the default.
    if (!cv::imencode(".png", depth_u16, image.data, {cv::IMWRITE_PNG_COMPRESSION, 1})) {
      throw std::runtime_error("PNG encoding failed");
    }
  } else {
    throw std::invalid_argument("EncodeDepth: unknown encoding " + std::to_string(encoding));
  }
  image.data_size = static_cast<int32_t>(image.data.size());
  return image;
}

}  // namespace frontel
