#include "frontel/common/depth_png.h"

#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace frontel {

cv::Mat ReadDepthPng(const std::string& path) {
  cv::Mat depth = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (depth.empty()) throw std::runtime_error("cannot read depth image " + path);
  if (depth.type() != CV_16UC1) throw std::runtime_error(path + " is not a 16-bit single-channel image");
  return depth;
}

}  // namespace frontel
