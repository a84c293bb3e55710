#pragma once
// Depth images on the bus: encoding (raw uint16 or 16-bit PNG), decoding and
// validation of depth_image_t and depth_frame_t. A bad message throws
// std::invalid_argument that says what was wrong; nothing is guessed.

#include <opencv2/core.hpp>

#include "frontel/common/camera.h"
#include "frontel/depth_frame_t.hpp"
#include "frontel/depth_image_t.hpp"

namespace frontel {

/// Checks sizes (each side 1..16384, at most 4096 x 4096 pixels), encoding,
/// depth unit and intrinsics (not the pixels; a PNG is checked when decoded).
void ValidateDepthImage(const depth_image_t& image);

/// ValidateDepthImage plus a finite pose with a unit quaternion and a known pose source.
void ValidateDepthFrame(const depth_frame_t& frame);

/// The pixels as CV_16UC1 (height x width); validates first. A PNG's header
/// (IHDR: width, height, bit depth 16, greyscale) must match the intrinsics
/// before the decoder runs, so no PNG inflates to more than the declared size.
cv::Mat DecodeDepth(const depth_image_t& image);

/// Fills intrinsics, encoding, depth unit and data of a depth_image_t from a
/// CV_16UC1 image; the caller sets the stamps, camera id and sequence.
depth_image_t EncodeDepth(const cv::Mat& depth_u16, const PinholeCamera& camera, int8_t encoding,
                          float depth_unit_m = 0.001f);

}  // namespace frontel
