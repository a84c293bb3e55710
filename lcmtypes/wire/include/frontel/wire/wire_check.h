#pragma once
// Bounded decoding of LCM messages: a walk over the encoded bytes that checks
// every count and string length against the bytes that remain, before LCM's
// generated decode (which resizes each array to its claimed count first)
// allocates anything.
//
// WireCheck<Msg> is specialised for every LCM type by lcm_check_gen (built
// from the .lcm files at build time, see lcmtypes/wire/README.md); the
// generated wrapper frontel/<type>.hpp includes lcm-gen's header and the
// specialisation, so every user of a type has its check. The walk allocates
// nothing proportional to a claimed count: O(1) per primitive array, one
// step per string or nested element, and each element is first bounded by
// its minimum encoded size.
//
// Rules beyond LCM's own decoder (a message LCM encodes always meets them):
//   - every count is >= 0, and count x (minimum element size) <= bytes left;
//   - of a multi-dimensional array each outer level counts as >= 1 byte per
//     element (LCM allocates the inner vectors even when they are empty);
//   - a string's length prefix is >= 1, its last byte is the NUL and no
//     byte before it is;
//   - the message ends exactly where the walk does (no trailing bytes).

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

namespace frontel::wire {

/// Specialised per LCM type by the generated headers (kMinSize, Body, Sample).
template <class Msg>
struct WireCheck;

/// Where a walk read a count or a string length (for tests that lie about them).
struct Site {
  enum class Kind { kCount, kStringLength };
  Kind kind = Kind::kCount;
  size_t offset = 0;     ///< byte offset of the big-endian integer in the message
  int width = 4;         ///< its size, bytes (1, 2, 4 or 8)
  size_t remaining = 0;  ///< bytes after it
  std::string path;      ///< e.g. "map_delta_t.blocks[1].data_size"
};

/// Reads the encoded bytes for the generated walks. On the first failure it
/// keeps the reason (with the field path) and every later call fails.
class Cursor {
 public:
  Cursor(const uint8_t* data, size_t size, size_t pos, std::vector<Site>* sites = nullptr)
      : data_(data), size_(size), pos_(pos), sites_(sites) {}

  size_t pos() const { return pos_; }
  size_t remaining() const { return size_ - pos_; }
  bool failed() const { return failed_; }
  const std::string& error() const { return error_; }

  /// Nested field or element: name, and the index (-1 for a scalar field).
  void Enter(const char* name, int64_t index = -1) {
    if (depth_ < kMaxDepth) frames_[depth_] = {name, index};
    ++depth_;
  }
  void Leave() { --depth_; }

  /// Skips `bytes` of fixed-size data.
  bool Skip(uint64_t bytes, const char* field) {
    if (bytes > remaining()) {
      return Fail(field, std::to_string(bytes) + " bytes needed, " + std::to_string(remaining()) + " remain");
    }
    pos_ += static_cast<size_t>(bytes);
    return true;
  }

  /// Reads a big-endian signed integer of `width` bytes (a count field when
  /// `is_count`, then recorded as a Site).
  bool Int(int width, const char* field, int64_t* value, bool is_count) {
    if (static_cast<size_t>(width) > remaining()) {
      return Fail(field, std::to_string(width) + " bytes needed, " + std::to_string(remaining()) + " remain");
    }
    if (is_count && sites_ != nullptr) Record(Site::Kind::kCount, width, field);
    uint64_t u = 0;
    for (int i = 0; i < width; ++i) u = (u << 8) | data_[pos_ + static_cast<size_t>(i)];
    // Sign-extend from width bytes.
    const int shift = 64 - 8 * width;
    *value = static_cast<int64_t>(u << shift) >> shift;
    pos_ += static_cast<size_t>(width);
    return true;
  }

  /// A string: int32 length (the NUL included), the bytes, the NUL.
  bool String(const char* field) {
    if (remaining() < 4) return Fail(field, "string length needs 4 bytes, " + std::to_string(remaining()) + " remain");
    if (sites_ != nullptr) Record(Site::Kind::kStringLength, 4, field);
    int64_t length = 0;
    Int(4, field, &length, false);
    if (length < 1) return Fail(field, "string length " + std::to_string(length) + " is not >= 1 (the NUL)");
    if (static_cast<uint64_t>(length) > remaining()) {
      return Fail(field, "string of " + std::to_string(length) + " bytes, " + std::to_string(remaining()) +
                             " remain");
    }
    if (data_[pos_ + static_cast<size_t>(length) - 1] != 0) return Fail(field, "string is not NUL-terminated");
    // LCM's decoder keeps a NUL inside the string, but its encoder measures
    // with strlen: such a string would be re-published cut short, in a
    // message shorter than its getEncodedSize (Bus::Publish refuses it), and
    // C and Java peers would read a different string.
    if (std::memchr(data_ + pos_, 0, static_cast<size_t>(length) - 1) != nullptr) {
      return Fail(field, "string has a NUL before its end");
    }
    pos_ += static_cast<size_t>(length);
    return true;
  }

  /// Checks the dimensions of an array (`dims` in order, outermost first)
  /// whose elements need at least `min_element_bytes` each; sets *elements to
  /// their product. Reads nothing.
  bool Array(const char* field, const int64_t* dims, int num_dims, uint64_t min_element_bytes,
             uint64_t* elements) {
    const uint64_t left = remaining();
    for (int i = 0; i < num_dims; ++i) {
      if (dims[i] < 0) return Fail(field, "count " + std::to_string(dims[i]) + " is negative");
    }
    uint64_t count = 1;  // stays <= left
    for (int i = 0; i < num_dims && count > 0; ++i) {
      const uint64_t d = static_cast<uint64_t>(dims[i]);
      if (d == 0) {
        count = 0;
        break;
      }
      // Outer levels: LCM allocates a vector per element, so >= 1 byte each.
      const uint64_t per = i + 1 == num_dims && min_element_bytes > 1 ? min_element_bytes : 1;
      if (count > left / d || count * d > left / per) {
        return Fail(field, "count " + std::to_string(dims[i]) + " of elements of at least " + std::to_string(per) +
                               " bytes" + (count > 1 ? " (times " + std::to_string(count) + " outer elements)" : "") +
                               ": " + std::to_string(left) + " bytes remain");
      }
      count *= d;
    }
    *elements = count;
    return true;
  }

  bool Fail(const char* field, const std::string& why) {
    if (!failed_) {
      failed_ = true;
      error_ = Path(field) + ": " + why + " (at byte " + std::to_string(pos_) + " of " + std::to_string(size_) + ")";
    }
    return false;
  }

 private:
  static constexpr int kMaxDepth = 16;
  struct Frame {
    const char* name;
    int64_t index;
  };

  std::string Path(const char* field) const {
    std::string path;
    for (int i = 0; i < depth_ && i < kMaxDepth; ++i) {
      if (i > 0) path += '.';
      path += frames_[i].name;
      // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive)
      // on "[" + std::to_string(...) here.
      if (frames_[i].index >= 0) {
        path += '[';
        path += std::to_string(frames_[i].index);
        path += ']';
      }
    }
    if (field != nullptr && field[0] != '\0') {
      path += '.';
      path += field;
    }
    return path;
  }

  void Record(Site::Kind kind, int width, const char* field) {
    sites_->push_back({kind, pos_, width, remaining() - static_cast<size_t>(width), Path(field)});
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_;
  std::vector<Site>* sites_;
  bool failed_ = false;
  std::string error_;
  Frame frames_[kMaxDepth] = {};
  int depth_ = 0;
};

/// Writes a valid encoding of any type (for tests): every count n, every
/// string "s", every other value zero.
class SampleWriter {
 public:
  void Int(int width, int64_t value) {
    for (int i = width - 1; i >= 0; --i) bytes_.push_back(static_cast<uint8_t>(static_cast<uint64_t>(value) >> (8 * i)));
  }
  void Zeros(uint64_t n) { bytes_.insert(bytes_.end(), static_cast<size_t>(n), 0); }
  void String() {
    Int(4, 2);
    bytes_.push_back('s');
    bytes_.push_back(0);
  }
  std::vector<uint8_t>& bytes() { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
};

/// Checks a whole LCM message of type Msg: the 8-byte fingerprint, then the
/// walk, then that no byte is left over. On failure sets *error to what was
/// wrong, naming the field (e.g. "map_status_t.applied_delta_ids[num_applied]:
/// count 2147483647 ...").
template <class Msg>
bool CheckEncoded(const uint8_t* data, size_t size, std::string* error, std::vector<Site>* sites = nullptr) {
  if (size < 8) {
    *error = std::to_string(size) + " bytes are shorter than the 8-byte fingerprint";
    return false;
  }
  uint64_t hash = 0;
  for (int i = 0; i < 8; ++i) hash = (hash << 8) | data[i];
  const uint64_t expected = static_cast<uint64_t>(Msg::getHash());
  if (hash != expected) {
    *error = "fingerprint does not match " + std::string(Msg::getTypeName()) + "'s";
    return false;
  }
  Cursor cursor(data, size, 8, sites);
  cursor.Enter(Msg::getTypeName());
  if (!WireCheck<Msg>::Body(cursor)) {
    *error = cursor.error();
    return false;
  }
  if (cursor.pos() != size) {
    *error = std::to_string(size - cursor.pos()) + " trailing bytes after a " + Msg::getTypeName() + " of " +
             std::to_string(cursor.pos()) + " bytes";
    return false;
  }
  return true;
}

/// A valid encoded Msg (fingerprint included) whose every count is n.
template <class Msg>
std::vector<uint8_t> EncodeSample(int64_t n) {
  SampleWriter writer;
  writer.Int(8, static_cast<int64_t>(Msg::getHash()));
  WireCheck<Msg>::Sample(writer, n);
  return std::move(writer.bytes());
}

}  // namespace frontel::wire
