#pragma once
// The gain of one pixel that sees a frontel (paper eq. 15-17): the area of
// the frontel's disk the pixel covers, gamma = A_v / max(A_p, 1) =
// min((z / F)^2, pi r^2). With fx != fy the pixel's footprint at depth z is
// z^2 / (fx fy): pixel_scale = 1 / (fx fy). One C++ definition for every
// scorer (the cpu splatter, the gl splatter's read-back, the tsdf's RCP ray
// casting); the GLSL one is in shaders/scorer_reduce.comp, and the gl tests
// hold the two to each other on rendered views.

#include <algorithm>
#include <cmath>

namespace frontel {

inline double PixelGain(double z, double r, double pixel_scale) {
  return std::min(z * z * pixel_scale, M_PI * r * r);
}

}  // namespace frontel
