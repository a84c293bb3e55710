// The gain of one pixel that sees a frontel (paper eq. 15-17):
// min((z / F)^2, pi r^2), pixel_scale = 1 / (fx fy). The GLSL twin of
// frontel::PixelGain (common/core/include/frontel/common/gain.h), held to it
// by test/scorer/gain_glsl_test.cc.
float PixelGain(float z, float r, float pixel_scale) {
  return min(z * z * pixel_scale, 3.14159265358979 * r * r);
}
