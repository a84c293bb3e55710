#pragma once
// Snapshots of the map on disk: written to a temporary file, fsynced and
// renamed, so a crash leaves the old snapshot or the new one, never half of
// one. Each file carries a magic, a format version, its length and an FNV-1a
// checksum of its body: a truncated or corrupted file is detected on load and
// the newest good one is used instead.
//
// File layout (little-endian): "FRNTLMAP" | u32 format | u64 body bytes |
// u64 body checksum | body. Body: f64 block_size_m | i64 map_version |
// u32 applied count, each (u32 len, source, i64 delta_id, i64 version) |
// u64 block count, each (i32 key[3], i64 version, u64 checksum,
// u32 surfels, u32 frontels, elements in LAYOUT_FLOAT32).

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "frontel/map_model/map_store.h"

namespace frontel::map {

/// A snapshot that cannot be read: missing, truncated, corrupt.
class SnapshotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Writes the store to `path` atomically (temp file, fsync, rename, fsync of
/// the folder). Throws SnapshotError on I/O failure.
void WriteSnapshot(const MapStore& store, const std::string& path);

/// Reads a snapshot; throws SnapshotError saying what is wrong.
MapStore ReadSnapshot(const std::string& path, size_t applied_history = 4096);

/// The file's bytes (what WriteSnapshot writes) and back (what ReadSnapshot
/// parses once the file is read; the fuzz target feeds it directly).
std::vector<uint8_t> EncodeSnapshot(const MapStore& store);
MapStore DecodeSnapshot(const std::vector<uint8_t>& file, size_t applied_history = 4096);

/// <dir>/<prefix><version, 12 digits><suffix>: the names of the snapshots
/// (snapshot-<version>.fmap) and of the map server's delta logs
/// (deltas-<version>.flog) beside them.
std::string VersionedFilePath(const std::string& dir, const std::string& prefix, int64_t version,
                              const std::string& suffix);
/// The files of `dir` named <prefix><digits><suffix>, with their number,
/// highest first.
std::vector<std::pair<int64_t, std::string>> ListVersionedFiles(const std::string& dir, const std::string& prefix,
                                                                 const std::string& suffix);

/// A folder of snapshots named snapshot-<version>.fmap, keeping the newest few.
class SnapshotDirectory {
 public:
  SnapshotDirectory(std::string dir, int keep);

  /// Writes a snapshot of the store and removes those beyond `keep`; returns its path.
  std::string Save(const MapStore& store);

  struct LoadResult {
    std::unique_ptr<MapStore> store;  ///< null when no good snapshot exists
    std::string path;                 ///< the snapshot used
    std::vector<std::string> rejected;  ///< "path: reason" for each bad newer one
  };
  /// The newest snapshot that reads back cleanly.
  LoadResult LoadNewest(size_t applied_history = 4096) const;

  /// Snapshot files, newest first.
  std::vector<std::string> List() const;
  /// The same with the version each file's name gives.
  std::vector<std::pair<int64_t, std::string>> ListWithVersions() const;
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  int keep_;
};

}  // namespace frontel::map
