#include "frontel/map_model/snapshot.h"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "frontel/common/byte_io.h"
#include "frontel/common/durable_file.h"
#include "frontel/common/hash.h"

namespace frontel::map {
namespace {

constexpr char kMagic[8] = {'F', 'R', 'N', 'T', 'L', 'M', 'A', 'P'};
constexpr uint32_t kFormat = 1;
constexpr size_t kHeaderBytes = 8 + 4 + 8 + 8;
constexpr char kPrefix[] = "snapshot-";
constexpr char kSuffix[] = ".fmap";

using Writer = ByteWriter;
using Reader = ByteReader<SnapshotError>;

}  // namespace

std::vector<uint8_t> EncodeSnapshot(const MapStore& store) {
  // The header's length and checksum are filled in once the body is written
  // behind it (one buffer, no copy of the body).
  Writer file;
  uint64_t magic = 0;
  std::memcpy(&magic, kMagic, sizeof(magic));
  file.Put(magic);
  file.Put(kFormat);
  file.Put(uint64_t{0});
  file.Put(uint64_t{0});
  file.Put(store.block_size_m());
  file.Put(store.version());
  file.Put(static_cast<uint32_t>(store.applied().size()));
  for (const AppliedDelta& a : store.applied()) {
    file.Put(static_cast<uint32_t>(a.source.size()));
    file.bytes.insert(file.bytes.end(), a.source.begin(), a.source.end());
    file.Put(a.delta_id);
    file.Put(a.version);
  }
  file.Put(static_cast<uint64_t>(store.blocks().size()));
  for (const auto& [key, block] : store.blocks()) {
    for (int32_t k : key) file.Put(k);
    file.Put(block.version);
    file.Put(block.checksum);
    file.Put(static_cast<uint32_t>(block.surfels.size()));
    file.Put(static_cast<uint32_t>(block.frontels.size()));
    AppendFloat32(block.surfels, file.bytes);
    AppendFloat32(block.frontels, file.bytes);
  }
  const uint64_t body_bytes = file.bytes.size() - kHeaderBytes;
  const uint64_t checksum = Fnv1a64(file.bytes.data() + kHeaderBytes, body_bytes);
  std::memcpy(file.bytes.data() + 12, &body_bytes, sizeof(body_bytes));
  std::memcpy(file.bytes.data() + 20, &checksum, sizeof(checksum));
  return std::move(file.bytes);
}

void WriteSnapshot(const MapStore& store, const std::string& path) {
  const std::vector<uint8_t> file = EncodeSnapshot(store);
  try {
    WriteFileDurably(path, {{file.data(), file.size()}});
  } catch (const std::runtime_error& e) {
    throw SnapshotError(e.what());
  }
}

MapStore ReadSnapshot(const std::string& path, size_t applied_history) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SnapshotError("cannot open");
  const std::vector<uint8_t> file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return DecodeSnapshot(file, applied_history);
}

MapStore DecodeSnapshot(const std::vector<uint8_t>& file, size_t applied_history) {
  if (file.size() < kHeaderBytes) throw SnapshotError("truncated header (" + std::to_string(file.size()) + " bytes)");
  if (!std::equal(std::begin(kMagic), std::end(kMagic), file.begin())) throw SnapshotError("not a frontel-map snapshot");
  Reader header(file.data() + 8, kHeaderBytes - 8, "snapshot header: ");
  const auto format = header.Get<uint32_t>();
  const auto body_bytes = header.Get<uint64_t>();
  const auto body_checksum = header.Get<uint64_t>();
  if (format != kFormat) throw SnapshotError("unknown format " + std::to_string(format));
  if (body_bytes != file.size() - kHeaderBytes) {
    throw SnapshotError("length " + std::to_string(file.size() - kHeaderBytes) + " bytes, header says " +
                        std::to_string(body_bytes) + " (truncated?)");
  }
  const uint8_t* body = file.data() + kHeaderBytes;
  if (Fnv1a64(body, body_bytes) != body_checksum) throw SnapshotError("checksum mismatch (corrupt)");

  Reader r(body, body_bytes, "snapshot body: ");
  const auto block_size_m = r.Get<double>();
  const auto version = r.Get<int64_t>();
  if (!(block_size_m >= 1e-3) || !(block_size_m <= 1e3) || version < 0) throw SnapshotError("bad block size or version");
  std::deque<AppliedDelta> applied;
  const auto num_applied = r.Get<uint32_t>();
  for (uint32_t i = 0; i < num_applied; ++i) {
    AppliedDelta a;
    const auto len = r.Get<uint32_t>();
    const uint8_t* s = r.Take(len);
    a.source.assign(reinterpret_cast<const char*>(s), len);
    a.delta_id = r.Get<int64_t>();
    a.version = r.Get<int64_t>();
    applied.push_back(std::move(a));
  }
  std::map<BlockKey, Block> blocks;
  const auto num_blocks = r.Get<uint64_t>();
  for (uint64_t i = 0; i < num_blocks; ++i) {
    BlockKey key;
    for (auto& k : key) k = r.Get<int32_t>();
    Block b;
    b.version = r.Get<int64_t>();
    b.checksum = r.Get<uint64_t>();
    const auto ns = r.Get<uint32_t>();
    const auto nf = r.Get<uint32_t>();
    const size_t element_bytes = (static_cast<size_t>(ns) + nf) * kFloat32ElementBytes;
    if (element_bytes > r.left()) throw SnapshotError("truncated block");
    try {
      auto all = DecodeElements(kLayoutFloat32, r.Take(element_bytes), element_bytes, ns + static_cast<size_t>(nf));
      b.surfels.assign(all.begin(), all.begin() + ns);
      b.frontels.assign(all.begin() + ns, all.end());
    } catch (const std::invalid_argument& e) {
      throw SnapshotError(std::string("bad element: ") + e.what());
    }
    blocks.emplace(key, std::move(b));
  }
  r.ExpectEnd();
  MapStore store(block_size_m, applied_history);
  try {
    store.Restore(version, std::move(blocks), std::move(applied));
  } catch (const std::invalid_argument& e) {
    throw SnapshotError(e.what());
  }
  return store;
}

SnapshotDirectory::SnapshotDirectory(std::string dir, int keep) : dir_(std::move(dir)), keep_(std::max(keep, 1)) {
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw SnapshotError("cannot create snapshot folder " + dir_ + ": " + ec.message());
}

std::vector<std::string> SnapshotDirectory::List() const {
  std::vector<std::string> paths;
  for (auto& [version, path] : ListWithVersions()) paths.push_back(std::move(path));
  return paths;
}

std::vector<std::pair<int64_t, std::string>> SnapshotDirectory::ListWithVersions() const {
  return ListVersionedFiles(dir_, kPrefix, kSuffix);
}

std::string VersionedFilePath(const std::string& dir, const std::string& prefix, int64_t version,
                              const std::string& suffix) {
  char digits[32];
  std::snprintf(digits, sizeof(digits), "%012lld", static_cast<long long>(version));
  return (std::filesystem::path(dir) / (prefix + digits + suffix)).string();
}

std::vector<std::pair<int64_t, std::string>> ListVersionedFiles(const std::string& dir, const std::string& prefix,
                                                                 const std::string& suffix) {
  std::vector<std::pair<int64_t, std::string>> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) != 0 || name.size() <= prefix.size() + suffix.size() ||
        name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
      continue;
    }
    const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit) || digits.size() > 18) continue;
    found.emplace_back(std::stoll(digits), entry.path().string());
  }
  std::sort(found.begin(), found.end(), std::greater<>());
  return found;
}

std::string SnapshotDirectory::Save(const MapStore& store) {
  const std::string path = VersionedFilePath(dir_, kPrefix, store.version(), kSuffix);
  WriteSnapshot(store, path);
  const auto all = List();
  for (size_t i = static_cast<size_t>(keep_); i < all.size(); ++i) {
    std::error_code ec;
    std::filesystem::remove(all[i], ec);
  }
  return path;
}

SnapshotDirectory::LoadResult SnapshotDirectory::LoadNewest(size_t applied_history) const {
  LoadResult result;
  for (const std::string& path : List()) {
    try {
      result.store = std::make_unique<MapStore>(ReadSnapshot(path, applied_history));
      result.path = path;
      return result;
    } catch (const SnapshotError& e) {
      result.rejected.push_back(path + ": " + e.what());
    }
  }
  return result;
}

}  // namespace frontel::map
