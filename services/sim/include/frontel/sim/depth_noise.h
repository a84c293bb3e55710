#pragma once
// Kinect-like depth noise for the simulated camera, applied to a rendered
// depth image (CV_32FC1, metres, 0 = no return). In this order:
//   1. missing returns where the surface is seen at a grazing angle (angle
//      between the surface normal, from the image's local gradient, and the
//      ray > grazing_max_deg) and at depth edges (a 4-neighbour differs by
//      more than edge_jump_fraction of the nearer depth; both sides drop);
//   2. axial Gaussian noise, sigma(z) = a + b (z - c)² (Nguyen, Izadi, Lovell
//      2012: a = 0.0012 m, b = 0.0019 1/m, c = 0.4 m);
//   3. disparity quantisation: d = f b / z in pixels, rounded to 1/subpixel
//      px (Kinect v1: f = 580 px, b = 0.075 m, 1/8 px), so the depth step is
//      z² / (f b subpixel) (2.9 mm at 1 m, 26 mm at 3 m);
//   4. range clip to the camera's [min_range_m, max_range_m] (0 outside;
//      PinholeCamera's default 0.5-4 m is the Kinect's).
// Seeded: the same seed and the same sequence of images give the same output.

#include <cstdint>
#include <opencv2/core.hpp>

#include "frontel/common/camera.h"
#include "frontel/common/config.h"
#include "frontel/sim/gaussian.h"

namespace frontel::sim {

struct DepthNoiseParams {
  bool enabled = true;  ///< false: Apply returns the input unchanged
  int seed = 1;
  double axial_a_m = 0.0012;  ///< sigma(z) = a + b (z - c)²
  double axial_b_per_m = 0.0019;
  double axial_c_m = 0.4;
  bool quantize = true;
  double focal_px = 580.0;           ///< IR camera focal length of the disparity model
  double baseline_m = 0.075;         ///< projector-camera baseline
  int subpixel = 8;                  ///< disparity steps per pixel
  double grazing_max_deg = 80.0;     ///< larger normal-ray angles give no return
  double edge_jump_fraction = 0.02;  ///< neighbour jump (relative to depth) that marks an edge

  template <class V>
  void Visit(V& v) {
    v("enabled", enabled, "apply the noise model (false: perfect depth)");
    v("seed", seed, "random seed", config::NonNegative<int>());
    v("axial_a_m", axial_a_m, "axial sigma(z) = a + b (z - c)^2: a, m", config::NonNegative<double>());
    v("axial_b_per_m", axial_b_per_m, "axial sigma: b, 1/m", config::NonNegative<double>());
    v("axial_c_m", axial_c_m, "axial sigma: c, m", config::NonNegative<double>());
    v("quantize", quantize, "quantise disparity");
    v("focal_px", focal_px, "focal length of the disparity model, px", config::Positive<double>());
    v("baseline_m", baseline_m, "projector-camera baseline, m", config::Positive<double>());
    v("subpixel", subpixel, "disparity steps per pixel", config::InRange<int>(1, 1024));
    v("grazing_max_deg", grazing_max_deg, "largest normal-ray angle with a return, degrees",
      config::InRange<double>(0.0, 90.0));
    v("edge_jump_fraction", edge_jump_fraction,
      "neighbour depth jump marking an edge, fraction of depth (0: off)", config::NonNegative<double>());
  }
};

class DepthNoise {
 public:
  explicit DepthNoise(const DepthNoiseParams& params);

  /// The noisy image (new CV_32FC1); `camera` gives the rays for the
  /// grazing-angle test and the range. Throws std::invalid_argument for a wrong type/size.
  cv::Mat Apply(const cv::Mat& depth_m, const PinholeCamera& camera);
  /// The same with the missing-return mask given (MissingMask of this
  /// depth_m, which depends on the true image alone: a caller that reuses an
  /// image reuses its mask). The noise is drawn as Apply draws it.
  cv::Mat ApplyWithMask(const cv::Mat& depth_m, const cv::Mat& missing, const PinholeCamera& camera);

  /// CV_8UC1, 255 where step 1 removes the return.
  cv::Mat MissingMask(const cv::Mat& depth_m, const PinholeCamera& camera) const;

  double AxialSigma(double z_m) const;
  /// Depth step of one disparity level at z: z² / (f b subpixel).
  double QuantizationStep(double z_m) const;
  /// z moved to the nearest disparity level.
  double Quantize(double z_m) const;

  const DepthNoiseParams& params() const { return params_; }

 private:
  DepthNoiseParams params_;
  GaussianSource random_;
};

/// CV_32FC1 metres -> CV_16UC1 millimetres (rounded; 0 stays 0, so does
/// anything beyond 65.535 m or not finite).
cv::Mat DepthToMillimetres(const cv::Mat& depth_m);

}  // namespace frontel::sim
