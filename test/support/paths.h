#pragma once
// Where the tests and benchmarks find the sources, the build and their data.
// Nothing here depends on GoogleTest, so the benchmarks link it too.

#include <string>

namespace frontel::test {

/// The repository (FRONTEL_SOURCE_DIR, set by frontel_add_test and by
/// `./frontel bench`; "." when unset).
std::string SourceDir();
/// The build tree (FRONTEL_BINARY_DIR).
std::string BinaryDir();
/// The datasets the tests use: the repository's test/data, or
/// FRONTEL_DATA_DIR (a folder holding livingroom1-clean-micro/, e.g. the
/// full ICL-NUIM sequence).
std::string DataDir();

}  // namespace frontel::test
