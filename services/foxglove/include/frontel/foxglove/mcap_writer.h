#pragma once
// An MCAP writer (our own, from the MCAP format specification, version 0):
// magic, Header, Schema and Channel records, Messages in uncompressed Chunks
// each followed by its Message Index records, Data End, then the summary
// (Schemas, Channels, Chunk Indexes, Statistics), Summary Offsets and the
// Footer, with the CRC32s the format defines. Messages must come in
// non-decreasing log time for the index to be what readers expect (the
// writer does not sort; it throws on time going back). No LCM here.

#include <cstdint>
#include <fstream>
#include <map>
#include <string>
#include <vector>

namespace frontel::foxglove {

/// CRC-32 (ISO-HDLC: reflected 0xEDB88320, init and final xor 0xFFFFFFFF) of
/// `size` bytes, continuing from `crc` (0 to start).
uint32_t Crc32(const void* data, size_t size, uint32_t crc = 0);

struct McapStats {
  uint64_t messages = 0;
  uint32_t chunks = 0;
  uint64_t start_ns = 0, end_ns = 0;
  uint64_t bytes = 0;  ///< file size once closed
};

class McapWriter {
 public:
  /// Opens `path` and writes the magic and Header (profile "", library
  /// "frontel"); throws std::runtime_error if it cannot.
  McapWriter(const std::string& path, uint64_t chunk_bytes = 4 * 1024 * 1024);
  /// Close()s if not closed (errors there are swallowed: call Close()).
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Returns the schema id (1, 2, ...).
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Returns the channel id (0, 1, ...).
  uint16_t AddChannel(uint16_t schema_id, const std::string& topic, const std::string& message_encoding);
  /// Throws std::invalid_argument for an unknown channel or log time earlier
  /// than the previous message's.
  void Write(uint16_t channel_id, uint64_t log_time_ns, const std::string& data);
  /// Writes the last chunk, the summary and the footer; throws std::runtime_error on an I/O error.
  void Close();
  const McapStats& stats() const { return stats_; }

 private:
  struct SchemaRec {
    std::string name, encoding, data;
  };
  struct ChannelRec {
    uint16_t schema_id;
    std::string topic, encoding;
  };
  struct ChunkIndex {
    uint64_t start_ns, end_ns, offset, length;
    std::map<uint16_t, uint64_t> index_offsets;
    uint64_t index_length, size;
  };
  void FlushChunk();
  void Out(const std::string& bytes);

  std::string path_;
  std::ofstream file_;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  uint64_t chunk_bytes_;
  bool closed_ = false;
  std::vector<SchemaRec> schemas_;
  std::vector<ChannelRec> channels_;
  std::vector<bool> channel_written_;  // its Channel record is in the data section already
  std::vector<bool> schema_written_;
  std::string chunk_;  // records of the open chunk
  uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;  // channel -> (time, offset)
  std::vector<ChunkIndex> chunk_indexes_;
  std::map<uint16_t, uint64_t> channel_counts_;
  std::map<uint16_t, uint32_t> sequences_;
  McapStats stats_;
  uint64_t last_time_ns_ = 0;
};

}  // namespace frontel::foxglove
