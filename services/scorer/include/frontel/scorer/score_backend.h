#pragma once
// The scorer's one backend interface (cpu, gl) and its sharding policy: what
// frontel-scorer's bus adapter calls, whatever renders the views. Both
// backends compute the gain of eq. 14-17 with γ from common/gain.h (the gl
// reduction's GLSL copy is tied to it by scorer_gain_glsl_test).

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "frontel/common/camera.h"
#include "frontel/scorer/cpu_splatter.h"
#include "frontel/scorer/splat_types.h"

namespace frontel::scorer {

/// What one Score call measured.
struct BackendRun {
  /// The backend's phases in order, s (cpu: render, reduce in thread-time
  /// shares of the wall time; gl: upload, render, reduce, download).
  std::vector<std::pair<std::string, double>> phase_s;
  int64_t blocks_culled = 0, blocks_drawn = 0;
};

class ScoreBackend {
 public:
  virtual ~ScoreBackend() = default;
  /// "cpu" or "gl" (SCORE_RESULT.backend).
  virtual const char* name() const = 0;
  /// The renderer behind it, for logs ("cpu splatter, 4 threads", the GL device).
  virtual std::string description() const = 0;
  /// Gains of the views in order, m^2, rendered with `camera`. map_version
  /// names `blocks`: a backend may keep the map it was last given while the
  /// version is the same (-1: always take `blocks` afresh).
  virtual std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                                   const PinholeCamera& camera, int64_t map_version, BackendRun* run) = 0;
};

/// The cpu splatter as a backend. threads <= 0: one per hardware thread.
std::unique_ptr<ScoreBackend> MakeCpuBackend(int threads, const CpuSplatter::ScoreOptions& options);

/// The views shard `shard_index` of `num_shards` scores, ascending: the
/// viewpoints (CpuSplatter::GroupRolls: the rolls sharing a camera centre,
/// axis and volume) whose group index mod num_shards is shard_index. A group
/// never splits, so the shards' gains together are exactly a single
/// scorer's, roll sharing or not. Throws std::invalid_argument unless
/// 0 <= shard_index < num_shards.
std::vector<int32_t> ShardViews(const std::vector<View>& views, int shard_index, int num_shards);

}  // namespace frontel::scorer
