// Foundation costs on the hot paths of every frame and message: depth image
// codecs on a real ICL-NUIM frame, LCM encode/decode of a posed depth frame,
// chunking of a 3 MB payload, and the paper's 960-view sampling.
//   ./frontel bench common --out build/bench/common.json

#include <benchmark/benchmark.h>

#include <random>

#include "frontel/bus/chunking.h"
#include "frontel/bus/depth_image.h"
#include "frontel/common/depth_png.h"
#include "frontel/common/view_sampling.h"
#include "support/paths.h"

namespace frontel {
namespace {

const cv::Mat& Frame() {
  static const cv::Mat frame = ReadDepthPng(test::DataDir() + "/livingroom1-clean-micro/depth/00100.png");
  return frame;
}

PinholeCamera Icl() {
  PinholeCamera c;
  c.fx = c.fy = 525.0;
  return c;
}

void BM_DepthEncode(benchmark::State& state) {
  const auto encoding = static_cast<int8_t>(state.range(0));
  size_t bytes = 0;
  for (auto _ : state) {
    const depth_image_t msg = EncodeDepth(Frame(), Icl(), encoding);
    bytes = msg.data.size();
    benchmark::DoNotOptimize(msg.data.data());
  }
  state.counters["bytes"] = static_cast<double>(bytes);
  state.SetLabel(encoding == depth_image_t::ENCODING_PNG16 ? "png16" : "raw16");
}
BENCHMARK(BM_DepthEncode)
    ->Arg(depth_image_t::ENCODING_RAW_U16)
    ->Arg(depth_image_t::ENCODING_PNG16)
    ->Unit(benchmark::kMillisecond);

void BM_DepthDecode(benchmark::State& state) {
  const auto encoding = static_cast<int8_t>(state.range(0));
  const depth_image_t msg = EncodeDepth(Frame(), Icl(), encoding);
  for (auto _ : state) benchmark::DoNotOptimize(DecodeDepth(msg).data);
  state.SetLabel(encoding == depth_image_t::ENCODING_PNG16 ? "png16" : "raw16");
}
BENCHMARK(BM_DepthDecode)
    ->Arg(depth_image_t::ENCODING_RAW_U16)
    ->Arg(depth_image_t::ENCODING_PNG16)
    ->Unit(benchmark::kMillisecond);

void BM_DepthFrameLcmRoundTrip(benchmark::State& state) {
  depth_frame_t frame{};
  frame.X_WC.orientation[0] = 1;
  frame.pose_source = depth_frame_t::POSE_SOURCE_DATASET;
  frame.image = EncodeDepth(Frame(), Icl(), depth_image_t::ENCODING_RAW_U16);
  std::vector<uint8_t> buffer(frame.getEncodedSize());
  for (auto _ : state) {
    frame.encode(buffer.data(), 0, static_cast<int>(buffer.size()));
    depth_frame_t back{};
    back.decode(buffer.data(), 0, static_cast<int>(buffer.size()));
    benchmark::DoNotOptimize(back.image.data.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(buffer.size()));
}
BENCHMARK(BM_DepthFrameLcmRoundTrip)->Unit(benchmark::kMicrosecond);

void BM_ChunkSplitReassemble(benchmark::State& state) {
  std::vector<uint8_t> payload(3'000'000);
  std::mt19937 random(1);
  for (auto& b : payload) b = static_cast<uint8_t>(random());
  int64_t id = 0;
  for (auto _ : state) {
    const auto chunks = SplitPayload(payload, 1, "bench", ++id, 262144, 0);
    Reassembler reassembler;
    std::optional<Reassembler::Payload> done;
    for (const auto& c : chunks) done = reassembler.Add(c, 0.0);
    benchmark::DoNotOptimize(done->bytes.data());
  }
  state.SetBytesProcessed(state.iterations() * static_cast<int64_t>(payload.size()));
}
BENCHMARK(BM_ChunkSplitReassemble)->Unit(benchmark::kMillisecond);

void BM_ViewSphere960(benchmark::State& state) {
  for (auto _ : state) {
    benchmark::DoNotOptimize(SampleViewSphere(Eigen::Vector3d(1, 0, 0.8), 0, ViewSphereParams()).data());
  }
}
BENCHMARK(BM_ViewSphere960)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace frontel

BENCHMARK_MAIN();
