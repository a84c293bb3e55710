// frontel-tsdf's checkpoint reader (services/tsdf checkpoint.h), through
// TsdfCheckpointer::Load into a new 16³ volume (small: the fuzzer stays fast), as a restarted tsdf does.
// The first byte picks how the rest becomes files in the folder:
//   0  one file tsdf-1.full.ckpt as it is;
//   1  [u8 kind][raw body]: the harness compresses the body (zstd) and
//      writes a header with the right sizes and hashes, so the fuzzer
//      reaches the body's parser;
//   2  [u32 n][n bytes: full raw body][incremental raw body]: a full
//      checkpoint and an incremental one on it, both wrapped as in 1.
// Properties: a bad file is refused (listed in `rejected`, with a reason) or
// Load throws CheckpointError (documented for a file that fails while being
// applied); nothing else escapes.

#include <zstd.h>

#include <filesystem>

#include "frontel/tsdf/checkpoint.h"
#include "fuzz/fuzz_support.h"
#include "tsdf/tsdf_test_scenes.h"

namespace frontel::fuzz {
namespace {

namespace fs = std::filesystem;
constexpr size_t kHeaderBytes = 64;

tsdf::VolumeParams Params() {
  tsdf::VolumeParams p;
  p.resolution = 16;
  p.voxel_m = 0.04;
  p.truncation_m = 0.12;
  p.threads = 1;
  return p;
}
const Eigen::Vector3d kCenter(0, 0, 0.4);

std::string Folder() { return ScratchDir() + "/ckpt"; }

void Reset() {
  std::error_code ec;
  fs::remove_all(Folder(), ec);
  fs::create_directories(Folder());
}

// The header of checkpoint.h: magic, format 2, kind, seq, base seq, raw
// bytes, body bytes, body hash (seed 2), header hash (seed 1).
std::vector<uint8_t> Wrap(uint32_t kind, uint64_t seq, uint64_t base, const std::vector<uint8_t>& raw) {
  // One context for every input (ZSTD_compress makes and frees one per call).
  static ZSTD_CCtx* const ctx = ZSTD_createCCtx();
  std::vector<uint8_t> body(ZSTD_compressBound(raw.size()));
  const size_t n = ZSTD_compressCCtx(ctx, body.data(), body.size(), raw.data(), raw.size(), 1);
  if (ZSTD_isError(n)) Fail("zstd cannot compress the fuzz body");
  body.resize(n);
  std::vector<uint8_t> file{'F', 'R', 'N', 'T', 'L', 'T', 'S', 'D'};
  AppendPod(file, uint32_t{2});  // format
  AppendPod(file, kind);
  AppendPod(file, seq);
  AppendPod(file, base);
  AppendPod(file, static_cast<uint64_t>(raw.size()));
  AppendPod(file, static_cast<uint64_t>(body.size()));
  AppendPod(file, tsdf::CheckpointHash(body.data(), body.size(), 2));
  AppendPod(file, tsdf::CheckpointHash(file.data(), file.size(), 1));
  return Concat(file, body);
}

void Put(const std::string& name, const std::vector<uint8_t>& bytes) {
  WriteFileBytes(Folder() + "/" + name, bytes.data(), bytes.size());
}

// The raw body of a checkpoint file written by the tsdf.
std::vector<uint8_t> RawBody(const std::vector<uint8_t>& file) {
  uint64_t raw = 0;
  std::memcpy(&raw, file.data() + 32, 8);
  std::vector<uint8_t> out(raw);
  const size_t n = ZSTD_decompress(out.data(), out.size(), file.data() + kHeaderBytes, file.size() - kHeaderBytes);
  if (ZSTD_isError(n) || n != raw) Fail("cannot read back a checkpoint the tsdf wrote");
  return out;
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  using namespace tsdf::test;
  Reset();
  tsdf::CheckpointParams params;
  params.dir = Folder();
  // No new full checkpoint while the chain grows: the seeds keep a full one
  // and its increments (the incremental path's parser is fuzzed too).
  params.full_ratio = 100;
  tsdf::TsdfCheckpointer writer(params);
  tsdf::TsdfFusion fusion(Params(), kCenter);
  const PinholeCamera camera = SmallCamera();
  auto see = [&](const Eigen::Vector3d& eye) {
    cv::Mat depth = PlaneDepth(camera, CameraAt(eye), Eigen::Vector3d::UnitZ(), 0.6);
    const cv::Mat sphere = SphereDepth(camera, CameraAt(eye), Eigen::Vector3d(0, 0, 0.45), 0.08);
    sphere.copyTo(depth, sphere > 0);
    fusion.Integrate(depth, camera, CameraAt(eye));
  };
  std::vector<std::vector<uint8_t>> files;
  see({0, 0, 0});
  writer.Write(fusion, {1, 2, 3});
  fusion.InitPois({Poi{"p", Eigen::Vector3d(0, 0, 0.45), 0.1}});
  see({0.05, -0.03, 0});
  fusion.Observe();
  writer.Write(fusion, {4, 5});
  fusion.ShiftTo(kCenter + Eigen::Vector3d(0.3, 0, 0));
  writer.Write(fusion, {});
  for (const std::string& path : writer.List()) files.push_back(ReadFileBytes(path));
  std::vector<Seed> seeds;
  for (size_t i = 0; i < files.size(); ++i) {
    uint32_t kind = 0;
    std::memcpy(&kind, files[i].data() + 12, 4);
    seeds.push_back({"file-" + std::to_string(i), Concat({0}, files[i])});
    seeds.push_back({"body-" + std::to_string(i), Concat({1, static_cast<uint8_t>(kind)}, RawBody(files[i]))});
  }
  if (files.size() >= 2) {
    const auto full = RawBody(files[0]), incr = RawBody(files[1]);
    std::vector<uint8_t> pair{2};
    AppendPod(pair, static_cast<uint32_t>(full.size()));
    seeds.push_back({"chain", Concat(Concat(pair, full), incr)});
  }
  Reset();
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  Input in(data, size);
  const uint8_t mode = in.Get<uint8_t>() % 3;
  Reset();
  if (mode == 0) {
    Put("tsdf-1.full.ckpt", in.Rest());
  } else if (mode == 1) {
    const uint8_t kind = in.Get<uint8_t>();
    Put(kind == 2 ? "tsdf-1.incr.ckpt" : "tsdf-1.full.ckpt", Wrap(kind, 1, kind == 2 ? 0 : 1, in.Rest()));
  } else {
    const uint32_t n = in.Get<uint32_t>();
    Put("tsdf-1.full.ckpt", Wrap(1, 1, 1, in.Take(n)));
    Put("tsdf-2.incr.ckpt", Wrap(2, 2, 1, in.Rest()));
  }
  tsdf::CheckpointParams params;
  params.dir = Folder();
  tsdf::TsdfCheckpointer checkpointer(params);
  tsdf::TsdfFusion fusion(Params(), kCenter);
  try {
    const tsdf::CheckpointLoadResult result = checkpointer.Load(fusion);
    for (const std::string& r : result.rejected) {
      if (r.find(": ") == std::string::npos) Fail("a checkpoint was refused without a reason: " + r);
    }
  } catch (const tsdf::CheckpointError&) {
    // a file that passed its checks failed while being applied: documented
  }
  return 0;
}
