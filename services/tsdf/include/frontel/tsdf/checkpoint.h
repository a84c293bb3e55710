#pragma once
// Checkpoints of frontel-tsdf's state in its run folder (DESIGN.md §7: no
// fault loses a view's data), so a killed tsdf restarts with the same volume.
// No LCM in here: the service hands its own state (delta ids, acks, deltas
// not yet confirmed) over as opaque bytes.
//
// The state is kept as items, each a key and a payload: the touched blocks of
// the active volume (global 8³ block index; 512 raw voxels), the leaves of Ω
// (origin and edge; a weight or a brick of weights), the TSDF point cloud by
// global 8³ brick (its voxels there) and the blocks of Σ/Φ (TsdfFusion's
// element map: per map block its surfels, its frontels, float32 as on the bus).
// A full checkpoint holds every item; an incremental one only the items whose
// payload hash changed since the last checkpoint, and the keys that went
// away. A full one is written first, after a restore, and whenever the
// incremental ones since the last full add up to `full_ratio` times its size;
// it replaces the older files.
//
// Files: DIR/tsdf-<seq>.full.ckpt, DIR/tsdf-<seq>.incr.ckpt. Each is written
// to a temporary file, fsynced and renamed (and the folder fsynced), so a kill
// mid-write leaves the previous checkpoint intact. Layout (little-endian):
//   header: "FRNTLTSD" | u32 format | u32 kind (1 full, 2 incremental) |
//           u64 seq | u64 base seq (the full it builds on) | u64 raw bytes |
//           u64 body bytes | u64 body hash | u64 header hash
//   body (zstd): u32 resolution | f64 voxel_m | f64 truncation_m |
//           i32 max_weight | f64 element block edge, m | i32 origin_k[3] |
//           u64 n, service bytes |
//           u64 deletes, each key | u64 puts, each key, u32 n, payload
//   key: u8 kind | i32[4]
// The hashes (64-bit, our own mix) cover the header and the compressed body;
// every count is checked against the bytes left before anything is allocated.
// A torn, truncated or corrupt file is refused with the reason; an
// incremental chain is applied up to the first refused link. Format 2
// (this one) holds Σ/Φ by map block; a format 1 file (32³-voxel buckets of
// voxel index and normal, before the element map) is refused, naming both
// formats, as are files of another volume or element block edge.

#include <cstdint>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "frontel/common/config.h"
#include "frontel/tsdf/fusion.h"

namespace frontel::tsdf {

/// services.frontel-tsdf.checkpoint
struct CheckpointParams {
  /// Folder of the checkpoints (the run folder's tsdf/); "" = none.
  std::string dir;
  /// While frames are fused between requests, at most one checkpoint per this, s
  /// (each runs on the fusion's thread: no frame is fused meanwhile).
  double period_s = 60.0;
  /// A full checkpoint once the incremental ones since the last full add up
  /// to this times its size.
  double full_ratio = 1.0;
  /// zstd level of the body (1: fastest).
  int compression_level = 1;

  template <class V>
  void Visit(V& v) {
    v("dir", dir, "folder of the checkpoints, created if missing (\"\" = no checkpoints)");
    v("period_s", period_s, "while fusing between requests, at most one checkpoint per this, s",
      config::Positive<double>());
    v("full_ratio", full_ratio,
      "a full checkpoint once the incremental ones since the last full add up to this times its size",
      config::InRange<double>(0.1, 100.0));
    v("compression_level", compression_level, "zstd level of the checkpoint body",
      config::InRange<int>(1, 19));
  }
};

/// A checkpoint that cannot be written or read.
class CheckpointError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct CheckpointWriteStats {
  std::string path;
  bool full = false;
  uint64_t seq = 0;
  int64_t items = 0;    ///< items in the state
  int64_t puts = 0;     ///< items written
  int64_t deletes = 0;  ///< keys that went away
  uint64_t raw_bytes = 0;
  uint64_t file_bytes = 0;
  double scan_s = 0;   ///< hashing the state, finding what changed
  double write_s = 0;  ///< encoding, compressing, writing, fsync, rename
};

struct CheckpointLoadResult {
  bool restored = false;  ///< a full checkpoint (and maybe increments) was applied
  uint64_t seq = 0;       ///< the newest file applied
  int files_applied = 0;
  std::vector<uint8_t> service_state;  ///< what the service gave the newest applied Write
  std::vector<std::string> rejected;   ///< "file: reason" for each refused file
};

namespace internal {
struct CheckpointAccess;
}

class TsdfCheckpointer {
 public:
  /// Creates params.dir if missing. Throws std::invalid_argument for bad
  /// params or a folder that cannot be made.
  explicit TsdfCheckpointer(const CheckpointParams& params);
  ~TsdfCheckpointer();

  /// Restores the newest consistent state of the folder into `fusion`, which
  /// must be newly constructed with the VolumeParams the files were written
  /// with (other params refuse the files). Refused files are renamed
  /// *.rejected and listed. Throws CheckpointError only when a file that
  /// passed its checks fails while being applied: `fusion` is then partly
  /// written and the caller must start from a new one.
  CheckpointLoadResult Load(TsdfFusion& fusion);

  /// Writes what changed in `fusion` since the last Write or Load (all of it
  /// when a full checkpoint is due) with `service_state`. With
  /// `defer_full`, an incremental one even where `full_ratio` says a full one
  /// is due (still a full one when none is there to build on): the last
  /// checkpoint before a stop, kept short; the next instance's first Write
  /// after its Load makes the full one. Throws CheckpointError on I/O
  /// failure; the next Write then includes this one's changes.
  CheckpointWriteStats Write(const TsdfFusion& fusion, const std::vector<uint8_t>& service_state,
                             bool defer_full = false);

  /// Checkpoint files of the folder, oldest first.
  std::vector<std::string> List() const;
  const CheckpointParams& params() const { return params_; }

  /// Item key (exposed for the implementation's item lists).
  struct Key {
    uint8_t kind = 0;
    int32_t k[4] = {0, 0, 0, 0};
    bool operator==(const Key& o) const {
      return kind == o.kind && k[0] == o.k[0] && k[1] == o.k[1] && k[2] == o.k[2] && k[3] == o.k[3];
    }
  };

 private:
  /// (item, payload hash) in key order, each key once.
  using ItemHashes = std::vector<std::pair<Key, uint64_t>>;
  struct ScanResult;
  /// Payload hashes of the inside items of `fusion` (volume blocks, Σ/Φ),
  /// and with rescan_outside those of the outside items (Ω, cloud) and their
  /// payloads; without, the outside is what outside_hashes_ holds.
  ScanResult Scan(const TsdfFusion& fusion, bool rescan_outside) const;

  CheckpointParams params_;
  ItemHashes hashes_;          // inside items as of the last Write/Load
  ItemHashes outside_hashes_;  // outside items then (kept while outside_revision_ holds)
  bool have_state_ = false;  // hashes_ describe what the folder holds
  int64_t outside_revision_ = -1;
  uint64_t next_seq_ = 1;
  uint64_t base_seq_ = 0;
  uint64_t base_bytes_ = 0;         // size of the last full file
  uint64_t incremental_bytes_ = 0;  // incremental files since it
};

/// A 64-bit hash of bytes (stable across runs and machines; not cryptographic).
uint64_t CheckpointHash(const void* data, size_t size, uint64_t seed = 0);

}  // namespace frontel::tsdf
