#pragma once
// Collects the chunks of multi-chunk MAP_DELTA messages until a delta is
// whole, so the map never applies part of one. Duplicates are ignored;
// chunks that contradict their delta are rejected; incomplete deltas are
// dropped when none of their chunks was heard for a timeout, or when the
// memory they hold passes a cap (the least recently heard first). The
// producer resends a delta until MAP_STATUS names it, so the chunks of
// successive re-sends add up: on a lossy bus a delta of many chunks
// completes although no single send arrives whole.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "frontel/map_delta_t.hpp"

namespace frontel::map {

struct DeltaAssemblerLimits {
  double timeout_s = 5.0;                     ///< incomplete deltas unheard for this long are dropped
  int64_t max_pending_bytes = 256 << 20;      ///< memory for incomplete deltas, oldest dropped first
  int32_t max_chunks = 4096;                  ///< a chunk announcing more is rejected
};

class DeltaAssembler {
 public:
  explicit DeltaAssembler(DeltaAssemblerLimits limits = {}) : limits_(limits) {}

  /// Adds a chunk at monotonic time now_s; returns all chunks of its delta
  /// when this one completes it. Throws std::invalid_argument for a chunk
  /// inconsistent with itself or with earlier chunks of its delta.
  std::optional<std::vector<map_delta_t>> Add(map_delta_t chunk, double now_s);

  /// Drops incomplete deltas none of whose chunks (duplicates included)
  /// came within the timeout; returns how many.
  int64_t Expire(double now_s);

  /// A delta held in part and the chunk indices it lacks.
  struct Partial {
    std::string source;
    int64_t delta_id = 0;
    std::vector<int32_t> missing;
  };
  /// The deltas held in part, the most recently heard first, with at most
  /// max_chunks missing indices in all (the last delta listed may show only
  /// some of its own; the deltas past it are left for a later list).
  std::vector<Partial> Missing(size_t max_chunks) const;
  /// True when some delta held in part has had no chunk for quiet_s and was
  /// not reported since its last chunk; marks those as reported (a NACK is
  /// sent once per silence; the periodic status repeats it).
  bool TakeNackDue(double now_s, double quiet_s);

  size_t pending_deltas() const { return pending_.size(); }
  int64_t pending_bytes() const { return pending_bytes_; }
  int64_t dropped() const { return dropped_; }

 private:
  using Key = std::pair<std::string, int64_t>;
  struct Pending {
    int32_t num_chunks = 0;
    std::vector<std::optional<map_delta_t>> chunks;
    int32_t have = 0;
    int64_t bytes = 0;
    double last_heard_s = 0;  // the latest chunk of it, a duplicate too
    bool nacked = false;      // reported missing since that chunk
  };

  DeltaAssemblerLimits limits_;
  std::map<Key, Pending> pending_;
  int64_t pending_bytes_ = 0;
  int64_t dropped_ = 0;
};

}  // namespace frontel::map
