#pragma once
// Surfel/frontel elements and their byte layouts (map_block_t LAYOUT_* on the
// bus, the same values: frontel/bus/map_codec.h checks them).
//
// LAYOUT_FLOAT32 is the paper's 28 bytes: position, normal, radius as float32.
// LAYOUT_COMPACT16 keeps position and radius exact and quantises the normal
// (octahedral, two int16): 16 bytes per element, the block's one radius in
// sign bits (compact16_fold.h) or, in small blocks, 4 bytes ahead. Normal
// error under kCompact16MaxNormalErrorRad; mixed radii stay float32.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace frontel::map {

/// One surfel or frontel, in the world frame.
struct Element {
  Eigen::Vector3f position_W = Eigen::Vector3f::Zero();  ///< disk centre, m
  Eigen::Vector3f normal_W = Eigen::Vector3f::UnitZ();   ///< unit normal
  float radius_m = 0.0f;                                 ///< disk radius, m

  bool operator==(const Element&) const = default;
};

/// The layouts (map_block_t::LAYOUT_FLOAT32 and LAYOUT_COMPACT16).
inline constexpr int8_t kLayoutFloat32 = 1;
inline constexpr int8_t kLayoutCompact16 = 2;

inline constexpr size_t kFloat32ElementBytes = 28;
inline constexpr size_t kCompact16ElementBytes = 16;
inline constexpr size_t kCompact16HeaderBytes = 4;  ///< the shared radius (headed form)
/// Largest angle between a normal and its LAYOUT_COMPACT16 round trip, rad.
inline constexpr double kCompact16MaxNormalErrorRad = 2e-4;  // measured worst 1.3e-4 (test)

/// Bounds a valid element keeps (anything else is hostile or corrupt input).
inline constexpr float kMaxAbsCoordinateM = 1.0e4f;
inline constexpr float kMaxRadiusM = 10.0f;
inline constexpr float kNormalNormTolerance = 0.01f;

/// "" if the element is usable, else why not (NaN, not unit, ...).
std::string ValidateElement(const Element& element);

/// Appends the elements in LAYOUT_FLOAT32.
void AppendFloat32(std::span<const Element> elements, std::vector<uint8_t>& out);

/// True when every element has the same radius (LAYOUT_COMPACT16 applies).
bool SharesOneRadius(std::span<const Element> first, std::span<const Element> second);

/// Appends the elements in LAYOUT_COMPACT16 (header included, nothing for
/// no elements); throws std::invalid_argument if the radii differ.
void AppendCompact16(std::span<const Element> first, std::span<const Element> second, std::vector<uint8_t>& out);

/// Bytes that `count` elements take in `layout`; throws std::invalid_argument
/// for an unknown layout.
size_t EncodedBytes(int8_t layout, size_t count);

/// Decodes `count` elements from data in `layout`. Throws
/// std::invalid_argument when the size does not match, the layout is unknown
/// or an element is invalid.
std::vector<Element> DecodeElements(int8_t layout, const uint8_t* data, size_t size, size_t count);

/// The octahedral int16 code of a normal and back (exposed for the tests).
void EncodeOctahedral(const Eigen::Vector3f& normal, int16_t* u, int16_t* v);
Eigen::Vector3f DecodeOctahedral(int16_t u, int16_t v);

/// A block's checksum, whatever layout carried it: FNV-1a 64 taken over
/// 64-bit little-endian words, first (surfels | frontels << 32), then per
/// element its 28 LAYOUT_FLOAT32 bytes zero-padded to 32, surfels first.
uint64_t ElementsChecksum(std::span<const Element> surfels, std::span<const Element> frontels);

}  // namespace frontel::map
