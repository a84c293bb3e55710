#include "frontel/scorer/score_backend.h"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace frontel::scorer {
namespace {

class CpuBackend final : public ScoreBackend {
 public:
  CpuBackend(int threads, const CpuSplatter::ScoreOptions& options)
      : threads_(threads > 0 ? threads : std::max(1, static_cast<int>(std::thread::hardware_concurrency()))),
        options_(options) {}

  const char* name() const override { return "cpu"; }
  std::string description() const override { return "cpu splatter, " + std::to_string(threads_) + " threads"; }

  std::vector<float> Score(const std::vector<DiskBlock>& blocks, const std::vector<View>& views,
                           const PinholeCamera& camera, int64_t /*map_version*/, BackendRun* run) override {
    const CpuSplatter splatter(camera, threads_);  // throws for a bad camera
    CpuSplatter::CullStats stats;
    const auto start = std::chrono::steady_clock::now();
    std::vector<float> gains = splatter.Score(blocks, views, options_, &stats);
    const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (run != nullptr) {
      // Render and reduce run interleaved on the threads: their split is measured in thread time.
      const double thread_s = stats.render_s + stats.reduce_s;
      const double reduce_fraction = thread_s > 0 ? stats.reduce_s / thread_s : 0.0;
      run->phase_s = {{"render", wall_s * (1 - reduce_fraction)}, {"reduce", wall_s * reduce_fraction}};
      run->blocks_culled = stats.blocks_culled;
      run->blocks_drawn = stats.blocks_drawn;
    }
    return gains;
  }

 private:
  int threads_;
  CpuSplatter::ScoreOptions options_;
};

}  // namespace

std::unique_ptr<ScoreBackend> MakeCpuBackend(int threads, const CpuSplatter::ScoreOptions& options) {
  return std::make_unique<CpuBackend>(threads, options);
}

std::vector<int32_t> ShardViews(const std::vector<View>& views, int shard_index, int num_shards) {
  if (num_shards < 1 || shard_index < 0 || shard_index >= num_shards) {
    throw std::invalid_argument("shard " + std::to_string(shard_index) + " of " + std::to_string(num_shards) +
                                ": needs 0 <= shard_index < num_shards");
  }
  std::vector<int32_t> indices;
  const auto groups = CpuSplatter::GroupRolls(views);
  for (size_t g = static_cast<size_t>(shard_index); g < groups.size(); g += static_cast<size_t>(num_shards)) {
    for (const size_t v : groups[g]) indices.push_back(static_cast<int32_t>(v));
  }
  std::sort(indices.begin(), indices.end());
  return indices;
}

}  // namespace frontel::scorer
