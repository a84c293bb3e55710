// Kinect-like noise: per depth bin, the mean and standard deviation over a
// fronto-parallel plane match the configured model (Gaussian alone, then
// with disparity quantisation against the exact quantised distribution);
// grazing angles and depth edges lose their returns; seeded.

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "frontel/sim/depth_noise.h"

namespace frontel::sim {
namespace {

constexpr int kSeed = 42;
constexpr double kStdRelativeTolerance = 0.02;  // std of 307200 samples: ~0.13 % standard error
constexpr double kMeanSigmas = 5.0;             // mean within 5 standard errors
const double kDepthBins[] = {0.6, 1.0, 1.5, 2.0, 3.0, 3.8};

PinholeCamera Camera() { return PinholeCamera{}; }

cv::Mat Plane(double z) { return cv::Mat(Camera().height, Camera().width, CV_32FC1, cv::Scalar(z)); }

void Stats(const cv::Mat& depth, double& mean, double& stddev, int& valid) {
  double sum = 0, sum2 = 0;
  valid = 0;
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const double z = depth.at<float>(v, u);
      if (z <= 0) continue;
      sum += z;
      sum2 += z * z;
      ++valid;
    }
  }
  mean = sum / valid;
  stddev = std::sqrt(std::max(0.0, sum2 / valid - mean * mean));
}

double Phi(double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }

TEST(DepthNoiseTest, AxialNoiseMatchesTheModelPerDepthBin) {
  DepthNoiseParams params;
  params.seed = kSeed;
  params.quantize = false;
  DepthNoise noise(params);
  for (double z : kDepthBins) {
    double mean, stddev;
    int valid;
    Stats(noise.Apply(Plane(z), Camera()), mean, stddev, valid);
    const double sigma = 0.0012 + 0.0019 * (z - 0.4) * (z - 0.4);  // Nguyen et al. 2012
    EXPECT_DOUBLE_EQ(noise.AxialSigma(z), sigma);
    EXPECT_EQ(valid, Camera().width * Camera().height) << z;
    EXPECT_NEAR(mean, z, kMeanSigmas * sigma / std::sqrt(valid)) << z;
    EXPECT_NEAR(stddev, sigma, kStdRelativeTolerance * sigma) << z;
  }
}

TEST(DepthNoiseTest, QuantisedNoiseMatchesTheExactQuantisedDistribution) {
  DepthNoiseParams params;
  params.seed = kSeed;
  DepthNoise noise(params);
  const double fb = params.focal_px * params.baseline_m;
  EXPECT_NEAR(noise.QuantizationStep(1.0), 1.0 / (580 * 0.075 * 8), 1e-12);  // 2.9 mm at 1 m
  for (double z : kDepthBins) {
    const cv::Mat out = noise.Apply(Plane(z), Camera());
    // Every return lies on a disparity level.
    for (int i = 0; i < 1000; ++i) {
      const double q = out.at<float>(i % out.rows, (i * 7) % out.cols);
      const double level = fb * params.subpixel / q;
      ASSERT_NEAR(level, std::round(level), 1e-3) << z;
    }
    // Oracle: the distribution of the levels under the Gaussian, summed
    // exactly level by level.
    const double sigma = noise.AxialSigma(z);
    double m = 0, m2 = 0, p_total = 0;
    const int centre = static_cast<int>(std::round(fb * params.subpixel / z));
    for (int k = centre - 400; k <= centre + 400; ++k) {
      if (k <= 0) continue;
      const double z_k = fb * params.subpixel / k;
      const double z_lo = fb * params.subpixel / (k + 0.5), z_hi = fb * params.subpixel / (k - 0.5);
      const double p = Phi((z_hi - z) / sigma) - Phi((z_lo - z) / sigma);
      m += p * z_k;
      m2 += p * z_k * z_k;
      p_total += p;
    }
    ASSERT_NEAR(p_total, 1.0, 1e-9);
    const double expected_std = std::sqrt(m2 - m * m);
    double mean, stddev;
    int valid;
    Stats(out, mean, stddev, valid);
    EXPECT_NEAR(mean, m, kMeanSigmas * expected_std / std::sqrt(valid)) << z;
    EXPECT_NEAR(stddev, expected_std, kStdRelativeTolerance * expected_std) << z;
  }
}

TEST(DepthNoiseTest, SeededAndSwitchable) {
  DepthNoiseParams params;
  params.seed = kSeed;
  const cv::Mat a = DepthNoise(params).Apply(Plane(1.5), Camera());
  const cv::Mat b = DepthNoise(params).Apply(Plane(1.5), Camera());
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  params.seed = kSeed + 1;
  const cv::Mat c = DepthNoise(params).Apply(Plane(1.5), Camera());
  EXPECT_GT(cv::norm(a, c, cv::NORM_INF), 0.0);
  params.enabled = false;
  const cv::Mat off = DepthNoise(params).Apply(Plane(1.5), Camera());
  EXPECT_EQ(cv::norm(off, Plane(1.5), cv::NORM_INF), 0.0);
}

TEST(DepthNoiseTest, RangeClipRemovesReturnsOutside) {
  DepthNoiseParams params;
  params.seed = kSeed;
  params.quantize = false;
  DepthNoise noise(params);
  EXPECT_EQ(cv::countNonZero(noise.Apply(Plane(0.4), Camera())), 0);
  EXPECT_EQ(cv::countNonZero(noise.Apply(Plane(4.5), Camera())), 0);
}

// Depth of a plane through (0, 0, z0) whose normal leans from -z_C by
// `tilt` about y_C, ray-cast per pixel.
cv::Mat TiltedPlane(double z0, double tilt_rad, cv::Mat* incidence_deg) {
  const PinholeCamera c = Camera();
  const Eigen::Vector3d n(std::sin(tilt_rad), 0, -std::cos(tilt_rad));
  cv::Mat depth(c.height, c.width, CV_32FC1, cv::Scalar(0));
  *incidence_deg = cv::Mat(c.height, c.width, CV_64FC1, cv::Scalar(90));
  for (int v = 0; v < c.height; ++v) {
    for (int u = 0; u < c.width; ++u) {
      const Eigen::Vector3d ray = c.Unproject(u, v, 1.0);
      const double t = n.dot(Eigen::Vector3d(0, 0, z0)) / n.dot(ray);
      if (t <= 0) continue;
      depth.at<float>(v, u) = static_cast<float>(t);
      incidence_deg->at<double>(v, u) = std::acos(std::abs(n.dot(ray.normalized()))) * 180 / std::numbers::pi;
    }
  }
  return depth;
}

TEST(DepthNoiseTest, GrazingAnglesLoseTheirReturns) {
  DepthNoiseParams params;
  params.edge_jump_fraction = 0;  // the steep plane's pixel-to-pixel steps are not edges here
  const DepthNoise noise(params);
  constexpr double kAngleMarginDeg = 1.0;  // the image gradient estimates the normal
  for (double tilt_deg : {60.0, 75.0, 82.0}) {
    cv::Mat incidence;
    const cv::Mat depth = TiltedPlane(1.5, tilt_deg * std::numbers::pi / 180, &incidence);
    const cv::Mat missing = noise.MissingMask(depth, Camera());
    int checked = 0;
    for (int v = 1; v + 1 < depth.rows; ++v) {
      for (int u = 1; u + 1 < depth.cols; ++u) {
        if (depth.at<float>(v, u) <= 0) continue;
        const double angle = incidence.at<double>(v, u);
        if (angle > params.grazing_max_deg + kAngleMarginDeg) {
          ASSERT_EQ(missing.at<uint8_t>(v, u), 255) << tilt_deg << " " << u << "," << v << " " << angle;
          ++checked;
        } else if (angle < params.grazing_max_deg - kAngleMarginDeg) {
          ASSERT_EQ(missing.at<uint8_t>(v, u), 0) << tilt_deg << " " << u << "," << v << " " << angle;
          ++checked;
        }
      }
    }
    EXPECT_GT(checked, depth.rows * depth.cols / 2) << tilt_deg;
  }
}

TEST(DepthNoiseTest, DepthEdgesLoseBothSides) {
  cv::Mat depth = Plane(1.0);
  depth.colRange(320, 640).setTo(1.5);
  const DepthNoise noise(DepthNoiseParams{});
  const cv::Mat missing = noise.MissingMask(depth, Camera());
  for (int v = 0; v < depth.rows; ++v) {
    for (int u = 0; u < depth.cols; ++u) {
      const bool at_edge = u == 319 || u == 320;
      ASSERT_EQ(missing.at<uint8_t>(v, u), at_edge ? 255 : 0) << u << "," << v;
    }
  }
}

// What SimDepthCamera does with the arm at rest: one mask, fresh noise per frame.
TEST(DepthNoiseTest, AGivenMaskDrawsTheSameNoiseAsApply) {
  cv::Mat depth = Plane(1.2);
  depth.colRange(300, 640).setTo(1.9);  // an edge, so the mask is not empty
  DepthNoiseParams params;
  params.seed = kSeed;
  DepthNoise applied(params), masked(params);
  const cv::Mat missing = masked.MissingMask(depth, Camera());
  ASSERT_GT(cv::countNonZero(missing), 0);
  for (int frame = 0; frame < 3; ++frame) {
    const cv::Mat a = applied.Apply(depth, Camera());
    const cv::Mat b = masked.ApplyWithMask(depth, missing, Camera());
    EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0) << "frame " << frame;
  }
  EXPECT_THROW(masked.ApplyWithMask(depth, cv::Mat(10, 10, CV_8UC1), Camera()), std::invalid_argument);
}

TEST(DepthNoiseTest, MillimetreConversion) {
  cv::Mat depth(1, 4, CV_32FC1);
  depth.at<float>(0, 0) = 0.0f;
  depth.at<float>(0, 1) = 1.2344f;
  depth.at<float>(0, 2) = 70.0f;
  depth.at<float>(0, 3) = std::nanf("");
  const cv::Mat mm = DepthToMillimetres(depth);
  ASSERT_EQ(mm.type(), CV_16UC1);
  EXPECT_EQ(mm.at<uint16_t>(0, 0), 0);
  EXPECT_EQ(mm.at<uint16_t>(0, 1), 1234);
  EXPECT_EQ(mm.at<uint16_t>(0, 2), 0);
  EXPECT_EQ(mm.at<uint16_t>(0, 3), 0);
}

}  // namespace
}  // namespace frontel::sim
