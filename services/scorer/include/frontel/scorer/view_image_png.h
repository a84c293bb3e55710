#pragma once
// o_ij (eq. 7) as a picture, like the paper's Fig. 10: surfels on one colour
// ramp (blue, light when near), frontels on another (red to yellow, light
// when near), nothing black.

#include <string>

#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// Writes `image` as an 8-bit RGB PNG. Depths are mapped over [near_m, far_m];
/// near_m >= far_m: over the image's own range of |o|. Throws
/// std::runtime_error when the file cannot be written, std::invalid_argument
/// for an image whose arrays disagree with its size.
void WriteViewImagePng(const ViewImage& image, const std::string& path, double near_m = 0, double far_m = 0);

}  // namespace frontel::scorer
