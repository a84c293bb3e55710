#include "frontel/foxglove/mcap_writer.h"

#include <array>
#include <stdexcept>

namespace frontel::foxglove {
namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
enum : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

void U8(std::string& s, uint8_t v) { s += static_cast<char>(v); }
void U16(std::string& s, uint16_t v) {
  for (int i = 0; i < 2; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
}
void U32(std::string& s, uint32_t v) {
  for (int i = 0; i < 4; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
}
void U64(std::string& s, uint64_t v) {
  for (int i = 0; i < 8; ++i) s += static_cast<char>((v >> (8 * i)) & 0xFF);
}
void Str(std::string& s, const std::string& v) {
  U32(s, static_cast<uint32_t>(v.size()));
  s += v;
}
std::string Record(uint8_t op, const std::string& content) {
  std::string r;
  U8(r, op);
  U64(r, content.size());
  return r + content;
}
std::string SchemaRecord(uint16_t id, const std::string& name, const std::string& encoding,
                         const std::string& data) {
  std::string c;
  U16(c, id);
  Str(c, name);
  Str(c, encoding);
  Str(c, data);  // uint32 length-prefixed bytes
  return Record(kSchema, c);
}
std::string ChannelRecord(uint16_t id, uint16_t schema_id, const std::string& topic,
                          const std::string& encoding) {
  std::string c;
  U16(c, id);
  U16(c, schema_id);
  Str(c, topic);
  Str(c, encoding);
  U32(c, 0);  // metadata: empty map
  return Record(kChannel, c);
}

const std::array<uint32_t, 256>& CrcTable() {
  static const std::array<uint32_t, 256> table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return table;
}

}  // namespace

uint32_t Crc32(const void* data, size_t size, uint32_t crc) {
  const auto& table = CrcTable();
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = crc ^ 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) c = table[(c ^ p[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

McapWriter::McapWriter(const std::string& path, uint64_t chunk_bytes)
    : path_(path), chunk_bytes_(chunk_bytes) {
  file_.open(path, std::ios::binary | std::ios::trunc);
  if (!file_) throw std::runtime_error("mcap: cannot write " + path);
  Out(std::string(kMagic, 8));
  std::string header;
  Str(header, "");  // profile: none of the well-known ones (our messages are JSON)
  Str(header, "frontel");
  Out(Record(kHeader, header));
}

McapWriter::~McapWriter() {
  if (!closed_) {
    try {
      Close();
    } catch (...) {
    }
  }
}

void McapWriter::Out(const std::string& bytes) {
  file_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  data_crc_ = Crc32(bytes.data(), bytes.size(), data_crc_);
  offset_ += bytes.size();
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  if (schemas_.size() >= 65535) throw std::invalid_argument("mcap: more than 65535 schemas");
  schemas_.push_back({name, encoding, data});
  schema_written_.push_back(false);
  return static_cast<uint16_t>(schemas_.size());
}

uint16_t McapWriter::AddChannel(uint16_t schema_id, const std::string& topic,
                                const std::string& message_encoding) {
  if (schema_id == 0 || schema_id > schemas_.size()) {
    throw std::invalid_argument("mcap: channel '" + topic + "' names unknown schema " +
                                std::to_string(schema_id));
  }
  if (channels_.size() >= 65535) throw std::invalid_argument("mcap: more than 65535 channels");
  channels_.push_back({schema_id, topic, message_encoding});
  channel_written_.push_back(false);
  return static_cast<uint16_t>(channels_.size() - 1);
}

void McapWriter::Write(uint16_t channel_id, uint64_t log_time_ns, const std::string& data) {
  if (closed_) throw std::invalid_argument("mcap: write after Close()");
  if (channel_id >= channels_.size()) {
    throw std::invalid_argument("mcap: message on unknown channel " + std::to_string(channel_id));
  }
  if (stats_.messages > 0 && log_time_ns < last_time_ns_) {
    throw std::invalid_argument("mcap: log time " + std::to_string(log_time_ns) +
                                " ns before the previous message's " + std::to_string(last_time_ns_));
  }
  last_time_ns_ = log_time_ns;
  // Schema and Channel go into the chunk before their first message, so a
  // reader of the chunk alone can decode it (and into the summary at Close).
  const ChannelRec& ch = channels_[channel_id];
  if (!schema_written_[ch.schema_id - 1]) {
    const SchemaRec& s = schemas_[ch.schema_id - 1];
    chunk_ += SchemaRecord(ch.schema_id, s.name, s.encoding, s.data);
    schema_written_[ch.schema_id - 1] = true;
  }
  if (!channel_written_[channel_id]) {
    chunk_ += ChannelRecord(channel_id, ch.schema_id, ch.topic, ch.encoding);
    channel_written_[channel_id] = true;
  }
  std::string c;
  U16(c, channel_id);
  U32(c, sequences_[channel_id]++);
  U64(c, log_time_ns);
  U64(c, log_time_ns);  // publish time: the message's own stamp is its log time here
  c += data;
  chunk_index_[channel_id].push_back({log_time_ns, chunk_.size()});
  chunk_ += Record(kMessage, c);
  if (!chunk_has_messages_) chunk_start_ns_ = log_time_ns;
  chunk_end_ns_ = log_time_ns;
  chunk_has_messages_ = true;
  if (stats_.messages == 0) stats_.start_ns = log_time_ns;
  stats_.end_ns = log_time_ns;
  ++stats_.messages;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= chunk_bytes_) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  std::string c;
  U64(c, chunk_has_messages_ ? chunk_start_ns_ : 0);
  U64(c, chunk_has_messages_ ? chunk_end_ns_ : 0);
  U64(c, chunk_.size());
  U32(c, Crc32(chunk_.data(), chunk_.size()));
  Str(c, "");  // no compression
  U64(c, chunk_.size());
  c += chunk_;
  ChunkIndex index{chunk_has_messages_ ? chunk_start_ns_ : 0,
                   chunk_has_messages_ ? chunk_end_ns_ : 0,
                   offset_,
                   0,
                   {},
                   0,
                   chunk_.size()};
  const std::string record = Record(kChunk, c);
  index.length = record.size();
  Out(record);
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    U16(m, channel);
    U32(m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [time, off] : entries) {
      U64(m, time);
      U64(m, off);
    }
    index.index_offsets[channel] = offset_;
    Out(Record(kMessageIndex, m));
  }
  index.index_length = offset_ - index_start;
  chunk_indexes_.push_back(index);
  ++stats_.chunks;
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void McapWriter::Close() {
  if (closed_) return;
  FlushChunk();
  closed_ = true;
  {
    std::string c;
    U32(c, data_crc_);  // CRC of everything before the Data End record
    Out(Record(kDataEnd, c));
  }
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  std::string summary;
  struct Group {
    uint8_t op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](uint8_t op, const std::string& records) {
    if (records.empty()) return;
    groups.push_back({op, summary_start + summary.size(), records.size()});
    summary += records;
  };
  std::string schemas, channels, chunk_indexes, statistics;
  for (size_t i = 0; i < schemas_.size(); ++i) {
    schemas +=
        SchemaRecord(static_cast<uint16_t>(i + 1), schemas_[i].name, schemas_[i].encoding, schemas_[i].data);
  }
  for (size_t i = 0; i < channels_.size(); ++i) {
    channels += ChannelRecord(static_cast<uint16_t>(i), channels_[i].schema_id, channels_[i].topic,
                              channels_[i].encoding);
  }
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::string c;
    U64(c, ci.start_ns);
    U64(c, ci.end_ns);
    U64(c, ci.offset);
    U64(c, ci.length);
    U32(c, static_cast<uint32_t>(ci.index_offsets.size() * 10));
    for (const auto& [channel, off] : ci.index_offsets) {
      U16(c, channel);
      U64(c, off);
    }
    U64(c, ci.index_length);
    Str(c, "");
    U64(c, ci.size);  // compressed size (= uncompressed: no compression)
    U64(c, ci.size);
    chunk_indexes += Record(kChunkIndex, c);
  }
  {
    std::string c;
    U64(c, stats_.messages);
    U16(c, static_cast<uint16_t>(schemas_.size()));
    U32(c, static_cast<uint32_t>(channels_.size()));
    U32(c, 0);  // attachments
    U32(c, 0);  // metadata
    U32(c, stats_.chunks);
    U64(c, stats_.start_ns);
    U64(c, stats_.end_ns);
    U32(c, static_cast<uint32_t>(channel_counts_.size() * 10));
    for (const auto& [channel, count] : channel_counts_) {
      U16(c, channel);
      U64(c, count);
    }
    statistics = Record(kStatistics, c);
  }
  group(kSchema, schemas);
  group(kChannel, channels);
  group(kChunkIndex, chunk_indexes);
  group(kStatistics, statistics);
  const uint64_t summary_offset_start = summary_start + summary.size();
  for (const Group& g : groups) {
    std::string c;
    U8(c, g.op);
    U64(c, g.start);
    U64(c, g.length);
    summary += Record(kSummaryOffset, c);
  }
  std::string footer;
  U8(footer, kFooter);
  U64(footer, 8 + 8 + 4);
  U64(footer, summary_start);
  U64(footer, groups.empty() ? 0 : summary_offset_start);
  summary_crc = Crc32(summary.data(), summary.size());
  summary_crc = Crc32(footer.data(), footer.size(), summary_crc);
  U32(footer, summary_crc);
  Out(summary);
  Out(footer);
  Out(std::string(kMagic, 8));
  file_.flush();
  if (!file_) throw std::runtime_error("mcap: error writing " + path_);
  file_.close();
  stats_.bytes = offset_;
}

}  // namespace frontel::foxglove
