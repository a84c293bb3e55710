#include "frontel/common/kinect_depth.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace frontel {
namespace {

// libfreenect's registration constants (registration.c): raw = 4 * (shift
// in zero-plane pixels + S2D_CONST_OFFSET + const_shift), depth in units of
// a tenth of the result.
constexpr double kParameterCoefficient = 4.0;
constexpr double kShiftScale = 10.0;
constexpr double kConstOffset = 0.375;
constexpr double kMaxMillimetres = 10000.0;  // FREENECT_DEPTH_MM_MAX_VALUE

void Check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("Kinect depth constants: " + what);
}

}  // namespace

void KinectDepthConstants::Validate() const {
  Check(std::isfinite(reference_distance) && reference_distance > 0,
        "reference_distance must be finite and > 0");
  Check(std::isfinite(reference_pixel_size) && reference_pixel_size > 0,
        "reference_pixel_size must be finite and > 0");
  Check(std::isfinite(dcmos_emitter_dist) && dcmos_emitter_dist > 0,
        "dcmos_emitter_dist must be finite and > 0");
  Check(std::isfinite(const_shift) && const_shift >= 0 && const_shift < 512,
        "const_shift must be in [0, 512)");
}

double KinectDepthConstants::FocalLengthPx(int width) const {
  return reference_distance / (2.0 * reference_pixel_size) * (static_cast<double>(width) / kKinectWidth);
}

double KinectRawToMillimetres(uint16_t raw, const KinectDepthConstants& k) {
  if (raw >= kKinectRawNoValue) return 0.0;
  const double m = (raw / kParameterCoefficient - k.const_shift - kConstOffset) * k.reference_pixel_size;
  if (!(m < k.dcmos_emitter_dist)) return 0.0;
  const double mm =
      kShiftScale * (m * k.reference_distance / (k.dcmos_emitter_dist - m) + k.reference_distance);
  if (!(std::isfinite(mm) && mm > 0 && mm < kMaxMillimetres)) return 0.0;
  return mm;
}

uint16_t KinectMillimetresToRaw(double depth_mm, const KinectDepthConstants& k) {
  if (!(std::isfinite(depth_mm) && depth_mm > 0 && depth_mm < kMaxMillimetres)) return kKinectRawNoValue;
  const double d = depth_mm / kShiftScale;
  const double m = k.dcmos_emitter_dist * (d - k.reference_distance) / d;
  const double raw = kParameterCoefficient * (m / k.reference_pixel_size + kConstOffset + k.const_shift);
  if (!(raw >= -0.5 && raw < kKinectRawNoValue - 0.5)) return kKinectRawNoValue;
  const auto lo = static_cast<uint16_t>(std::max(0.0, std::floor(raw)));
  // The model is monotonic but not linear in raw: take the nearer of the two
  // neighbouring raw values by depth, not by raw.
  const uint16_t hi = static_cast<uint16_t>(std::min<int>(lo + 1, kKinectRawNoValue - 1));
  const double e_lo = std::abs(KinectRawToMillimetres(lo, k) - depth_mm);
  const double e_hi = std::abs(KinectRawToMillimetres(hi, k) - depth_mm);
  const uint16_t best = e_hi < e_lo ? hi : lo;
  return KinectRawToMillimetres(best, k) > 0 ? best : kKinectRawNoValue;
}

KinectDepthTable::KinectDepthTable(const KinectDepthConstants& constants, double min_mm, double max_mm) {
  constants.Validate();
  for (int raw = 0; raw < kKinectRawValues; ++raw) {
    const double mm = std::round(KinectRawToMillimetres(static_cast<uint16_t>(raw), constants));
    table_[raw] = mm > 0 && mm >= min_mm && mm <= max_mm ? static_cast<uint16_t>(mm) : 0;
  }
}

void KinectDepthTable::Convert(const uint16_t* raw, size_t n, uint16_t* mm) const {
  for (size_t i = 0; i < n; ++i) mm[i] = Millimetres(raw[i]);
}

}  // namespace frontel
