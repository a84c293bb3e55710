#pragma once
// The folded form of LAYOUT_COMPACT16 (element_codec.h): 16 bytes per
// element and nothing else.
//
// LAYOUT_COMPACT16 has two forms, told apart by the data's size:
//  - headed: the block's shared float32 radius (4 bytes), then 16 bytes per
//    element (float32 position, octahedral int16 x 2 normal);
//  - folded: 16 bytes per element, for blocks of at least
//    kCompact16FoldMinElements elements. Every coordinate in a block has the
//    block's sign (p < 0 exactly when floor(p / edge) < 0), so the sign bits
//    of the first 11 elements' coordinates carry the radius instead: bit
//    3 i + c of the radius's float32 bits is the sign bit of coordinate c of
//    element i (the 33rd slot keeps its own sign). A block is folded only when
//    every coordinate's sign bit is its block's (a -0.0 in a block of index
//    >= 0, or an element outside its block, keeps the headed form); decoding
//    sets the signs back from the block index, so both forms decode to the
//    same elements, exactly: position and radius exact, the normal as before.

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "frontel/map_model/element_codec.h"

namespace frontel::map {

inline constexpr size_t kCompact16FoldMinElements = 11;  // ceil(32 bits / 3 signs per element)

/// Per axis, whether a block's coordinates are negative (its index < 0).
using AxisSigns = std::array<bool, 3>;

/// True when the folded form applies to a block of signs `negative` holding
/// these elements (enough of them, one radius, every coordinate's sign bit the block's).
bool CanFoldCompact16(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second);

/// Appends the elements of a block of signs `negative` in LAYOUT_COMPACT16:
/// folded when CanFoldCompact16, else headed; throws std::invalid_argument if
/// the radii differ.
void AppendCompact16(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second,
                     std::vector<uint8_t>& out);

/// The bytes AppendCompact16(negative, first, second, ...) appends.
size_t Compact16Bytes(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second);

/// DecodeElements of a block of signs `negative`: LAYOUT_COMPACT16 in either
/// form. Throws std::invalid_argument as DecodeElements does, and for a
/// folded coordinate past the radius's bits whose sign is not its block's.
std::vector<Element> DecodeElements(int8_t layout, const uint8_t* data, size_t size, size_t count,
                                    const AxisSigns& negative);

}  // namespace frontel::map
