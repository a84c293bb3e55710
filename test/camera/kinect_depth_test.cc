// The Kinect v1 raw -> mm model (frontel/common/kinect_depth.h): known
// answers, an independent published fit, and the inverse frontel-sim
// record-fakenect encodes with.

#include <gtest/gtest.h>

#include <cmath>

#include "frontel/common/kinect_depth.h"

namespace frontel {
namespace {

// Stéphane Magnenat's fit of Kinect raw disparity to metres (OpenKinect
// wiki, "Imaging Information"): z = 0.1236 tan(raw / 2842.5 + 1.1863). An
// independent model; the two agree to about 1% over 0.6 - 3 m.
double MagnenatMillimetres(int raw) { return 1000.0 * 0.1236 * std::tan(raw / 2842.5 + 1.1863); }
constexpr double kFitAgreement = 0.015;  // fraction

TEST(KinectDepth, KnownAnswers) {
  const KinectDepthConstants k;
  // m = (802 / 4 - 200 - 0.375) 0.1042 = 0.013025 mm;
  // depth = 10 (m 120 / (7.5 - m) + 120) = 1202.0877 mm.
  EXPECT_NEAR(KinectRawToMillimetres(802, k), 1202.0877, 1e-3);
  // The zero plane itself (m = 0) lies between raw 801 and 802.
  EXPECT_LT(KinectRawToMillimetres(801, k), 1200.0);
  EXPECT_GT(KinectRawToMillimetres(802, k), 1200.0);
  EXPECT_EQ(KinectRawToMillimetres(kKinectRawNoValue, k), 0.0);
  EXPECT_EQ(KinectRawToMillimetres(4000, k), 0.0);
  // fx = ZPD / (2 ZPPS) = 120 / 0.2084 at 640 px.
  EXPECT_NEAR(k.FocalLengthPx(), 575.8157, 1e-4);
  EXPECT_NEAR(k.FocalLengthPx(320), 575.8157 / 2, 1e-4);
}

TEST(KinectDepth, AgreesWithAnIndependentFit) {
  const KinectDepthConstants k;
  int checked = 0;
  for (int raw = 0; raw < kKinectRawNoValue; ++raw) {
    const double mm = KinectRawToMillimetres(static_cast<uint16_t>(raw), k);
    if (mm < 600 || mm > 3000) continue;
    EXPECT_NEAR(mm, MagnenatMillimetres(raw), kFitAgreement * mm) << "raw " << raw;
    ++checked;
  }
  EXPECT_GT(checked, 300);
}

TEST(KinectDepth, IncreasesWithRawAndInvertsExactly) {
  const KinectDepthConstants k;
  double previous = 0;
  int valid = 0;
  for (int raw = 0; raw < kKinectRawNoValue; ++raw) {
    const double mm = KinectRawToMillimetres(static_cast<uint16_t>(raw), k);
    if (mm == 0) continue;
    EXPECT_GT(mm, previous) << "raw " << raw;
    previous = mm;
    EXPECT_EQ(KinectMillimetresToRaw(mm, k), raw);
    ++valid;
  }
  EXPECT_GT(valid, 600);
}

TEST(KinectDepth, RoundTripStaysWithinHalfAStep) {
  const KinectDepthConstants k;
  for (double mm = 500; mm <= 4000; mm += 0.7) {
    const uint16_t raw = KinectMillimetresToRaw(mm, k);
    ASSERT_NE(raw, kKinectRawNoValue) << mm;
    // Nearest by depth: within half the larger of the two neighbouring steps.
    const double here = KinectRawToMillimetres(raw, k);
    const double step =
        std::max(KinectRawToMillimetres(raw + 1, k) - here, here - KinectRawToMillimetres(raw - 1, k));
    EXPECT_LE(std::abs(here - mm), step / 2 + 1e-9) << mm;
  }
  // The step grows as z squared: about 2.9 mm at 1 m, 11.6 mm at 2 m.
  const uint16_t at_1m = KinectMillimetresToRaw(1000, k);
  EXPECT_NEAR(KinectRawToMillimetres(at_1m + 1, k) - KinectRawToMillimetres(at_1m, k), 2.9, 0.15);
  EXPECT_EQ(KinectMillimetresToRaw(0, k), kKinectRawNoValue);
  EXPECT_EQ(KinectMillimetresToRaw(-5, k), kKinectRawNoValue);
  EXPECT_EQ(KinectMillimetresToRaw(NAN, k), kKinectRawNoValue);
  EXPECT_EQ(KinectMillimetresToRaw(50000, k), kKinectRawNoValue);
}

TEST(KinectDepth, TableAppliesTheRange) {
  const KinectDepthConstants k;
  const KinectDepthTable table(k, 500, 4000);
  EXPECT_EQ(table.Millimetres(802), 1202);
  EXPECT_EQ(table.Millimetres(kKinectRawNoValue), 0);
  EXPECT_EQ(table.Millimetres(0xffff), 0);
  EXPECT_EQ(table.Millimetres(KinectMillimetresToRaw(450, k)), 0);   // nearer than 0.5 m
  EXPECT_EQ(table.Millimetres(KinectMillimetresToRaw(4500, k)), 0);  // beyond 4 m
  const uint16_t raw[3] = {802, 2047, 0x8000 | 802};
  uint16_t mm[3];
  table.Convert(raw, 3, mm);
  EXPECT_EQ(mm[0], 1202);
  EXPECT_EQ(mm[1], 0);
  EXPECT_EQ(mm[2], 0);
}

TEST(KinectDepth, BadConstantsAreNamed) {
  KinectDepthConstants k;
  k.reference_pixel_size = 0;
  try {
    k.Validate();
    FAIL() << "accepted a zero pixel size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reference_pixel_size"), std::string::npos) << e.what();
  }
  k = KinectDepthConstants{};
  k.const_shift = NAN;
  EXPECT_THROW(KinectDepthTable(k, 0, 10000), std::invalid_argument);
}

}  // namespace
}  // namespace frontel
