#include "frontel/bus/map_codec.h"
#include "frontel/map/map_service.h"

#include <filesystem>

#include "frontel/common/log.h"
#include "frontel/map/sync_client.h"

namespace frontel::map {

MapService::MapService(MapParams params)
    : params_(std::move(params)),
      assembler_(DeltaAssemblerLimits{params_.delta_timeout_s, params_.max_pending_delta_bytes, params_.max_delta_chunks}) {
  serve_options_.max_message_bytes = static_cast<size_t>(params_.max_message_bytes);
  serve_options_.layout = LayoutFromName(params_.wire_layout);
  store_ = std::make_unique<MapStore>(params_.block_size_m, static_cast<size_t>(params_.applied_history));
  if (params_.snapshot_dir.empty()) return;
  snapshots_ = std::make_unique<SnapshotDirectory>(params_.snapshot_dir, params_.keep_snapshots);
  LoadedMap loaded =
      LoadMapDirectory(params_.snapshot_dir, params_.block_size_m, static_cast<size_t>(params_.applied_history));
  for (const std::string& r : loaded.rejected) {
    FRONTEL_LOG(Error) << "snapshot rejected: " << r;
    ++counters_.snapshots_rejected;
    counters_.last_error = "snapshot rejected: " + r;
  }
  rejected_snapshots_ = loaded.rejected;
  for (const std::string& p : loaded.log_problems) {
    FRONTEL_LOG(Error) << "delta log: " << p << " (the deltas after it are lost)";
    ++counters_.log_problems;
    counters_.last_error = "delta log: " + p;
  }
  if (loaded.store->block_size_m() != params_.block_size_m) {
    FRONTEL_LOG(Warn) << loaded.snapshot << " has blocks of " << loaded.store->block_size_m()
                      << " m, not the configured " << params_.block_size_m << " m: keeping the snapshot's";
  }
  store_ = std::move(loaded.store);
  loaded_snapshot_ = loaded.snapshot;
  counters_.deltas_replayed = loaded.deltas_replayed;
  std::error_code ec;
  if (!loaded_snapshot_.empty()) snapshot_bytes_ = std::filesystem::file_size(loaded_snapshot_, ec);
  const MapCounts c = store_->Counts();
  if (!loaded_snapshot_.empty() || loaded.deltas_replayed > 0) {
    FRONTEL_LOG(Info) << "loaded " << (loaded_snapshot_.empty() ? "no snapshot" : loaded_snapshot_) << " and "
                      << loaded.deltas_replayed << " deltas from its logs: version " << store_->version() << ", "
                      << c.surfels << " surfels, " << c.frontels << " frontels in " << c.blocks << " blocks";
  }
  // What the logs added goes into a snapshot of its own, which starts a new
  // log; else the deltas from here on follow the loaded snapshot's version.
  if (loaded.deltas_replayed > 0) {
    dirty_ = true;
    SaveSnapshotIfDirty();
  } else {
    StartLog();
  }
}

void MapService::StartLog() {
  log_.reset();
  try {
    log_ = std::make_unique<DeltaLogWriter>(DeltaLogPath(params_.snapshot_dir, store_->version()), store_->version());
  } catch (const DeltaLogError& e) {
    NoteWriteError(std::string("delta log: ") + e.what());
  }
}

void MapService::NoteWriteError(const std::string& what) {
  ++counters_.snapshot_errors;
  counters_.last_error = what;
  FRONTEL_LOG(Error) << what;
}

MapService::DeltaResult MapService::OnDeltaChunk(const map_delta_t& chunk, double now_s, std::string* error) {
  auto reject = [&](const std::string& why) {
    ++counters_.deltas_rejected;
    counters_.last_error = why;
    if (error) *error = why;
    return DeltaResult::kRejected;
  };
  // A re-sent delta that is already in the map costs nothing more.
  if (store_->AppliedVersion(chunk.source, chunk.delta_id)) {
    if (chunk.chunk_index == 0) ++counters_.deltas_duplicate;
    return DeltaResult::kDuplicate;
  }
  try {
    auto whole = assembler_.Add(chunk, now_s);
    if (!whole) return DeltaResult::kIncomplete;
    const MapDelta delta = DecodeDelta(*whole);
    const auto result = store_->Apply(delta);
    if (!result.applied) {
      ++counters_.deltas_duplicate;
      return DeltaResult::kDuplicate;
    }
    ++counters_.deltas_applied;
    dirty_ = unsynced_ = true;
    if (log_) {
      try {
        log_->Append(*whole);
      } catch (const DeltaLogError& e) {
        NoteWriteError(std::string("delta log: ") + e.what() + " (a full snapshot instead)");
        log_.reset();
      }
    }
    for (const BlockKey& key : result.stale_blocks) {
      ++counters_.edits_stale;
      stale_.emplace_back(delta.delta_id, key);
    }
    while (static_cast<int>(stale_.size()) > params_.status_stale_blocks) stale_.pop_front();
    return DeltaResult::kApplied;
  } catch (const std::invalid_argument& e) {
    return reject("delta " + std::to_string(chunk.delta_id) + " from '" + chunk.source + "' rejected: " + e.what());
  } catch (const std::length_error& e) {
    return reject("delta " + std::to_string(chunk.delta_id) + " rejected: impossible size");
  }
}

void MapService::Expire(double now_s) { counters_.deltas_expired += assembler_.Expire(now_s); }

bool MapService::TakeNackDue(double now_s) {
  if (!assembler_.TakeNackDue(now_s, params_.nack_quiet_s)) return false;
  ++counters_.nacks;
  return true;
}

bool MapService::Persist() {
  if (!unsynced_ || !snapshots_) return true;
  if (log_ && static_cast<double>(log_->record_bytes()) < params_.snapshot_log_ratio * static_cast<double>(snapshot_bytes_)) {
    try {
      log_->Sync();
      ++counters_.log_syncs;
      unsynced_ = false;
      return true;
    } catch (const DeltaLogError& e) {
      NoteWriteError(std::string("delta log: ") + e.what() + " (a full snapshot instead)");
      log_.reset();
    }
  }
  return SaveSnapshotIfDirty();
}

bool MapService::SaveSnapshotIfDirty() {
  if (!dirty_ || !snapshots_) return true;
  try {
    const std::string path = snapshots_->Save(*store_);
    ++counters_.snapshots_written;
    std::error_code ec;
    snapshot_bytes_ = std::filesystem::file_size(path, ec);
    dirty_ = unsynced_ = false;
  } catch (const SnapshotError& e) {
    NoteWriteError(std::string("snapshot: ") + e.what());
    // The deltas are still in the log, if it is written: durable that way.
    if (log_) {
      try {
        log_->Sync();
        unsynced_ = false;
      } catch (const DeltaLogError&) {
      }
    }
    return false;
  }
  StartLog();
  // The logs of snapshots no longer kept are not needed for a fallback.
  const auto kept = snapshots_->ListWithVersions();
  if (!kept.empty()) {
    for (const auto& [version, path] : ListDeltaLogs(params_.snapshot_dir)) {
      std::error_code ec;
      if (version < kept.back().first) std::filesystem::remove(path, ec);
    }
  }
  return log_ != nullptr;
}

SyncPlan MapService::PlanSyncRequest(const map_sync_request_t& request) {
  ++counters_.sync_requests;
  try {
    return PlanSync(*store_, request, serve_options_);
  } catch (const std::invalid_argument& e) {
    ++counters_.sync_rejected;
    counters_.last_error = e.what();
    throw;
  }
}

SyncResponse MapService::OnSyncRequest(const map_sync_request_t& request, int64_t utime) {
  return ServePlan(*store_, PlanSyncRequest(request), utime);
}

map_status_t MapService::MakeStatus(const std::string& server_id, int64_t utime) const {
  map_status_t s{};
  s.utime = utime;
  s.server_id = server_id;
  s.map_version = store_->version();
  const MapCounts c = store_->Counts();
  s.num_blocks = c.blocks;
  s.num_surfels = c.surfels;
  s.num_frontels = c.frontels;
  s.bytes = c.bytes;
  const auto& applied = store_->applied();
  const size_t n = std::min(applied.size(), static_cast<size_t>(params_.status_recent_deltas));
  for (size_t i = applied.size() - n; i < applied.size(); ++i) {
    s.applied_delta_ids.push_back(applied[i].delta_id);
    s.applied_versions.push_back(applied[i].version);
  }
  s.num_applied = static_cast<int32_t>(n);
  s.map_digest = static_cast<int64_t>(digest_hash());
  for (const auto& [delta_id, key] : stale_) {
    s.stale_delta_ids.push_back(delta_id);
    s.stale_keys.push_back({key[0], key[1], key[2]});
  }
  s.num_stale = static_cast<int32_t>(stale_.size());
  for (auto& partial : assembler_.Missing(static_cast<size_t>(params_.status_missing_chunks))) {
    s.partial_sources.push_back(std::move(partial.source));
    s.partial_delta_ids.push_back(partial.delta_id);
    s.partial_num_missing.push_back(static_cast<int32_t>(partial.missing.size()));
    s.missing_chunks.insert(s.missing_chunks.end(), partial.missing.begin(), partial.missing.end());
  }
  s.num_partial = static_cast<int32_t>(s.partial_delta_ids.size());
  s.num_missing_chunks = static_cast<int32_t>(s.missing_chunks.size());
  return s;
}

uint64_t MapService::digest_hash() const {
  if (digest_version_ != store_->version()) {
    digest_hash_ = DigestHash(store_->blocks());
    digest_version_ = store_->version();
  }
  return digest_hash_;
}

}  // namespace frontel::map
