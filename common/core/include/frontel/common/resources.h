#pragma once
// Run-time resource folders (shaders, scenes), found the way
// frontel::FindSystemConfig finds system.yaml; never a compile-time path.

#include <string>

namespace frontel {

/// An explicit folder if given (must exist), else $env_var if set (must
/// exist), else ./relative, else `relative` in the nearest folder above the
/// running executable that has it (the repository, for build*/bin). Throws
/// config::ConfigError listing the places tried.
std::string FindResourceDir(const std::string& explicit_dir, const char* env_var,
                            const std::string& relative);

}  // namespace frontel
