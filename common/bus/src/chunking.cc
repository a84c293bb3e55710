#include "frontel/bus/chunking.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

namespace frontel {
namespace {

constexpr size_t kDeliveredMemory = 1024;  // recent payloads remembered to ignore late duplicates

}  // namespace

std::vector<chunk_t> SplitPayload(const std::vector<uint8_t>& payload, int64_t type_fingerprint,
                                  const std::string& sender, int64_t payload_id, int chunk_size,
                                  int64_t utime) {
  if (chunk_size <= 0) throw std::invalid_argument("chunk size must be > 0");
  const size_t size = payload.size();
  const size_t count = std::max<size_t>(1, (size + chunk_size - 1) / chunk_size);
  if (count > static_cast<size_t>(INT32_MAX)) throw std::invalid_argument("payload needs too many chunks");
  std::vector<chunk_t> chunks(count);
  for (size_t i = 0; i < count; ++i) {
    chunk_t& c = chunks[i];
    const size_t offset = i * static_cast<size_t>(chunk_size);
    const size_t length = std::min<size_t>(chunk_size, size - std::min(size, offset));
    c.utime = utime;
    c.sender = sender;
    c.payload_id = payload_id;
    c.type_fingerprint = type_fingerprint;
    c.payload_size = static_cast<int64_t>(size);
    c.chunk_index = static_cast<int32_t>(i);
    c.offset = static_cast<int64_t>(offset);
    c.num_chunks = static_cast<int32_t>(count);
    c.data_size = static_cast<int32_t>(length);
    c.data.assign(payload.begin() + offset, payload.begin() + offset + length);
  }
  return chunks;
}

std::optional<Reassembler::Payload> Reassembler::Add(const chunk_t& chunk, double now_s) {
  if (chunk.num_chunks <= 0) throw std::invalid_argument("chunk with num_chunks <= 0");
  if (chunk.chunk_index < 0 || chunk.chunk_index >= chunk.num_chunks) {
    throw std::invalid_argument("chunk index " + std::to_string(chunk.chunk_index) + " outside 0.." +
                                std::to_string(chunk.num_chunks - 1));
  }
  if (chunk.payload_size < 0 || chunk.payload_size > limits_.max_payload_bytes) {
    throw std::invalid_argument("chunked payload of " + std::to_string(chunk.payload_size) +
                                " bytes is over the limit of " + std::to_string(limits_.max_payload_bytes));
  }
  if (chunk.num_chunks > std::max<int64_t>(1, chunk.payload_size)) {
    throw std::invalid_argument("more chunks than payload bytes");
  }
  if (chunk.data_size != static_cast<int32_t>(chunk.data.size()) || chunk.offset < 0 ||
      chunk.offset + chunk.data_size > chunk.payload_size) {
    throw std::invalid_argument("chunk data [" + std::to_string(chunk.offset) + ", +" +
                                std::to_string(chunk.data_size) + ") lies outside the payload of " +
                                std::to_string(chunk.payload_size) + " bytes");
  }

  const Key key(chunk.sender, chunk.payload_id);
  if (delivered_.count(key)) return std::nullopt;  // late duplicate of a delivered payload

  auto it = pending_.find(key);
  if (it == pending_.end()) {
    // Make room first: the oldest incomplete payloads go when memory runs out.
    while (!pending_.empty() && pending_bytes_ + chunk.payload_size > limits_.max_pending_bytes) {
      auto oldest = std::min_element(pending_.begin(), pending_.end(), [](const auto& a, const auto& b) {
        return a.second.first_seen_s < b.second.first_seen_s;
      });
      Forget(oldest);
      ++dropped_;
    }
    Pending fresh{chunk.type_fingerprint, chunk.num_chunks, chunk.payload_size, {}, now_s};
    pending_bytes_ += chunk.payload_size;
    it = pending_.emplace(key, std::move(fresh)).first;
  }
  Pending& p = it->second;
  if (p.type_fingerprint != chunk.type_fingerprint || p.num_chunks != chunk.num_chunks ||
      p.payload_size != chunk.payload_size) {
    throw std::invalid_argument("chunk of payload " + std::to_string(chunk.payload_id) + " from " +
                                chunk.sender + " disagrees with earlier chunks (type, count or size)");
  }
  if (!p.chunks.emplace(chunk.chunk_index, chunk).second) return std::nullopt;  // duplicate
  if (static_cast<int32_t>(p.chunks.size()) < p.num_chunks) return std::nullopt;

  std::vector<uint8_t> bytes;
  try {
    bytes = Assemble(p);
  } catch (const std::invalid_argument&) {
    Forget(it);
    throw;
  }
  Payload done{chunk.sender, chunk.payload_id, p.type_fingerprint, std::move(bytes)};
  Forget(it);
  RememberDelivered(key);
  return done;
}

std::vector<uint8_t> Reassembler::Assemble(const Pending& p) {
  // In offset order the pieces must follow each other exactly from 0 to the end.
  std::vector<const chunk_t*> pieces;
  for (const auto& [index, c] : p.chunks) pieces.push_back(&c);
  std::sort(pieces.begin(), pieces.end(), [](const chunk_t* a, const chunk_t* b) { return a->offset < b->offset; });
  int64_t end = 0;
  for (const chunk_t* c : pieces) {
    if (c->offset != end) {
      throw std::invalid_argument("chunks of a payload of " + std::to_string(p.payload_size) + " bytes leave a gap or overlap at byte " +
                                  std::to_string(std::min<int64_t>(end, c->offset)));
    }
    end += c->data_size;
  }
  if (end != p.payload_size) {
    throw std::invalid_argument("the chunks hold " + std::to_string(end) + " bytes of a payload claimed to be " +
                                std::to_string(p.payload_size));
  }
  std::vector<uint8_t> bytes;
  bytes.reserve(static_cast<size_t>(p.payload_size));
  for (const chunk_t* c : pieces) bytes.insert(bytes.end(), c->data.begin(), c->data.end());
  return bytes;
}

int64_t Reassembler::Expire(double now_s) {
  int64_t n = 0;
  for (auto it = pending_.begin(); it != pending_.end();) {
    auto next = std::next(it);
    if (now_s - it->second.first_seen_s > limits_.timeout_s) {
      Forget(it);
      ++n;
    }
    it = next;
  }
  dropped_ += n;
  return n;
}

void Reassembler::Forget(std::map<Key, Pending>::iterator it) {
  pending_bytes_ -= it->second.payload_size;
  pending_.erase(it);
}

void Reassembler::RememberDelivered(const Key& key) {
  delivered_.insert(key);
  delivered_order_.push_back(key);
  if (delivered_order_.size() > kDeliveredMemory) {
    delivered_.erase(delivered_order_.front());
    delivered_order_.pop_front();
  }
}

}  // namespace frontel
