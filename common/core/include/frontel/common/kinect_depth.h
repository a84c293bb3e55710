#pragma once
// The Kinect v1 (PrimeSense PS1080) depth encoding: the 11-bit disparity
// ("shift") each pixel of libfreenect's FREENECT_DEPTH_11BIT mode carries, and
// its conversion to millimetres with the device's zero-plane constants. The
// model is libfreenect's (registration.c, the numbers behind its
// FREENECT_DEPTH_MM mode): with m = (raw / 4 - const_shift - 0.375) *
// reference_pixel_size,
//   depth_mm = 10 * (m * reference_distance / (dcmos_emitter_dist - m) + reference_distance).
// frontel-camera converts device frames with it; frontel-sim record-fakenect
// encodes rendered depth with its inverse, so both sides share one model.

#include <array>
#include <cstddef>
#include <cstdint>

#include "frontel/common/config.h"

namespace frontel {

/// The raw value of "no return" (FREENECT_DEPTH_RAW_NO_VALUE).
constexpr uint16_t kKinectRawNoValue = 2047;
/// Raw values 0 .. 2047 (11 bits).
constexpr int kKinectRawValues = 2048;
/// Kinect v1 depth images are 640 x 480 (FREENECT_RESOLUTION_MEDIUM).
constexpr int kKinectWidth = 640;
constexpr int kKinectHeight = 480;

/// The device constants of the conversion, as the Kinect's firmware reports
/// them (freenect_copy_registration: zero_plane_info and const_shift). The
/// defaults are the typical values of a Kinect v1; a real device's own are
/// read from it when the library offers them.
struct KinectDepthConstants {
  double reference_distance = 120.0;     ///< zero-plane distance (ZPD) as the firmware reports it
  double reference_pixel_size = 0.1042;  ///< zero-plane pixel size (ZPPS), mm
  double dcmos_emitter_dist = 7.5;       ///< IR camera to IR emitter, cm
  double const_shift = 200.0;            ///< the firmware's constant disparity shift

  template <class V>
  void Visit(V& v) {
    v("reference_distance", reference_distance,
      "zero-plane distance (ZPD) the firmware reports (typical 120)", config::Positive<double>());
    v("reference_pixel_size", reference_pixel_size, "zero-plane pixel size (ZPPS), mm (typical 0.1042)",
      config::Positive<double>());
    v("dcmos_emitter_dist", dcmos_emitter_dist, "IR camera to emitter, cm (typical 7.5)",
      config::Positive<double>());
    v("const_shift", const_shift, "constant disparity shift (typical 200)",
      config::InRange<double>(0.0, 511.0));
  }

  /// Throws std::invalid_argument naming the first bad constant.
  void Validate() const;
  /// The IR camera's focal length in pixels of an image `width` wide
  /// (reference_distance / (2 reference_pixel_size) at 640: the zero plane's
  /// pixels are those of the 1280-wide sensor, binned by two).
  double FocalLengthPx(int width = kKinectWidth) const;
};

/// Depth in millimetres (not rounded) of one raw value: 0 for
/// kKinectRawNoValue, values above it, and raw values the model maps to no
/// positive depth under FREENECT_DEPTH_MM_MAX_VALUE (10 m).
double KinectRawToMillimetres(uint16_t raw, const KinectDepthConstants& k);

/// The raw value whose depth is nearest to depth_mm (the inverse, rounded to
/// the nearest raw step), or kKinectRawNoValue for depth_mm <= 0, non-finite,
/// or a depth the 11 bits cannot hold.
uint16_t KinectMillimetresToRaw(double depth_mm, const KinectDepthConstants& k);

/// The conversion as a table of the 2048 raw values, each rounded to whole
/// millimetres; depths outside [min_mm, max_mm] become 0 (no return).
class KinectDepthTable {
 public:
  KinectDepthTable(const KinectDepthConstants& constants, double min_mm, double max_mm);

  uint16_t Millimetres(uint16_t raw) const { return raw < kKinectRawValues ? table_[raw] : 0; }
  /// mm[i] = Millimetres(raw[i]) for n pixels (bits above the 11th make a pixel 0).
  void Convert(const uint16_t* raw, size_t n, uint16_t* mm) const;

 private:
  std::array<uint16_t, kKinectRawValues> table_{};
};

}  // namespace frontel
