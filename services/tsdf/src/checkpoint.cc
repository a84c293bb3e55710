#include "frontel/tsdf/checkpoint.h"

#include <zstd.h>

#include <algorithm>
#include <memory>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <type_traits>

#include "frontel/common/durable_file.h"
#include "parallel.h"

namespace frontel::tsdf {

namespace internal {

// The private state the checkpoint saves and restores, in one place.
struct CheckpointAccess {
  /// The voxels of block b = (bz * nb + by) * nb + bx (the storage is a ring).
  static const Voxel* block(const TsdfVolume& v, size_t b) { return &v.voxels_[v.StorageBlock(b) * TsdfVolume::kBlockVoxels]; }
  static const std::vector<uint8_t>& touched(const TsdfVolume& v) { return v.touched_; }
  static void ResetAt(TsdfVolume& v, const Eigen::Vector3i& origin_k) {
    v.Reset();
    v.origin_k_ = origin_k;
  }
  static void PutBlock(TsdfVolume& v, size_t b, const void* raw, bool touched) {
    std::memcpy(v.MutableBlock(b), raw, TsdfVolume::kBlockVoxels * sizeof(Voxel));
    v.touched_[b] = touched ? 1 : 0;
    v.kinds_[b] = TsdfVolume::kStaleKind;
  }
  static TsdfVolume& volume(TsdfFusion& f) { return f.volume_; }
  static EmptyOctree& omega(TsdfFusion& f) { return f.omega_; }
  static TsdfPointCloud& cloud(TsdfFusion& f) { return f.cloud_; }
  static map::ElementMap& store(TsdfFusion& f) { return f.store_; }
};

}  // namespace internal

namespace {

namespace fs = std::filesystem;
using Access = internal::CheckpointAccess;
using Key = TsdfCheckpointer::Key;
using Clock = std::chrono::steady_clock;

constexpr char kMagic[8] = {'F', 'R', 'N', 'T', 'L', 'T', 'S', 'D'};
// Format 2: Σ/Φ by map block of the fusion's element map (float32 elements)
// and the block edge in the body; format 1 held them in 32³-voxel buckets as
// (voxel index, normal) and is refused by name (a restart from one starts empty).
constexpr uint32_t kFormat = 2;
constexpr uint32_t kKindFull = 1, kKindIncremental = 2;
constexpr size_t kHeaderBytes = 8 + 4 + 4 + 8 * 6;
constexpr size_t kKeyBytes = 1 + 4 * 4;
constexpr size_t kStageBytes = size_t{1} << 20;
// Ω is EmptyOctree(16) in TsdfFusion: indices in [-2^15, 2^15).
constexpr int kOmegaDepth = 16;
constexpr int kOmegaHalf = 1 << (kOmegaDepth - 1);

// Item kinds.
constexpr uint8_t kVolumeBlock = 1;  // key: global block index; payload: 512 voxels
constexpr uint8_t kOmegaLeaf = 2;    // key: origin, edge; payload: u16 w or 512 u16 (a brick)
constexpr uint8_t kCloudBrick = 3;   // key: global 8^3 brick; payload: (u16 index, i16 v, u16 w)...
constexpr uint8_t kSurfels = 4;      // key: map block (i, j, k, 0); payload: float32 elements in position order
constexpr uint8_t kFrontels = 5;

constexpr size_t kBlockBytes = TsdfVolume::kBlockVoxels * sizeof(Voxel);
constexpr size_t kCloudEntryBytes = 6;
static_assert(sizeof(Voxel) == 4 && std::is_trivially_copyable_v<Voxel>, "voxels are written raw");

void EncodeElements(const std::vector<map::Element>& elements, std::vector<uint8_t>* out) {
  out->clear();
  map::AppendFloat32(elements, *out);
}

// A checkpoint file that is not used: the folder's state as of the one before it stands.
class Refused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

inline uint64_t Rotl(uint64_t x, int r) { return (x << r) | (x >> (64 - r)); }
constexpr uint64_t kM1 = 0x9E3779B97F4A7C15ull, kM2 = 0xBF58476D1CE4E5B9ull, kM3 = 0x94D049BB133111EBull;
inline uint64_t Avalanche(uint64_t x) {
  x ^= x >> 30;
  x *= kM2;
  x ^= x >> 27;
  x *= kM3;
  return x ^ (x >> 31);
}
// Bijective in both acc and w; the rotation carries high bits down.
inline uint64_t Lane(uint64_t acc, uint64_t w) { return Rotl(acc + w * kM2, 31) * kM1; }


Key MakeKey(uint8_t kind, int32_t a, int32_t b, int32_t c, int32_t d) {
  Key key;
  key.kind = kind;
  key.k[0] = a;
  key.k[1] = b;
  key.k[2] = c;
  key.k[3] = d;
  return key;
}
Key BlockItemKey(uint8_t kind, const map::BlockKey& block) { return MakeKey(kind, block[0], block[1], block[2], 0); }
map::BlockKey BlockOfKey(const Key& key) { return {key.k[0], key.k[1], key.k[2]}; }
bool KeyLess(const Key& a, const Key& b) {
  if (a.kind != b.kind) return a.kind < b.kind;
  return std::lexicographical_compare(a.k, a.k + 4, b.k, b.k + 4);
}

template <class T>
void Append(std::vector<uint8_t>& out, T v) {
  const size_t at = out.size();
  out.resize(at + sizeof(T));
  std::memcpy(out.data() + at, &v, sizeof(T));
}

// Streams the body through zstd into memory.
class Compressor {
 public:
  explicit Compressor(int level) : ctx_(ZSTD_createCCtx()) {
    if (!ctx_) throw CheckpointError("zstd: cannot create a compression context");
    ZSTD_CCtx_setParameter(ctx_, ZSTD_c_compressionLevel, level);
    // Two workers where the library has them (Debian's does); one otherwise.
    ZSTD_CCtx_setParameter(ctx_, ZSTD_c_nbWorkers, 2);
    stage_.reserve(kStageBytes);
  }
  ~Compressor() { ZSTD_freeCCtx(ctx_); }
  template <class T>
  void Put(T v) {
    Bytes(&v, sizeof(T));
  }
  void PutKey(const Key& key) {
    Put(key.kind);
    for (int32_t k : key.k) Put(k);
  }
  void Bytes(const void* data, size_t n) {
    raw_ += n;
    const auto* p = static_cast<const uint8_t*>(data);
    while (n > 0) {
      const size_t take = std::min(n, kStageBytes - stage_.size());
      stage_.insert(stage_.end(), p, p + take);
      p += take;
      n -= take;
      if (stage_.size() == kStageBytes) Flush(ZSTD_e_continue);
    }
  }
  std::vector<uint8_t> Finish() {
    Flush(ZSTD_e_end);
    return std::move(out_);
  }
  uint64_t raw_bytes() const { return raw_; }

 private:
  void Flush(ZSTD_EndDirective mode) {
    ZSTD_inBuffer in{stage_.data(), stage_.size(), 0};
    for (;;) {
      const size_t at = out_.size();
      out_.resize(at + ZSTD_CStreamOutSize());
      ZSTD_outBuffer out{out_.data() + at, out_.size() - at, 0};
      const size_t left = ZSTD_compressStream2(ctx_, &out, &in, mode);
      out_.resize(at + out.pos);
      if (ZSTD_isError(left)) throw CheckpointError(std::string("zstd: ") + ZSTD_getErrorName(left));
      if (mode == ZSTD_e_end ? left == 0 : in.pos == in.size) break;
    }
    stage_.clear();
  }
  ZSTD_CCtx* ctx_;
  std::vector<uint8_t> stage_;
  std::vector<uint8_t> out_;
  uint64_t raw_ = 0;
};

// Reads the zstd body back, never past the raw size the header claims.
class Decompressor {
 public:
  Decompressor(const uint8_t* data, size_t size, uint64_t raw_bytes)
      : ctx_(ZSTD_createDCtx()),
        in_{data, size, 0},
        left_(raw_bytes),
        // One byte more than the body (an excess still shows in ExpectEnd)
        // up to kStageBytes, uninitialised: a small checkpoint needs no
        // zeroed 1 MB stage (that was most of the fuzz target's time).
        stage_size_(static_cast<size_t>(std::min<uint64_t>(raw_bytes, kStageBytes - 1) + 1)),
        stage_(new uint8_t[stage_size_]) {
    if (!ctx_) throw CheckpointError("zstd: cannot create a decompression context");
  }
  ~Decompressor() { ZSTD_freeDCtx(ctx_); }
  template <class T>
  T Get() {
    T v;
    Bytes(&v, sizeof(T));
    return v;
  }
  Key GetKey() {
    Key key;
    key.kind = Get<uint8_t>();
    for (int32_t& k : key.k) k = Get<int32_t>();
    return key;
  }
  void Bytes(void* dst, size_t n) {
    if (n > left_) throw Refused("body shorter than its counts claim");
    left_ -= n;
    auto* p = static_cast<uint8_t*>(dst);
    while (n > 0) {
      if (at_ == have_) Refill();
      const size_t take = std::min(n, have_ - at_);
      std::memcpy(p, stage_.get() + at_, take);
      at_ += take;
      p += take;
      n -= take;
    }
  }
  /// Raw bytes still to come.
  uint64_t left() const { return left_; }
  /// Throws unless the body ended exactly where its raw size says.
  void ExpectEnd() {
    if (left_ != 0 || at_ != have_) throw Refused("body longer than its counts");
  }

 private:
  void Refill() {
    ZSTD_outBuffer out{stage_.get(), stage_size_, 0};
    while (out.pos == 0) {
      if (in_.pos == in_.size) throw Refused("compressed body ends early");
      const size_t r = ZSTD_decompressStream(ctx_, &out, &in_);
      if (ZSTD_isError(r)) throw Refused(std::string("zstd: ") + ZSTD_getErrorName(r));
    }
    at_ = 0;
    have_ = out.pos;
  }
  ZSTD_DCtx* ctx_;
  ZSTD_inBuffer in_;
  uint64_t left_;
  size_t stage_size_;
  std::unique_ptr<uint8_t[]> stage_;
  size_t at_ = 0, have_ = 0;
};

struct FileName {
  uint64_t seq = 0;
  bool full = false;
  std::string path;
};

bool ParseName(const fs::path& p, FileName* out) {
  const std::string name = p.filename().string();
  unsigned long long seq = 0;
  char kind[8] = {0};
  int consumed = 0;
  if (std::sscanf(name.c_str(), "tsdf-%12llu.%4[a-z].ckpt%n", &seq, kind, &consumed) != 2) return false;
  if (consumed != static_cast<int>(name.size())) return false;
  const std::string k = kind;
  if (k != "full" && k != "incr") return false;
  out->seq = seq;
  out->full = k == "full";
  out->path = p.string();
  return true;
}

std::string NameFor(uint64_t seq, bool full) {
  char name[64];
  std::snprintf(name, sizeof(name), "tsdf-%012llu.%s.ckpt", static_cast<unsigned long long>(seq),
                full ? "full" : "incr");
  return name;
}


struct Header {
  uint32_t kind = 0;
  uint64_t seq = 0, base_seq = 0, raw_bytes = 0, body_bytes = 0, body_hash = 0;
};

std::vector<uint8_t> EncodeHeader(const Header& h) {
  std::vector<uint8_t> out(std::begin(kMagic), std::end(kMagic));
  Append(out, kFormat);
  Append(out, h.kind);
  Append(out, h.seq);
  Append(out, h.base_seq);
  Append(out, h.raw_bytes);
  Append(out, h.body_bytes);
  Append(out, h.body_hash);
  Append(out, CheckpointHash(out.data(), out.size(), 1));
  return out;
}

// Reads a file and checks its header and body hash; the body stays compressed.
struct CheckedFile {
  Header header;
  std::vector<uint8_t> bytes;
  const uint8_t* body() const { return bytes.data() + kHeaderBytes; }
};

CheckedFile ReadChecked(const std::string& path) {
  CheckedFile f;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Refused("cannot open");
  f.bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  if (f.bytes.size() < kHeaderBytes)
    throw Refused("truncated header (" + std::to_string(f.bytes.size()) + " bytes)");
  if (!std::equal(std::begin(kMagic), std::end(kMagic), f.bytes.begin()))
    throw Refused("not a frontel-tsdf checkpoint");
  auto get = [&](size_t at, auto v) {
    std::memcpy(&v, f.bytes.data() + at, sizeof(v));
    return v;
  };
  const uint32_t format = get(8, uint32_t{});
  if (format != kFormat)
    throw Refused("format " + std::to_string(format) + ", this build reads format " + std::to_string(kFormat) +
                  (format == 1 ? " only (format 1 held Σ/Φ in voxel buckets, before they moved into map blocks)"
                               : ""));
  if (get(kHeaderBytes - 8, uint64_t{}) != CheckpointHash(f.bytes.data(), kHeaderBytes - 8, 1))
    throw Refused("header checksum mismatch");
  f.header.kind = get(12, uint32_t{});
  f.header.seq = get(16, uint64_t{});
  f.header.base_seq = get(24, uint64_t{});
  f.header.raw_bytes = get(32, uint64_t{});
  f.header.body_bytes = get(40, uint64_t{});
  f.header.body_hash = get(48, uint64_t{});
  if (f.header.kind != kKindFull && f.header.kind != kKindIncremental)
    throw Refused("unknown checkpoint kind");
  if (f.header.body_bytes != f.bytes.size() - kHeaderBytes)
    throw Refused("truncated: the header claims " + std::to_string(f.header.body_bytes) +
                  " body bytes, the file has " + std::to_string(f.bytes.size() - kHeaderBytes));
  if (CheckpointHash(f.body(), f.header.body_bytes, 2) != f.header.body_hash)
    throw Refused("body checksum mismatch");
  return f;
}


// Applies one checked file to `fusion`. Throws Refused before touching it (bad
// params), CheckpointError after (the caller starts from a new fusion).
void Apply(const CheckedFile& file, TsdfFusion& fusion, std::vector<uint8_t>* service_state) {
  Decompressor in(file.body(), file.header.body_bytes, file.header.raw_bytes);
  TsdfVolume& volume = Access::volume(fusion);
  const VolumeParams& p = volume.params();
  const auto resolution = in.Get<uint32_t>();
  const auto voxel_m = in.Get<double>();
  const auto truncation_m = in.Get<double>();
  const auto max_weight = in.Get<int32_t>();
  const auto element_block_m = in.Get<double>();
  const double store_block_m = Access::store(fusion).block_size_m();
  if (element_block_m != store_block_m) {
    throw Refused("written with Σ/Φ in blocks of " + std::to_string(element_block_m) +
                  " m; this tsdf holds them in blocks of " + std::to_string(store_block_m) +
                  " m (delta_block_size_m)");
  }
  if (static_cast<int>(resolution) != p.resolution || voxel_m != p.voxel_m ||
      truncation_m != p.truncation_m || max_weight != p.max_weight) {
    throw Refused("written for a volume of " + std::to_string(resolution) + " voxels of " +
                  std::to_string(voxel_m) + " m (truncation " + std::to_string(truncation_m) +
                  " m, max weight " + std::to_string(max_weight) + "); the config has " +
                  std::to_string(p.resolution) + " of " + std::to_string(p.voxel_m) + " m (" +
                  std::to_string(p.truncation_m) + " m, " + std::to_string(p.max_weight) + ")");
  }
  Eigen::Vector3i origin;
  for (int i = 0; i < 3; ++i) origin[i] = in.Get<int32_t>();
  const int n = volume.resolution();
  // origin > kOmegaHalf - n, not origin + n > kOmegaHalf: origin may be near INT_MAX.
  if ((origin.array() < -kOmegaHalf).any() || (origin.array() > kOmegaHalf - n).any() ||
      (origin.array().unaryExpr([](int v) { return v % kBlockEdge; }) != 0).any())
    throw Refused("volume origin out of range or not block-aligned");
  const uint64_t service_bytes = in.Get<uint64_t>();
  if (service_bytes > in.left()) throw Refused("service state longer than the body");
  std::vector<uint8_t> service(service_bytes);
  in.Bytes(service.data(), service.size());

  // From here on the fusion changes.
  const bool full = file.header.kind == kKindFull;
  EmptyOctree& omega = Access::omega(fusion);
  auto& cloud = Access::cloud(fusion);
  if (full) {
    Access::ResetAt(volume, origin);
    omega = EmptyOctree(kOmegaDepth);
    cloud.Clear();
    Access::store(fusion).Clear();
  } else if (origin != volume.origin_k()) {
    volume.Move(origin);
  }
  const int nb = volume.blocks_per_edge();
  const Eigen::Vector3i origin_b = origin / kBlockEdge;
  auto block_index = [&](const Key& key) -> size_t {
    // In 64 bits: a key near the integer limits less the origin overflows int.
    int64_t b[3];
    for (int i = 0; i < 3; ++i) {
      b[i] = int64_t{key.k[i]} - origin_b[i];
      if (b[i] < 0 || b[i] >= nb) throw CheckpointError("volume block outside the volume");
    }
    if (key.k[3] != 0) throw CheckpointError("volume block outside the volume");
    return (static_cast<size_t>(b[2]) * nb + static_cast<size_t>(b[1])) * nb + static_cast<size_t>(b[0]);
  };
  auto leaf_box = [&](const Key& key, Eigen::Vector3i* lo, Eigen::Vector3i* hi) {
    const int edge = key.k[3];
    const Eigen::Vector3i o(key.k[0], key.k[1], key.k[2]);
    if (edge < EmptyOctree::kBrickEdge || edge > 2 * kOmegaHalf || (edge & (edge - 1)) != 0 ||
        // o > kOmegaHalf - edge, not o + edge > kOmegaHalf: o may be near INT_MAX.
        (o.array() < -kOmegaHalf).any() || (o.array() > kOmegaHalf - edge).any() ||
        ((o.array() + kOmegaHalf).unaryExpr([edge](int v) { return v % edge; }) != 0).any())
      throw CheckpointError("Ω leaf with a bad origin or edge");
    *lo = o;
    *hi = o + Eigen::Vector3i::Constant(edge - 1);
  };
  // A cloud brick's index (its voxels' floor(k / 8)). The cloud holds what
  // left the volume, whose origin stays inside Ω's range, so its bricks do
  // too (and a brick's voxel indices cannot overflow).
  auto cloud_brick = [&](const Key& key) -> Eigen::Vector3i {
    constexpr int kBricksHalf = kOmegaHalf / kBlockEdge;
    for (int i = 0; i < 3; ++i)
      if (key.k[i] < -kBricksHalf || key.k[i] >= kBricksHalf || key.k[3] != 0)
        throw CheckpointError("point cloud brick out of range");
    return Eigen::Vector3i(key.k[0], key.k[1], key.k[2]);
  };
  static const std::vector<Voxel> kZeroBlock(TsdfVolume::kBlockVoxels);
  // One kind of one element block set (empty: gone), the other kept.
  map::ElementMap& store = Access::store(fusion);
  auto set_part = [&](const Key& key, std::vector<map::Element> elements) {
    if (key.k[3] != 0) throw CheckpointError("element block key with a fourth index");
    const map::BlockKey block = BlockOfKey(key);
    map::BlockElements next;
    if (const auto it = store.blocks().find(block); it != store.blocks().end()) next = it->second;
    (key.kind == kFrontels ? next.frontels : next.surfels) = std::move(elements);
    try {
      store.SetBlock(block, std::move(next));
    } catch (const std::invalid_argument& e) {
      throw CheckpointError(std::string("element block: ") + e.what());
    }
  };

  const uint64_t deletes = in.Get<uint64_t>();
  if (deletes > in.left() / kKeyBytes) throw CheckpointError("more deletions than the body holds");
  for (uint64_t i = 0; i < deletes; ++i) {
    const Key key = in.GetKey();
    switch (key.kind) {
      case kVolumeBlock:
        Access::PutBlock(volume, block_index(key), kZeroBlock.data(), false);
        break;
      case kOmegaLeaf: {
        Eigen::Vector3i lo, hi;
        leaf_box(key, &lo, &hi);
        omega.ClearBox(lo, hi);
        break;
      }
      case kCloudBrick:
        cloud.EraseBrick(cloud_brick(key));
        break;
      case kSurfels:
      case kFrontels:
        set_part(key, {});
        break;
      default:
        throw CheckpointError("unknown item kind " + std::to_string(key.kind));
    }
  }
  const uint64_t puts = in.Get<uint64_t>();
  if (puts > in.left() / (kKeyBytes + 4)) throw CheckpointError("more items than the body holds");
  std::vector<uint8_t> payload;
  for (uint64_t i = 0; i < puts; ++i) {
    const Key key = in.GetKey();
    const uint32_t bytes = in.Get<uint32_t>();
    if (bytes > in.left()) throw CheckpointError("item longer than the body");
    payload.resize(bytes);
    in.Bytes(payload.data(), bytes);
    switch (key.kind) {
      case kVolumeBlock:
        if (bytes != kBlockBytes)
          throw CheckpointError("volume block of " + std::to_string(bytes) + " bytes");
        Access::PutBlock(volume, block_index(key), payload.data(), true);
        break;
      case kOmegaLeaf: {
        Eigen::Vector3i lo, hi;
        leaf_box(key, &lo, &hi);
        if (bytes == sizeof(uint16_t)) {
          uint16_t w;
          std::memcpy(&w, payload.data(), sizeof(w));
          omega.FillBox(lo, hi, w);
        } else if (bytes == EmptyOctree::kBrickVoxels * sizeof(uint16_t) &&
                   key.k[3] == EmptyOctree::kBrickEdge) {
          std::array<uint16_t, EmptyOctree::kBrickVoxels> w;
          std::memcpy(w.data(), payload.data(), bytes);
          omega.SetBrick(lo, w);
        } else {
          throw CheckpointError("Ω leaf of " + std::to_string(bytes) + " bytes");
        }
        break;
      }
      case kCloudBrick: {
        if (bytes % kCloudEntryBytes != 0 || bytes > TsdfVolume::kBlockVoxels * kCloudEntryBytes)
          throw CheckpointError("point cloud brick of " + std::to_string(bytes) + " bytes");
        const Eigen::Vector3i brick = cloud_brick(key);
        if (!full) cloud.EraseBrick(brick);
        TsdfPointCloud::Brick entries(bytes / kCloudEntryBytes);
        for (size_t i = 0; i < entries.size(); ++i) {
          std::memcpy(&entries[i].local, payload.data() + i * kCloudEntryBytes, 2);
          std::memcpy(&entries[i].voxel, payload.data() + i * kCloudEntryBytes + 2, 4);
          if (entries[i].local >= TsdfVolume::kBlockVoxels)
            throw CheckpointError("point cloud voxel index out of its brick");
        }
        cloud.Merge(brick, std::move(entries));
        break;
      }
      case kSurfels:
      case kFrontels: {
        if (bytes % map::kFloat32ElementBytes != 0 || bytes == 0)
          throw CheckpointError("element block of " + std::to_string(bytes) + " bytes");
        try {
          set_part(key, map::DecodeElements(map::kLayoutFloat32, payload.data(), bytes,
                                            bytes / map::kFloat32ElementBytes));
        } catch (const std::invalid_argument& e) {
          throw CheckpointError(std::string("element block: ") + e.what());
        }
        break;
      }
      default:
        throw CheckpointError("unknown item kind " + std::to_string(key.kind));
    }
  }
  try {
    in.ExpectEnd();
  } catch (const Refused& e) {
    throw CheckpointError(e.what());
  }
  volume.UpdateBlockKinds();
  *service_state = std::move(service);
}

}  // namespace

uint64_t CheckpointHash(const void* data, size_t size, uint64_t seed) {
  const auto* p = static_cast<const uint8_t*>(data);
  uint64_t a = seed + kM1, b = seed ^ kM2, c = seed + kM3, d = ~seed;
  size_t i = 0;
  for (; i + 32 <= size; i += 32) {
    uint64_t w[4];
    std::memcpy(w, p + i, 32);
    a = Lane(a, w[0]);
    b = Lane(b, w[1]);
    c = Lane(c, w[2]);
    d = Lane(d, w[3]);
  }
  uint64_t h = Avalanche(a) ^ Rotl(Avalanche(b), 16) ^ Rotl(Avalanche(c), 32) ^ Rotl(Avalanche(d), 48) ^
               (static_cast<uint64_t>(size) * kM3);
  for (; i + 8 <= size; i += 8) {
    uint64_t w;
    std::memcpy(&w, p + i, 8);
    h = Lane(h, w);
  }
  for (; i < size; ++i) h = Lane(h, p[i] | 0x100u);
  return Avalanche(h);
}

TsdfCheckpointer::TsdfCheckpointer(const CheckpointParams& params) : params_(params) {
  const std::string where = "services.frontel-tsdf.checkpoint";
  if (params_.dir.empty())
    throw std::invalid_argument(where + ".dir: empty (no checkpoints: make no checkpointer)");
  if (!(params_.period_s > 0)) throw std::invalid_argument(where + ".period_s: must be > 0");
  if (!(params_.full_ratio >= 0.1 && params_.full_ratio <= 100))
    throw std::invalid_argument(where + ".full_ratio: must be in [0.1, 100]");
  if (params_.compression_level < 1 || params_.compression_level > 19)
    throw std::invalid_argument(where + ".compression_level: must be in [1, 19]");
  std::error_code ec;
  fs::create_directories(params_.dir, ec);
  if (!fs::is_directory(params_.dir))
    throw std::invalid_argument(where + ".dir: cannot make folder '" + params_.dir + "'" +
                                (ec ? ": " + ec.message() : std::string()));
  if (::access(params_.dir.c_str(), W_OK) != 0)
    throw std::invalid_argument(where + ".dir: folder '" + params_.dir + "' is not writable");
  for (const std::string& path : List()) {
    FileName name;
    if (ParseName(path, &name)) next_seq_ = std::max(next_seq_, name.seq + 1);
  }
}

TsdfCheckpointer::~TsdfCheckpointer() = default;

std::vector<std::string> TsdfCheckpointer::List() const {
  std::vector<FileName> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(params_.dir, ec)) {
    FileName name;
    if (entry.is_regular_file() && ParseName(entry.path(), &name)) names.push_back(name);
  }
  std::sort(names.begin(), names.end(), [](const FileName& a, const FileName& b) { return a.seq < b.seq; });
  std::vector<std::string> paths;
  for (const auto& n : names) paths.push_back(n.path);
  return paths;
}

struct TsdfCheckpointer::ScanResult {
  ItemHashes inside;   // volume blocks, Σ/Φ
  ItemHashes outside;  // Ω leaves, cloud bricks (when outside_scanned)
  bool outside_scanned = false;
  // The outside items' payloads, in outside's order, valid until the fusion
  // changes (Write uses them at once): a brick's weights where Ω keeps them,
  // a uniform leaf's weight (held here), the cloud bricks' entries where the
  // cloud keeps them.
  struct Payload {
    const uint8_t* data;  // nullptr: the uniform weight below
    uint32_t size;
    uint16_t weight;
    const uint8_t* bytes() const { return data ? data : reinterpret_cast<const uint8_t*>(&weight); }
  };
  std::vector<Payload> payloads;
};

namespace {

bool ItemLess(const std::pair<TsdfCheckpointer::Key, uint64_t>& a,
              const std::pair<TsdfCheckpointer::Key, uint64_t>& b) {
  return KeyLess(a.first, b.first);
}

}  // namespace

TsdfCheckpointer::ScanResult TsdfCheckpointer::Scan(const TsdfFusion& fusion, bool rescan_outside) const {
  ScanResult out;
  const TsdfVolume& volume = fusion.volume();
  const int nb = volume.blocks_per_edge();
  if ((volume.origin_k().array().unaryExpr([](int v) { return v % kBlockEdge; }) != 0).any())
    throw CheckpointError("volume origin is not block-aligned");
  const Eigen::Vector3i origin_b = volume.origin_k() / kBlockEdge;
  const auto& touched = Access::touched(volume);
  const int64_t blocks = static_cast<int64_t>(nb) * nb * nb;
  std::vector<uint64_t> hashes(static_cast<size_t>(blocks), 0);
  internal::ParallelFor(blocks, 512, volume.threads(), [&](int64_t b0, int64_t b1, int) {
    for (int64_t b = b0; b < b1; ++b)
      if (touched[b])
        hashes[b] = CheckpointHash(Access::block(volume, static_cast<size_t>(b)), kBlockBytes);
  });
  out.inside.reserve(static_cast<size_t>(blocks) / 2 + 1024);
  for (int64_t b = 0; b < blocks; ++b) {
    if (!touched[b]) continue;
    const int bx = static_cast<int>(b % nb), by = static_cast<int>((b / nb) % nb),
              bz = static_cast<int>(b / nb / nb);
    out.inside.emplace_back(MakeKey(kVolumeBlock, origin_b.x() + bx, origin_b.y() + by, origin_b.z() + bz, 0),
                            hashes[b]);
  }

  if (rescan_outside) {
    out.outside_scanned = true;
    // Ω over the threads in thin slabs along x (its leaves cluster where the
    // task was), each leaf listed by the slab holding its origin; bricks are
    // read where Ω keeps them.
    constexpr int kSlabs = 2048, kSlabEdge = 2 * kOmegaHalf / kSlabs;
    struct Leaf {
      Key key;
      uint64_t hash;
      ScanResult::Payload payload;
    };
    std::vector<std::vector<Leaf>> slabs(kSlabs);
    internal::ParallelFor(kSlabs, 8, volume.threads(), [&](int64_t s0, int64_t s1, int) {
      for (int64_t s = s0; s < s1; ++s) {
        const int x0 = -kOmegaHalf + static_cast<int>(s) * kSlabEdge;
        const Eigen::Vector3i lo(x0, -kOmegaHalf, -kOmegaHalf), hi(x0 + kSlabEdge - 1, kOmegaHalf - 1, kOmegaHalf - 1);
        std::vector<Leaf>& leaves = slabs[static_cast<size_t>(s)];
        fusion.omega().ForEachLeafInBox(
            lo, hi, [&](const Eigen::Vector3i& o, int edge, uint16_t w, const uint16_t* brick) {
              if (o.x() < x0) return;  // an earlier slab's
              Leaf leaf{MakeKey(kOmegaLeaf, o.x(), o.y(), o.z(), edge), 0, {nullptr, sizeof(uint16_t), w}};
              if (brick) {
                leaf.payload = {reinterpret_cast<const uint8_t*>(brick),
                                static_cast<uint32_t>(EmptyOctree::kBrickVoxels * sizeof(uint16_t)), 0};
              }
              leaf.hash = CheckpointHash(leaf.payload.bytes(), leaf.payload.size);
              leaves.push_back(leaf);
            });
      }
    });
    // The cloud's bricks as they are kept: each brick's voxels in index
    // order, entries of the checkpoint's layout (TsdfPointCloud::Entry).
    static_assert(sizeof(TsdfPointCloud::Entry) == kCloudEntryBytes);
    std::vector<Leaf> cloud;
    cloud.reserve(fusion.cloud().brick_count());
    fusion.cloud().ForEachBrick([&](const Eigen::Vector3i& b, const TsdfPointCloud::Brick& brick) {
      cloud.push_back({MakeKey(kCloudBrick, b.x(), b.y(), b.z(), 0), 0,
                       {reinterpret_cast<const uint8_t*>(brick.data()),
                        static_cast<uint32_t>(brick.size() * kCloudEntryBytes), 0}});
    });
    internal::ParallelFor(static_cast<int64_t>(cloud.size()), 256, volume.threads(), [&](int64_t i0, int64_t i1, int) {
      for (int64_t i = i0; i < i1; ++i) cloud[i].hash = CheckpointHash(cloud[i].payload.data, cloud[i].payload.size);
    });
    std::vector<Leaf> all;
    size_t count = cloud.size();
    for (const auto& leaves : slabs) count += leaves.size();
    all.reserve(count);
    for (auto& leaves : slabs) all.insert(all.end(), leaves.begin(), leaves.end());
    all.insert(all.end(), cloud.begin(), cloud.end());
    std::sort(all.begin(), all.end(), [](const Leaf& a, const Leaf& b) { return KeyLess(a.key, b.key); });
    out.outside.reserve(all.size());
    out.payloads.reserve(all.size());
    for (const Leaf& leaf : all) {
      out.outside.emplace_back(leaf.key, leaf.hash);
      out.payloads.push_back(leaf.payload);
    }
  }

  std::vector<uint8_t> encoded;
  for (const auto& [block, elements] : fusion.store().blocks()) {
    for (const bool frontels : {false, true}) {
      const std::vector<map::Element>& part = frontels ? elements.frontels : elements.surfels;
      if (part.empty()) continue;
      EncodeElements(part, &encoded);
      out.inside.emplace_back(BlockItemKey(frontels ? kFrontels : kSurfels, block),
                              CheckpointHash(encoded.data(), encoded.size()));
    }
  }
  std::sort(out.inside.begin(), out.inside.end(), ItemLess);
  return out;
}

CheckpointWriteStats TsdfCheckpointer::Write(const TsdfFusion& fusion, const std::vector<uint8_t>& service_state,
                                             bool defer_full) {
  const auto t0 = Clock::now();
  CheckpointWriteStats stats;
  stats.full = !have_state_ || base_bytes_ == 0 ||
               (!defer_full &&
                static_cast<double>(incremental_bytes_) > params_.full_ratio * static_cast<double>(base_bytes_));
  // Ω and the cloud change only when the outside revision moves (shifts, POI_INIT).
  ScanResult scan = Scan(fusion, stats.full || fusion.outside_revision() != outside_revision_);
  std::vector<Key> puts, deletes;
  // Blocks that left the volume need no deletion: the new origin drops them.
  const Eigen::Vector3i lo_b = fusion.volume().origin_k() / kBlockEdge;
  const int nb_volume = fusion.volume().blocks_per_edge();
  auto in_volume = [&](const Key& key) {
    for (int i = 0; i < 3; ++i)
      if (key.k[i] < lo_b[i] || key.k[i] >= lo_b[i] + nb_volume) return false;
    return true;
  };
  // Both lists in key order: one walk finds what is new or changed (put) and
  // what is gone (deleted).
  auto diff = [&](const ItemHashes& now, const ItemHashes& before, bool inside) {
    if (stats.full) {
      for (const auto& item : now) puts.push_back(item.first);
      return;
    }
    size_t i = 0, j = 0;
    while (i < now.size() || j < before.size()) {
      if (j == before.size() || (i < now.size() && KeyLess(now[i].first, before[j].first))) {
        puts.push_back(now[i++].first);
      } else if (i == now.size() || KeyLess(before[j].first, now[i].first)) {
        const Key& gone = before[j++].first;
        if (!inside || gone.kind != kVolumeBlock || in_volume(gone)) deletes.push_back(gone);
      } else {
        if (now[i].second != before[j].second) puts.push_back(now[i].first);
        ++i;
        ++j;
      }
    }
  };
  diff(scan.inside, hashes_, true);
  if (scan.outside_scanned) diff(scan.outside, outside_hashes_, false);
  std::sort(puts.begin(), puts.end(), KeyLess);
  std::sort(deletes.begin(), deletes.end(), KeyLess);
  const auto t1 = Clock::now();

  const TsdfVolume& volume = fusion.volume();
  const VolumeParams& p = volume.params();
  const int nb = volume.blocks_per_edge();
  const Eigen::Vector3i origin_b = volume.origin_k() / kBlockEdge;
  Compressor body(params_.compression_level);
  body.Put(static_cast<uint32_t>(p.resolution));
  body.Put(p.voxel_m);
  body.Put(p.truncation_m);
  body.Put(static_cast<int32_t>(p.max_weight));
  body.Put(fusion.store().block_size_m());
  for (int i = 0; i < 3; ++i) body.Put(static_cast<int32_t>(volume.origin_k()[i]));
  body.Put(static_cast<uint64_t>(service_state.size()));
  body.Bytes(service_state.data(), service_state.size());
  body.Put(static_cast<uint64_t>(deletes.size()));
  for (const Key& key : deletes) body.PutKey(key);
  body.Put(static_cast<uint64_t>(puts.size()));
  std::vector<uint8_t> encoded;
  for (const Key& key : puts) {
    body.PutKey(key);
    switch (key.kind) {
      case kVolumeBlock: {
        const Eigen::Vector3i b = Eigen::Vector3i(key.k[0], key.k[1], key.k[2]) - origin_b;
        const size_t index = (static_cast<size_t>(b.z()) * nb + b.y()) * nb + b.x();
        body.Put(static_cast<uint32_t>(kBlockBytes));
        body.Bytes(Access::block(volume, index), kBlockBytes);
        break;
      }
      case kOmegaLeaf:
      case kCloudBrick: {
        const auto at = std::lower_bound(scan.outside.begin(), scan.outside.end(), std::make_pair(key, uint64_t{0}),
                                         ItemLess);
        const ScanResult::Payload& payload = scan.payloads[static_cast<size_t>(at - scan.outside.begin())];
        body.Put(payload.size);
        body.Bytes(payload.bytes(), payload.size);
        break;
      }
      default: {
        const map::BlockElements& block = fusion.store().blocks().at(BlockOfKey(key));
        EncodeElements(key.kind == kFrontels ? block.frontels : block.surfels, &encoded);
        body.Put(static_cast<uint32_t>(encoded.size()));
        body.Bytes(encoded.data(), encoded.size());
      }
    }
  }
  stats.raw_bytes = body.raw_bytes();
  const std::vector<uint8_t> compressed = body.Finish();

  Header header;
  header.kind = stats.full ? kKindFull : kKindIncremental;
  header.seq = next_seq_;
  header.base_seq = stats.full ? next_seq_ : base_seq_;
  header.raw_bytes = stats.raw_bytes;
  header.body_bytes = compressed.size();
  header.body_hash = CheckpointHash(compressed.data(), compressed.size(), 2);
  const std::vector<uint8_t> head = EncodeHeader(header);

  const std::string path = (fs::path(params_.dir) / NameFor(header.seq, stats.full)).string();
  try {
    WriteFileDurably(path, {{head.data(), head.size()}, {compressed.data(), compressed.size()}});
  } catch (const std::runtime_error& e) {
    throw CheckpointError(e.what());
  }

  stats.path = path;
  stats.seq = header.seq;
  stats.file_bytes = head.size() + compressed.size();
  stats.items = static_cast<int64_t>(scan.inside.size() +
                                     (scan.outside_scanned ? scan.outside : outside_hashes_).size());
  stats.puts = static_cast<int64_t>(puts.size());
  stats.deletes = static_cast<int64_t>(deletes.size());
  hashes_ = std::move(scan.inside);
  if (scan.outside_scanned) outside_hashes_ = std::move(scan.outside);
  outside_revision_ = fusion.outside_revision();
  have_state_ = true;
  ++next_seq_;
  if (stats.full) {
    base_seq_ = header.seq;
    base_bytes_ = stats.file_bytes;
    incremental_bytes_ = 0;
    // The new full replaces every older file (and what a kill left half-written).
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(params_.dir, ec)) {
      FileName name;
      const std::string file = entry.path().filename().string();
      if ((ParseName(entry.path(), &name) && name.seq < header.seq) ||
          (file.rfind("tsdf-", 0) == 0 && entry.path().extension() == ".tmp"))
        fs::remove(entry.path(), ec);
    }
  } else {
    incremental_bytes_ += stats.file_bytes;
  }
  stats.scan_s = std::chrono::duration<double>(t1 - t0).count();
  stats.write_s = std::chrono::duration<double>(Clock::now() - t1).count();
  return stats;
}

CheckpointLoadResult TsdfCheckpointer::Load(TsdfFusion& fusion) {
  CheckpointLoadResult result;
  std::vector<FileName> names;
  for (const std::string& path : List()) {
    FileName name;
    if (ParseName(path, &name)) names.push_back(name);
  }
  auto reject = [&](const FileName& name, const std::string& why) {
    result.rejected.push_back(name.path + ": " + why);
    std::error_code ec;
    fs::rename(name.path, name.path + ".rejected", ec);
  };
  // The newest full checkpoint that reads back, then its increments in order.
  for (auto full = names.rbegin(); full != names.rend() && !result.restored; ++full) {
    if (!full->full) continue;
    try {
      const CheckedFile file = ReadChecked(full->path);
      if (file.header.kind != kKindFull || file.header.seq != full->seq || file.header.base_seq != full->seq)
        throw Refused("header does not match the file name");
      Apply(file, fusion, &result.service_state);
    } catch (const CheckpointError& e) {
      reject(*full, e.what());
      throw CheckpointError(full->path + ": " + e.what());
    } catch (const Refused& e) {
      reject(*full, e.what());
      continue;
    }
    result.restored = true;
    result.seq = full->seq;
    result.files_applied = 1;
    base_seq_ = full->seq;
    base_bytes_ = fs::file_size(full->path);
    incremental_bytes_ = 0;
    bool chain_broken = false;
    for (const FileName& next : names) {
      if (next.seq <= full->seq || next.full) continue;
      if (chain_broken) break;
      if (next.seq != result.seq + 1) break;  // a gap: nothing after it applies
      try {
        const CheckedFile file = ReadChecked(next.path);
        if (file.header.kind != kKindIncremental || file.header.seq != next.seq)
          throw Refused("header does not match the file name");
        if (file.header.base_seq != full->seq)
          throw Refused("builds on checkpoint " + std::to_string(file.header.base_seq) + ", not " +
                        std::to_string(full->seq));
        Apply(file, fusion, &result.service_state);
      } catch (const CheckpointError& e) {
        reject(next, e.what());
        throw CheckpointError(next.path + ": " + e.what());
      } catch (const Refused& e) {
        reject(next, e.what());
        chain_broken = true;
        continue;
      }
      result.seq = next.seq;
      ++result.files_applied;
      incremental_bytes_ += fs::file_size(next.path);
    }
  }
  // What the folder now describes is what the fusion holds: the next Write
  // is incremental to it (a full one when something was refused, so that the
  // refused files stop mattering).
  if (result.restored) {
    ScanResult scan = Scan(fusion, true);
    hashes_ = std::move(scan.inside);
    outside_hashes_ = std::move(scan.outside);
    outside_revision_ = fusion.outside_revision();
    have_state_ = result.rejected.empty() && next_seq_ == result.seq + 1;
  }
  return result;
}

}  // namespace frontel::tsdf
