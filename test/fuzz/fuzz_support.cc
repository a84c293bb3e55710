#include "fuzz/fuzz_support.h"

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <stdexcept>

namespace frontel::fuzz {

void Fail(const std::string& what) {
  std::fprintf(stderr, "FUZZ FINDING: %s\n", what.c_str());
  std::fflush(stderr);
  std::abort();
}

std::vector<uint8_t> ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void WriteFileBytes(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!out) Fail("cannot write the scratch file " + path);
}

std::string SourcePath(const std::string& relative) {
  const char* env = std::getenv("FRONTEL_SOURCE_DIR");
  return std::string(env && *env ? env : FRONTEL_FUZZ_SOURCE_DIR) + "/" + relative;
}

namespace {
// Removed when the process ends normally (a crash leaves it for the post-mortem).
struct Scratch {
  std::string dir;
  Scratch() {
    namespace fs = std::filesystem;
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    dir = (base / ("frontel-fuzz-" + std::to_string(getpid()))).string();
    fs::create_directories(dir);
  }
  ~Scratch() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};
}  // namespace

const std::string& ScratchDir() {
  static const Scratch scratch;
  return scratch.dir;
}

}  // namespace frontel::fuzz

// libFuzzer calls this first. FRONTEL_FUZZ_WRITE_SEEDS=DIR makes the program
// write its seeds there and exit instead (how `./frontel bench fuzz` makes
// the starting corpora).
extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  const char* dir = std::getenv("FRONTEL_FUZZ_WRITE_SEEDS");
  if (dir == nullptr || *dir == 0) return 0;
  std::filesystem::create_directories(dir);
  size_t bytes = 0;
  const auto seeds = frontel::fuzz::TargetSeeds();
  for (const auto& seed : seeds) {
    frontel::fuzz::WriteFileBytes(std::string(dir) + "/" + seed.name, seed.bytes.data(), seed.bytes.size());
    bytes += seed.bytes.size();
  }
  std::cout << "wrote " << seeds.size() << " seeds (" << bytes << " bytes) to " << dir << "\n";
  std::exit(0);
}
