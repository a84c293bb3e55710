#pragma once
// Writing a file so that a crash or kill at any moment leaves either the old
// file or the whole new one, never a torn one: the bytes go to PATH.tmp,
// which is fsynced and renamed over PATH, and the folder is fsynced so the
// rename reaches the disk too. Map snapshots, tsdf checkpoints and the
// evaluation's figures are written this way.

#include <cstddef>
#include <string>
#include <vector>

namespace frontel {

/// A run of bytes to write (not owned).
struct ByteSpan {
  const void* data;
  size_t size;
};

/// Writes the spans one after another as `path`. Throws std::runtime_error
/// naming the file and the system's reason; the temp file is removed then.
void WriteFileDurably(const std::string& path, const std::vector<ByteSpan>& parts);

}  // namespace frontel
