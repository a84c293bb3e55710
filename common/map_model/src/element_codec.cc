#include "frontel/map_model/element_codec.h"
#include "frontel/map_model/compact16_fold.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "frontel/common/hash.h"

namespace frontel::map {
namespace {

static_assert(std::endian::native == std::endian::little, "the wire layouts are little-endian");

template <class T>
T Get(const uint8_t* data) {
  T value;
  std::memcpy(&value, data, sizeof(T));
  return value;
}

float SignNotZero(float x) { return x < 0.0f ? -1.0f : 1.0f; }

// The octahedron folded onto [-1, 1]^2 (continuous, so rounding stays small).
Eigen::Vector2f OctFold(const Eigen::Vector3f& n) {
  const float l1 = std::abs(n.x()) + std::abs(n.y()) + std::abs(n.z());
  Eigen::Vector2f p(n.x() / l1, n.y() / l1);
  if (n.z() < 0.0f) {
    p = Eigen::Vector2f((1.0f - std::abs(p.y())) * SignNotZero(p.x()), (1.0f - std::abs(p.x())) * SignNotZero(p.y()));
  }
  return p;
}

Eigen::Vector3f OctUnfold(float x, float y) {
  Eigen::Vector3f n(x, y, 1.0f - std::abs(x) - std::abs(y));
  if (n.z() < 0.0f) {
    const float fx = (1.0f - std::abs(y)) * SignNotZero(x);
    const float fy = (1.0f - std::abs(x)) * SignNotZero(y);
    n.x() = fx;
    n.y() = fy;
  }
  return n.normalized();
}

constexpr float kOctScale = 32767.0f;

}  // namespace

std::string ValidateElement(const Element& e) {
  if (!e.position_W.allFinite() || !e.normal_W.allFinite() || !std::isfinite(e.radius_m)) {
    return "non-finite value";
  }
  if (e.position_W.cwiseAbs().maxCoeff() > kMaxAbsCoordinateM) return "position beyond 1e4 m";
  if (!(e.radius_m > 0.0f) || e.radius_m > kMaxRadiusM) return "radius not in (0, 10] m";
  if (std::abs(e.normal_W.norm() - 1.0f) > kNormalNormTolerance) return "normal is not a unit vector";
  return "";
}

namespace {
// The 28 LAYOUT_FLOAT32 bytes of one element.
void PackFloat32(const Element& e, uint8_t* p) {
  std::memcpy(p, e.position_W.data(), 12);
  std::memcpy(p + 12, e.normal_W.data(), 12);
  std::memcpy(p + 24, &e.radius_m, 4);
}
}  // namespace

void AppendFloat32(std::span<const Element> elements, std::vector<uint8_t>& out) {
  const size_t at = out.size();
  out.resize(at + elements.size() * kFloat32ElementBytes);
  uint8_t* p = out.data() + at;
  for (const Element& e : elements) {
    PackFloat32(e, p);
    p += kFloat32ElementBytes;
  }
}

bool SharesOneRadius(std::span<const Element> first, std::span<const Element> second) {
  const Element* any = !first.empty() ? &first.front() : !second.empty() ? &second.front() : nullptr;
  if (!any) return true;
  auto same = [r = any->radius_m](const Element& e) { return e.radius_m == r; };
  return std::all_of(first.begin(), first.end(), same) && std::all_of(second.begin(), second.end(), same);
}

void EncodeOctahedral(const Eigen::Vector3f& normal, int16_t* u, int16_t* v) {
  const Eigen::Vector2f p = OctFold(normal);
  // Of the four neighbouring grid codes, keep the one that decodes nearest:
  // plain rounding can be off by more near the folds.
  const float fx = std::floor(std::clamp(p.x(), -1.0f, 1.0f) * kOctScale);
  const float fy = std::floor(std::clamp(p.y(), -1.0f, 1.0f) * kOctScale);
  const Eigen::Vector3f n = normal.normalized();
  float best = -2.0f;
  for (float dx : {0.0f, 1.0f}) {
    for (float dy : {0.0f, 1.0f}) {
      const float qx = std::clamp(fx + dx, -kOctScale, kOctScale);
      const float qy = std::clamp(fy + dy, -kOctScale, kOctScale);
      const float cosine = OctUnfold(qx / kOctScale, qy / kOctScale).dot(n);
      if (cosine > best) {
        best = cosine;
        *u = static_cast<int16_t>(qx);
        *v = static_cast<int16_t>(qy);
      }
    }
  }
}

Eigen::Vector3f DecodeOctahedral(int16_t u, int16_t v) {
  return OctUnfold(std::max<float>(u, -kOctScale) / kOctScale, std::max<float>(v, -kOctScale) / kOctScale);
}

void AppendCompact16(std::span<const Element> first, std::span<const Element> second, std::vector<uint8_t>& out) {
  if (first.empty() && second.empty()) return;
  if (!SharesOneRadius(first, second)) {
    throw std::invalid_argument("LAYOUT_COMPACT16 needs one radius per block");
  }
  const float radius = !first.empty() ? first.front().radius_m : second.front().radius_m;
  const size_t at = out.size();
  out.resize(at + kCompact16HeaderBytes + (first.size() + second.size()) * kCompact16ElementBytes);
  uint8_t* p = out.data() + at;
  std::memcpy(p, &radius, 4);
  p += kCompact16HeaderBytes;
  for (auto part : {first, second}) {
    for (const Element& e : part) {
      int16_t uv[2] = {0, 0};
      EncodeOctahedral(e.normal_W, &uv[0], &uv[1]);
      std::memcpy(p, e.position_W.data(), 12);
      std::memcpy(p + 12, uv, 4);
      p += kCompact16ElementBytes;
    }
  }
}

namespace {

constexpr uint32_t kSignBit = 0x80000000u;

bool FoldedSignsMatch(const AxisSigns& negative, std::span<const Element> part) {
  for (const Element& e : part) {
    for (int c = 0; c < 3; ++c) {
      if (std::signbit(e.position_W[c]) != negative[static_cast<size_t>(c)]) return false;
    }
  }
  return true;
}

}  // namespace

bool CanFoldCompact16(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second) {
  return first.size() + second.size() >= kCompact16FoldMinElements && SharesOneRadius(first, second) &&
         FoldedSignsMatch(negative, first) && FoldedSignsMatch(negative, second);
}

size_t Compact16Bytes(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second) {
  const size_t n = first.size() + second.size();
  if (n == 0) return 0;
  return (CanFoldCompact16(negative, first, second) ? 0 : kCompact16HeaderBytes) + n * kCompact16ElementBytes;
}

void AppendCompact16(const AxisSigns& negative, std::span<const Element> first, std::span<const Element> second,
                     std::vector<uint8_t>& out) {
  if (!CanFoldCompact16(negative, first, second)) {
    AppendCompact16(first, second, out);
    return;
  }
  const float radius = !first.empty() ? first.front().radius_m : second.front().radius_m;
  uint32_t radius_bits = 0;
  std::memcpy(&radius_bits, &radius, 4);
  const size_t at = out.size();
  out.resize(at + (first.size() + second.size()) * kCompact16ElementBytes);
  uint8_t* p = out.data() + at;
  size_t index = 0;
  for (auto part : {first, second}) {
    for (const Element& e : part) {
      uint32_t xyz[3];
      std::memcpy(xyz, e.position_W.data(), 12);
      for (size_t c = 0; c < 3 && index < kCompact16FoldMinElements; ++c) {
        const size_t bit = 3 * index + c;
        if (bit < 32) xyz[c] = (xyz[c] & ~kSignBit) | (((radius_bits >> bit) & 1u) << 31);
      }
      int16_t uv[2] = {0, 0};
      EncodeOctahedral(e.normal_W, &uv[0], &uv[1]);
      std::memcpy(p, xyz, 12);
      std::memcpy(p + 12, uv, 4);
      p += kCompact16ElementBytes;
      ++index;
    }
  }
}

size_t EncodedBytes(int8_t layout, size_t count) {
  switch (layout) {
    case kLayoutFloat32: return count * kFloat32ElementBytes;
    case kLayoutCompact16:
      return count == 0 ? 0 : kCompact16HeaderBytes + count * kCompact16ElementBytes;
    default: throw std::invalid_argument("unknown element layout " + std::to_string(layout));
  }
}

namespace {

// Both forms of LAYOUT_COMPACT16 with the block's signs, only the headed one without.
std::vector<Element> DecodeElementsOf(int8_t layout, const uint8_t* data, size_t size, size_t count,
                                      const AxisSigns* negative) {
  const size_t expected = EncodedBytes(layout, count);
  const bool folded = layout == kLayoutCompact16 && count >= kCompact16FoldMinElements &&
                      size == count * kCompact16ElementBytes;
  if (folded && !negative) {
    throw std::invalid_argument("folded compact16 elements need their block's key");
  }
  if (folded) {
    std::vector<Element> elements(count);
    uint32_t radius_bits = 0;
    for (size_t i = 0; i < count; ++i) {
      const uint8_t* p = data + i * kCompact16ElementBytes;
      uint32_t xyz[3];
      std::memcpy(xyz, p, 12);
      for (size_t c = 0; c < 3; ++c) {
        const size_t bit = 3 * i + c;
        const uint32_t sign = (*negative)[c] ? kSignBit : 0u;
        if (bit < 32) {
          radius_bits |= (xyz[c] >> 31) << bit;
        } else if ((xyz[c] & kSignBit) != sign) {
          throw std::invalid_argument("element " + std::to_string(i) + ": coordinate " + std::to_string(c) +
                                      " has not the sign of its block");
        }
        xyz[c] = (xyz[c] & ~kSignBit) | sign;
      }
      Element& e = elements[i];
      std::memcpy(e.position_W.data(), xyz, 12);
      e.normal_W = DecodeOctahedral(Get<int16_t>(p + 12), Get<int16_t>(p + 14));
    }
    float radius = 0;
    std::memcpy(&radius, &radius_bits, 4);
    for (size_t i = 0; i < count; ++i) {
      elements[i].radius_m = radius;
      const std::string why = ValidateElement(elements[i]);
      if (!why.empty()) throw std::invalid_argument("element " + std::to_string(i) + ": " + why);
    }
    return elements;
  }
  if (size != expected) {
    throw std::invalid_argument(std::to_string(count) + " elements need " + std::to_string(expected) +
                                " bytes in layout " + std::to_string(layout) + ", got " + std::to_string(size));
  }
  std::vector<Element> elements(count);
  if (layout == kLayoutFloat32) {
    for (size_t i = 0; i < count; ++i) {
      const uint8_t* p = data + i * kFloat32ElementBytes;
      Element& e = elements[i];
      std::memcpy(e.position_W.data(), p, 12);
      std::memcpy(e.normal_W.data(), p + 12, 12);
      std::memcpy(&e.radius_m, p + 24, 4);
    }
  } else if (count > 0) {
    const float radius = Get<float>(data);
    for (size_t i = 0; i < count; ++i) {
      const uint8_t* p = data + kCompact16HeaderBytes + i * kCompact16ElementBytes;
      Element& e = elements[i];
      std::memcpy(e.position_W.data(), p, 12);
      e.normal_W = DecodeOctahedral(Get<int16_t>(p + 12), Get<int16_t>(p + 14));
      e.radius_m = radius;
    }
  }
  for (size_t i = 0; i < count; ++i) {
    const std::string why = ValidateElement(elements[i]);
    if (!why.empty()) throw std::invalid_argument("element " + std::to_string(i) + ": " + why);
  }
  return elements;
}

}  // namespace

std::vector<Element> DecodeElements(int8_t layout, const uint8_t* data, size_t size, size_t count,
                                    const AxisSigns& negative) {
  return DecodeElementsOf(layout, data, size, count, &negative);
}

std::vector<Element> DecodeElements(int8_t layout, const uint8_t* data, size_t size, size_t count) {
  return DecodeElementsOf(layout, data, size, count, nullptr);
}

uint64_t ElementsChecksum(std::span<const Element> surfels, std::span<const Element> frontels) {
  // FNV-1a over 64-bit words rather than bytes: the same mixing, 8x fewer
  // multiplies (blocks are re-hashed on every change).
  constexpr uint64_t kPrime = 1099511628211ull;
  uint64_t hash = kFnv1a64Offset;
  auto mix = [&hash](uint64_t word) {
    hash ^= word;
    hash *= kPrime;
  };
  mix(static_cast<uint64_t>(surfels.size()) | (static_cast<uint64_t>(frontels.size()) << 32));
  uint64_t words[4];
  for (auto part : {surfels, frontels}) {
    for (const Element& e : part) {
      words[3] = 0;
      PackFloat32(e, reinterpret_cast<uint8_t*>(words));
      mix(words[0]);
      mix(words[1]);
      mix(words[2]);
      mix(words[3]);
    }
  }
  return hash;
}

}  // namespace frontel::map
