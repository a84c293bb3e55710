#include "frontel/scorer/view_image_png.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace frontel::scorer {

void WriteViewImagePng(const ViewImage& image, const std::string& path, double near_m, double far_m) {
  const size_t n = static_cast<size_t>(image.width) * static_cast<size_t>(image.height);
  if (image.width <= 0 || image.height <= 0 || image.o.size() != n) {
    throw std::invalid_argument("WriteViewImagePng: image " + std::to_string(image.width) + "x" +
                                std::to_string(image.height) + " with " + std::to_string(image.o.size()) +
                                " values");
  }
  if (near_m >= far_m) {
    near_m = std::numeric_limits<double>::infinity();
    far_m = 0;
    for (float o : image.o) {
      if (o == 0) continue;
      near_m = std::min(near_m, static_cast<double>(std::abs(o)));
      far_m = std::max(far_m, static_cast<double>(std::abs(o)));
    }
    if (!(far_m > near_m)) far_m = near_m + 1;  // empty or flat image
  }
  cv::Mat bgr(image.height, image.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int j = 0; j < image.height; ++j) {
    for (int i = 0; i < image.width; ++i) {
      const float o = image.o[static_cast<size_t>(j) * image.width + i];
      if (o == 0) continue;
      // s = 1 near, 0 far.
      const double s = 1 - std::clamp((std::abs(o) - near_m) / (far_m - near_m), 0.0, 1.0);
      const auto c = [](double x) { return static_cast<uchar>(std::lround(255 * std::clamp(x, 0.0, 1.0))); };
      cv::Vec3b& px = bgr.at<cv::Vec3b>(j, i);
      if (o > 0) {
        px = cv::Vec3b(c(0.45 + 0.55 * s), c(0.15 + 0.75 * s), c(0.1 * s));  // surfel: dark to light blue
      } else {
        px = cv::Vec3b(c(0.1 * s), c(0.1 + 0.85 * s), c(0.55 + 0.45 * s));  // frontel: dark red to yellow
      }
    }
  }
  if (!cv::imwrite(path, bgr)) throw std::runtime_error("WriteViewImagePng: cannot write " + path);
}

}  // namespace frontel::scorer
