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

/// The pieces, for a file appended to in place (the map server's delta log):
/// all `size` bytes to `fd` (retried after a signal; throws
/// std::runtime_error naming `path` and the reason), and an fsync of the
/// folder holding `path`, so that a new name reaches the disk (false if the
/// folder cannot be opened or synced).
void WriteAll(int fd, const void* data, size_t size, const std::string& path);
bool SyncFolderOf(const std::string& path);

}  // namespace frontel
