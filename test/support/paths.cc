#include "support/paths.h"

#include <cstdlib>

namespace frontel::test {
namespace {

std::string Env(const char* name, const std::string& fallback) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? value : fallback;
}

}  // namespace

std::string SourceDir() { return Env("FRONTEL_SOURCE_DIR", "."); }
std::string BinaryDir() { return Env("FRONTEL_BINARY_DIR", "build"); }
std::string DataDir() { return Env("FRONTEL_DATA_DIR", SourceDir() + "/test/data"); }

}  // namespace frontel::test
