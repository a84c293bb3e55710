#include "frontel/map/delta_log.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "frontel/bus/map_codec.h"
#include "frontel/common/byte_io.h"
#include "frontel/common/durable_file.h"
#include "frontel/common/hash.h"
#include "frontel/map_model/snapshot.h"
#include "frontel/wire/wire_check.h"

namespace frontel::map {
namespace {

constexpr char kMagic[8] = {'F', 'R', 'N', 'T', 'L', 'D', 'L', 'G'};
constexpr uint32_t kFormat = 1;
constexpr size_t kHeaderBytes = 8 + 4 + 8;
constexpr size_t kRecordHeaderBytes = 8 + 8;
constexpr char kPrefix[] = "deltas-";
constexpr char kSuffix[] = ".flog";

std::string SystemError(const std::string& what, const std::string& path) {
  return what + " " + path + ": " + std::strerror(errno);
}

}  // namespace

std::string DeltaLogPath(const std::string& dir, int64_t base_version) {
  return VersionedFilePath(dir, kPrefix, base_version, kSuffix);
}

std::vector<std::pair<int64_t, std::string>> ListDeltaLogs(const std::string& dir) {
  auto found = ListVersionedFiles(dir, kPrefix, kSuffix);
  std::reverse(found.begin(), found.end());  // oldest first: the order of replay
  return found;
}

DeltaLogWriter::DeltaLogWriter(std::string path, int64_t base_version) : path_(std::move(path)) {
  fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd_ < 0) throw DeltaLogError(SystemError("cannot create", path_));
  ByteWriter header;
  uint64_t magic = 0;
  std::memcpy(&magic, kMagic, sizeof(magic));
  header.Put(magic);
  header.Put(kFormat);
  header.Put(base_version);
  try {
    Write(header.bytes.data(), header.bytes.size());
    Sync();
    // The new name reaches the disk too: a log that vanished in a crash
    // would lose the deltas the status already announced.
    if (!SyncFolderOf(path_)) throw DeltaLogError(SystemError("cannot sync the folder of", path_));
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

DeltaLogWriter::~DeltaLogWriter() {
  if (fd_ >= 0) ::close(fd_);
}

void DeltaLogWriter::Append(const std::vector<map_delta_t>& chunks) {
  ByteWriter record;
  record.Put(uint64_t{0});  // payload bytes and checksum, filled in below
  record.Put(uint64_t{0});
  record.Put(static_cast<uint32_t>(chunks.size()));
  for (const map_delta_t& chunk : chunks) {
    const int size = chunk.getEncodedSize();
    record.Put(static_cast<uint32_t>(size));
    const size_t at = record.bytes.size();
    record.bytes.resize(at + static_cast<size_t>(size));
    if (chunk.encode(record.bytes.data() + at, 0, size) != size) {
      throw DeltaLogError("cannot encode delta " + std::to_string(chunk.delta_id) + " for " + path_);
    }
  }
  const uint64_t payload = record.bytes.size() - kRecordHeaderBytes;
  const uint64_t checksum = Fnv1a64(record.bytes.data() + kRecordHeaderBytes, payload);
  std::memcpy(record.bytes.data(), &payload, sizeof(payload));
  std::memcpy(record.bytes.data() + 8, &checksum, sizeof(checksum));
  Write(record.bytes.data(), record.bytes.size());
  record_bytes_ += record.bytes.size();
}

void DeltaLogWriter::Write(const void* data, size_t size) {
  try {
    WriteAll(fd_, data, size, path_);
  } catch (const std::runtime_error& e) {
    throw DeltaLogError(e.what());
  }
}

void DeltaLogWriter::Sync() {
  while (::fdatasync(fd_) != 0) {
    if (errno != EINTR) throw DeltaLogError(SystemError("cannot sync", path_));
  }
}

DeltaLogContents DecodeDeltaLog(const std::vector<uint8_t>& file) {
  DeltaLogContents log;
  ByteReader<DeltaLogError> header(file.data(), std::min(file.size(), kHeaderBytes), "delta log header: ");
  const auto magic = header.Get<uint64_t>();
  if (std::memcmp(&magic, kMagic, sizeof(magic)) != 0) throw DeltaLogError("not a delta log (bad magic)");
  const auto format = header.Get<uint32_t>();
  if (format != kFormat) throw DeltaLogError("delta log format " + std::to_string(format) + ", not " + std::to_string(kFormat));
  log.base_version = header.Get<int64_t>();
  size_t at = kHeaderBytes;
  while (at < file.size()) {
    const std::string record = "record " + std::to_string(log.deltas.size()) + ": ";
    if (file.size() - at < kRecordHeaderBytes) {
      log.stopped = record + "cut short in its header";
      return log;
    }
    uint64_t payload = 0, checksum = 0;
    std::memcpy(&payload, file.data() + at, sizeof(payload));
    std::memcpy(&checksum, file.data() + at + 8, sizeof(checksum));
    at += kRecordHeaderBytes;
    if (payload > file.size() - at) {
      log.stopped = record + "cut short (" + std::to_string(payload) + " bytes claimed, " +
                    std::to_string(file.size() - at) + " left)";
      return log;
    }
    if (Fnv1a64(file.data() + at, payload) != checksum) {
      log.stopped = record + "checksum mismatch";
      return log;
    }
    std::vector<map_delta_t> chunks;
    try {
      ByteReader<DeltaLogError> r(file.data() + at, payload, record);
      const uint32_t count = r.Count(4);
      for (uint32_t i = 0; i < count; ++i) {  // grown chunk by chunk, not to the claimed count
        const uint32_t size = r.Count(1);
        const uint8_t* bytes = r.Take(size);
        std::string why;
        map_delta_t& chunk = chunks.emplace_back();
        if (!wire::CheckEncoded<map_delta_t>(bytes, size, &why) ||
            chunk.decode(bytes, 0, static_cast<int>(size)) != static_cast<int>(size)) {
          throw DeltaLogError(record + "chunk " + std::to_string(i) + " does not decode as MAP_DELTA" +
                              (why.empty() ? "" : ": " + why));
        }
      }
      r.ExpectEnd();
    } catch (const DeltaLogError& e) {
      log.stopped = e.what();
      return log;
    }
    at += payload;
    log.deltas.push_back(std::move(chunks));
  }
  return log;
}

DeltaLogContents ReadDeltaLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw DeltaLogError("cannot open");
  const std::vector<uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return DecodeDeltaLog(file);
}

LoadedMap LoadMapDirectory(const std::string& dir, double block_size_m, size_t applied_history) {
  LoadedMap out;
  auto loaded = SnapshotDirectory(dir, 1).LoadNewest(applied_history);
  out.rejected = std::move(loaded.rejected);
  out.snapshot = loaded.path;
  out.store = loaded.store ? std::move(loaded.store) : std::make_unique<MapStore>(block_size_m, applied_history);
  // Logs older than the snapshot hold only deltas it has. After a fallback to
  // an older snapshot, its log and the newer ones follow it in order.
  const int64_t base = out.store->version();
  for (const auto& [version, path] : ListDeltaLogs(dir)) {
    if (version < base) continue;
    // A log that stops early ends the replay: what follows would apply
    // across the gap (the producers re-send what MAP_STATUS no longer lists).
    DeltaLogContents log;
    try {
      log = ReadDeltaLog(path);
    } catch (const DeltaLogError& e) {
      out.log_problems.push_back(path + ": " + e.what());
      break;
    }
    for (size_t i = 0; i < log.deltas.size(); ++i) {
      try {
        if (out.store->Apply(DecodeDelta(log.deltas[i])).applied) ++out.deltas_replayed;
      } catch (const std::exception& e) {
        log.stopped = "record " + std::to_string(i) + " does not apply: " + e.what();
        break;
      }
    }
    if (!log.stopped.empty()) {
      out.log_problems.push_back(path + ": " + log.stopped);
      break;
    }
  }
  return out;
}

}  // namespace frontel::map
