#pragma once
// Little-endian byte streams for the files frontel writes itself (map
// snapshots, the tsdf's service state in its checkpoints): a writer that
// appends trivially copyable values, and a reader that never reads past its
// bytes and checks claimed counts against what is left before anything is
// allocated. The reader throws Error(message), Error being the format's own
// exception type, so each format keeps its error type and its wording.

#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

namespace frontel {

static_assert(std::endian::native == std::endian::little, "frontel's files are little-endian");

class ByteWriter {
 public:
  template <class T>
  void Put(T v) {
    static_assert(std::is_trivially_copyable_v<T>);
    PutBytes(&v, sizeof(T));
  }
  void PutBytes(const void* data, size_t n) {
    const size_t at = bytes.size();
    bytes.resize(at + n);
    if (n > 0) std::memcpy(bytes.data() + at, data, n);
  }
  std::vector<uint8_t> bytes;
};

template <class Error>
class ByteReader {
 public:
  /// what: the prefix of every error ("service state: ", "snapshot body: ").
  ByteReader(const uint8_t* data, size_t size, std::string what)
      : data_(data), size_(size), what_(std::move(what)) {}

  template <class T>
  T Get() {
    static_assert(std::is_trivially_copyable_v<T>);
    T v;
    std::memcpy(&v, Take(sizeof(T)), sizeof(T));
    return v;
  }
  /// n bytes in place.
  const uint8_t* Take(size_t n) {
    if (n > size_ - at_) throw Error(what_ + "truncated");
    const uint8_t* p = data_ + at_;
    at_ += n;
    return p;
  }
  /// A u32 count of items of at least min_bytes each, checked against what is left.
  uint32_t Count(size_t min_bytes) {
    const auto n = Get<uint32_t>();
    if (min_bytes > 0 && n > left() / min_bytes) throw Error(what_ + "count beyond its bytes");
    return n;
  }
  size_t left() const { return size_ - at_; }
  void ExpectEnd() const {
    if (at_ != size_) throw Error(what_ + "trailing bytes");
  }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t at_ = 0;
  std::string what_;
};

}  // namespace frontel
