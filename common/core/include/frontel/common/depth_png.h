#pragma once
// Depth images on disk: 16-bit single-channel PNG (dataset frames, renders).

#include <opencv2/core.hpp>
#include <string>

namespace frontel {

/// Reads a 16-bit single-channel PNG (a dataset frame); throws
/// std::runtime_error if it is missing or of another format.
cv::Mat ReadDepthPng(const std::string& path);

}  // namespace frontel
