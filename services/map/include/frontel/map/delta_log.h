#pragma once
// The deltas frontel-map applied since its last full snapshot, appended to a
// log beside the snapshots. A full snapshot of the demo's map is ~128 MB and
// an OBSERVE's delta a few MB: writing the whole map for every delta cost
// the map server a tenth of the 2-core machine (encode, write, fsync) while
// the tsdf fused. MapService writes a full snapshot once the log outgrows a
// fraction of the last one (MapParams::snapshot_log_ratio) and on a clean
// stop; loading takes the newest good snapshot and replays the logs from its
// version on (LoadMapDirectory).
//
// File deltas-<V>.flog, the deltas applied after the snapshot of version V,
// in order (little-endian): "FRNTLDLG" | u32 format | i64 base version V,
// then one record per delta: u64 payload bytes | u64 FNV-1a 64 of the
// payload | payload = u32 chunk count, each u32 bytes + the MAP_DELTA chunk
// as LCM encodes it (the bytes the producer sent). A record cut short (a
// crash while appending) or failing its checksum ends the replay there:
// what follows it is not read.

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "frontel/map_delta_t.hpp"
#include "frontel/map_model/map_store.h"

namespace frontel::map {

/// A delta log that cannot be created, written or read (its header).
class DeltaLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// deltas-<base_version>.flog in `dir`.
std::string DeltaLogPath(const std::string& dir, int64_t base_version);
/// The delta logs of a folder with their base versions, oldest first.
std::vector<std::pair<int64_t, std::string>> ListDeltaLogs(const std::string& dir);

/// Appends deltas to a new log file (an old one of that name is replaced).
class DeltaLogWriter {
 public:
  /// Creates the file with its header, durably (file and folder fsynced).
  DeltaLogWriter(std::string path, int64_t base_version);
  ~DeltaLogWriter();
  DeltaLogWriter(const DeltaLogWriter&) = delete;
  DeltaLogWriter& operator=(const DeltaLogWriter&) = delete;

  /// One record: the chunks of one whole delta. Written, not yet synced.
  void Append(const std::vector<map_delta_t>& chunks);
  /// Makes every record appended so far durable (fdatasync).
  void Sync();
  /// Bytes of the records (the header not counted).
  uint64_t record_bytes() const { return record_bytes_; }
  const std::string& path() const { return path_; }

 private:
  void Write(const void* data, size_t size);  // all of it, or DeltaLogError

  std::string path_;
  int fd_ = -1;
  uint64_t record_bytes_ = 0;
};

/// A log's deltas in order, as far as they read cleanly.
struct DeltaLogContents {
  int64_t base_version = 0;
  std::vector<std::vector<map_delta_t>> deltas;
  /// Empty when the file ended after its last whole record; else why the
  /// rest (from record `deltas.size()` on) was not read.
  std::string stopped;
};
/// Throws DeltaLogError when the file cannot be read or its header is bad.
DeltaLogContents ReadDeltaLog(const std::string& path);
/// The parser of ReadDeltaLog, on the file's bytes (the fuzz target's entry).
DeltaLogContents DecodeDeltaLog(const std::vector<uint8_t>& file);

/// What a folder of snapshots and delta logs holds: the newest good
/// snapshot and the logs from its version on, replayed in order up to the
/// first record that does not read or apply (nothing after it is replayed).
struct LoadedMap {
  std::unique_ptr<MapStore> store;    ///< an empty store of block_size_m when there is nothing
  std::string snapshot;               ///< the snapshot loaded ("" if none)
  std::vector<std::string> rejected;  ///< "path: reason" for each bad newer snapshot
  int64_t deltas_replayed = 0;        ///< from the logs
  std::vector<std::string> log_problems;  ///< "path: reason" where a log stopped early
};
LoadedMap LoadMapDirectory(const std::string& dir, double block_size_m, size_t applied_history = 4096);

}  // namespace frontel::map
