// TsdfService's checkpoint hook: the fusion state goes through
// TsdfCheckpointer (checkpoint.h, no LCM); what only the service knows (next
// delta id, POIs, cached acks, MAP_DELTAs not yet confirmed) rides along as
// the checkpoint's service bytes, encoded here.
//
// Service bytes (little-endian): u32 version | i64 next_delta_id |
// u32 n, each POI (f64 centre[3], f64 radius) | u32 n, each ack (i64
// request id, u32 len, request_ack_t) | u32 n, each unconfirmed delta (i64 id,
// i32 resends, u32 chunks, each u32 len, map_delta_t).

#include <cstring>

#include "frontel/common/byte_io.h"
#include "frontel/common/log.h"
#include "frontel/common/time.h"
#include "services/tsdf/service/tsdf_service.h"

namespace frontel::tsdf {
namespace {

constexpr uint32_t kStateVersion = 1;

class Out : public ByteWriter {
 public:
  template <class Msg>
  void PutMessage(const Msg& m) {
    const int size = m.getEncodedSize();
    Put(static_cast<uint32_t>(size));
    const size_t at = bytes.size();
    bytes.resize(at + static_cast<size_t>(size));
    if (m.encode(bytes.data() + at, 0, size) != size)
      throw CheckpointError("cannot encode " + std::string(Msg::getTypeName()));
  }
};

class In : public ByteReader<CheckpointError> {
 public:
  explicit In(const std::vector<uint8_t>& bytes) : ByteReader(bytes.data(), bytes.size(), "service state: ") {}
  template <class Msg>
  Msg GetMessage() {
    const auto size = Get<uint32_t>();
    const uint8_t* data = Take(size);
    Msg m;
    if (m.decode(data, 0, static_cast<int>(size)) != static_cast<int>(size))
      throw CheckpointError(std::string("service state: a bad ") + Msg::getTypeName());
    return m;
  }
};

}  // namespace

std::vector<uint8_t> TsdfService::EncodeState() const {
  Out out;
  out.Put(kStateVersion);
  out.Put(next_delta_id_);
  out.Put(static_cast<uint32_t>(pois_.size()));
  for (const Poi& poi : pois_) {
    for (int i = 0; i < 3; ++i) out.Put(poi.center_W[i]);
    out.Put(poi.radius_m);
  }
  out.Put(static_cast<uint32_t>(acks_.entries().size()));
  for (const auto& [id, ack] : acks_.entries()) {
    out.Put(id);
    out.PutMessage(ack);
  }
  out.Put(static_cast<uint32_t>(unconfirmed_.size()));
  for (const Unconfirmed& u : unconfirmed_) {
    out.Put(u.delta_id);
    out.Put(static_cast<int32_t>(u.resends));
    out.Put(static_cast<uint32_t>(u.chunks.size()));
    for (const map_delta_t& chunk : u.chunks) out.PutMessage(chunk);
  }
  return std::move(out.bytes);
}

void TsdfService::DecodeState(const std::vector<uint8_t>& bytes) {
  In in(bytes);
  if (const auto version = in.Get<uint32_t>(); version != kStateVersion)
    throw CheckpointError("service state version " + std::to_string(version));
  const auto next_delta_id = in.Get<int64_t>();
  std::vector<Poi> pois(in.Count(32));
  for (Poi& poi : pois) {
    for (int i = 0; i < 3; ++i) poi.center_W[i] = in.Get<double>();
    poi.radius_m = in.Get<double>();
  }
  ReplyCache<request_ack_t> acks;
  for (uint32_t n = in.Count(12), i = 0; i < n; ++i) {
    const auto id = in.Get<int64_t>();
    acks.Store(id, in.GetMessage<request_ack_t>());
  }
  std::deque<Unconfirmed> unconfirmed;
  const double now = MonotonicSeconds();
  for (uint32_t n = in.Count(16), i = 0; i < n; ++i) {
    Unconfirmed u;
    u.delta_id = in.Get<int64_t>();
    u.resends = in.Get<int32_t>();
    for (uint32_t c = in.Count(4), j = 0; j < c; ++j) u.chunks.push_back(in.GetMessage<map_delta_t>());
    u.next_s = now;  // the map may not have them: re-send at once
    u.published_s = now;
    u.chunk_sent_s.assign(u.chunks.size(), now - 1e9);  // not sent by this process yet
    unconfirmed.push_back(std::move(u));
  }
  in.ExpectEnd();
  // Ids stay increasing across the restart (the clock may have gone back).
  next_delta_id_ = std::max(next_delta_id_, next_delta_id);
  pois_ = std::move(pois);
  acks_ = std::move(acks);
  unconfirmed_ = std::move(unconfirmed);
}

void TsdfService::RestoreCheckpoint() {
  last_checkpoint_s_ = MonotonicSeconds();
  const std::string& dir = params_.checkpoint.dir;
  try {
    const CheckpointLoadResult result = checkpointer_->Load(fusion_);
    for (const std::string& why : result.rejected) {
      ++checkpoints_refused_;
      FRONTEL_LOG(Error) << "checkpoint refused: " << why;
      bus_.CountHandlerError("checkpoint refused: " + why);
    }
    if (!result.restored) {
      FRONTEL_LOG(Info) << "checkpoint: none usable in " << dir << "; starting with an empty volume";
      return;
    }
    DecodeState(result.service_state);
    checkpoint_files_restored_ = result.files_applied;
    FRONTEL_LOG(Info) << "checkpoint: restored " << dir << " up to " << result.seq << " ("
                      << result.files_applied << " files): volume centre ["
                      << fusion_.volume().Center_W().transpose() << "], " << fusion_.store().surfel_count()
                      << " surfels, " << fusion_.store().frontel_count() << " frontels, " << pois_.size()
                      << " POIs with " << fusion_.UnknownInPois(pois_) << " unknown voxels, " << acks_.size()
                      << " acks, " << unconfirmed_.size() << " unconfirmed deltas";
  } catch (const CheckpointError& e) {
    // Partly applied: nothing of it can be trusted.
    ++checkpoints_refused_;
    FRONTEL_LOG(Error) << "checkpoint: " << e.what() << "; starting with an empty volume";
    bus_.CountHandlerError(std::string("checkpoint: ") + e.what());
    fusion_ = TsdfFusion(params_.volume, params_.initial_center_W);
    pois_.clear();
    acks_ = ReplyCache<request_ack_t>();
    unconfirmed_.clear();
    checkpoint_files_restored_ = 0;
  }
}

void TsdfService::Checkpoint(const char* why, bool defer_full) {
  if (!checkpointer_) return;
  last_checkpoint_s_ = MonotonicSeconds();
  try {
    const CheckpointWriteStats stats = checkpointer_->Write(fusion_, EncodeState(), defer_full);
    ++checkpoints_written_;
    changed_since_checkpoint_ = false;
    checkpoint_last_bytes_ = static_cast<int64_t>(stats.file_bytes);
    checkpoint_last_ms_ = static_cast<int64_t>((stats.scan_s + stats.write_s) * 1e3);
    FRONTEL_LOG(Info) << "checkpoint (" << why << "): " << (stats.full ? "full " : "incremental ")
                      << stats.seq << ", " << stats.puts << " of " << stats.items << " items written, "
                      << stats.deletes << " removed, " << stats.file_bytes << " bytes (" << stats.raw_bytes
                      << " raw) in " << stats.scan_s * 1e3 << " + " << stats.write_s * 1e3 << " ms";
  } catch (const std::exception& e) {
    ++checkpoint_errors_;
    FRONTEL_LOG(Error) << "checkpoint (" << why << ") failed: " << e.what();
    bus_.CountHandlerError(std::string("checkpoint failed: ") + e.what());
  }
}

}  // namespace frontel::tsdf
