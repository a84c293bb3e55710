#pragma once
// What the fuzz targets share (README.md). Each target is one .cc that
// defines LLVMFuzzerTestOneInput and frontel::fuzz::TargetSeeds(); the same
// file builds as a libFuzzer program (build-fuzz/, `./frontel bench fuzz`)
// and into a unit test that runs its seeds and its committed corpus once
// (fuzz_replay_test.cc), so every harness compiles and runs in CI.
//
// A harness accepts exactly the errors the code under test documents (a
// bad input must be refused with them); anything else, an escaping
// exception of another type or a property that does not hold, is a finding:
// Fail() prints it and aborts, which libFuzzer records as a crash.

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace frontel::fuzz {

struct Seed {
  std::string name;  ///< file name in the corpus folder
  std::vector<uint8_t> bytes;
};

/// The valid inputs the target's corpus starts from (defined by each target).
std::vector<Seed> TargetSeeds();

/// A finding: prints `what` and aborts.
[[noreturn]] void Fail(const std::string& what);

/// The text of a file (seeds from config/ and the tests' data); throws
/// std::runtime_error if it cannot be read.
std::vector<uint8_t> ReadFileBytes(const std::string& path);
/// A file under the source tree (FRONTEL_FUZZ_SOURCE_DIR at build time).
std::string SourcePath(const std::string& relative);
/// A private scratch folder of this process on tmpfs when there is one,
/// emptied by the caller as it needs.
const std::string& ScratchDir();
void WriteFileBytes(const std::string& path, const uint8_t* data, size_t size);

/// Reads an input front to back; past the end it yields zeros / nothing.
class Input {
 public:
  Input(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  size_t left() const { return size_ - pos_; }
  bool empty() const { return pos_ == size_; }
  template <class T>
  T Get() {
    T v{};
    const size_t n = sizeof(T) < left() ? sizeof(T) : left();
    std::memcpy(&v, data_ + pos_, n);
    pos_ += n;
    return v;
  }
  /// The next n bytes (fewer at the end).
  std::vector<uint8_t> Take(size_t n) {
    n = n < left() ? n : left();
    std::vector<uint8_t> out(data_ + pos_, data_ + pos_ + n);
    pos_ += n;
    return out;
  }
  std::vector<uint8_t> Rest() { return Take(left()); }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

inline std::vector<uint8_t> Concat(std::vector<uint8_t> a, const std::vector<uint8_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

template <class T>
void AppendPod(std::vector<uint8_t>& out, T v) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}

/// An LCM message's encoding.
template <class Msg>
std::vector<uint8_t> EncodeLcm(const Msg& msg) {
  std::vector<uint8_t> out(static_cast<size_t>(msg.getEncodedSize()));
  if (msg.encode(out.data(), 0, static_cast<int>(out.size())) != static_cast<int>(out.size())) {
    Fail(std::string("cannot encode a ") + Msg::getTypeName());
  }
  return out;
}

}  // namespace frontel::fuzz
