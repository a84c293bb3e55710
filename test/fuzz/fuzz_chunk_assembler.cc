// What assembles chunks and deltas from the wire: common's chunk Reassembler
// and the map server's delta path (MapService::OnDeltaChunk: the
// DeltaAssembler, DecodeDelta, MapStore::Apply) and its sync requests. The
// input is a sequence of operations, each [u8 op][u16 length][bytes]:
//   op 0  a chunk_t (through Bus::Decode) into the Reassembler
//   op 1  a map_delta_t (through Bus::Decode) into the MapService
//   op 2  the clock moves on length/10 s; both expire what is old
//   op 3  a map_sync_request_t to the MapService
// with small caps so the fuzzer reaches them. Properties: bad chunks are
// refused with std::invalid_argument; the memory the assemblers hold stays
// under their caps; a reassembled payload has its claimed size; a rejected
// delta says why.

#include <stdexcept>

#include "frontel/bus/bus.h"
#include "frontel/bus/chunking.h"
#include "frontel/bus/map_codec.h"
#include "frontel/map/map_service.h"
#include "frontel/map_model/map_store.h"
#include "fuzz/fuzz_support.h"

namespace frontel::fuzz {
namespace {

constexpr int64_t kMaxPayload = 1 << 16;
constexpr int64_t kMaxPending = 1 << 18;

Bus& TheBus() {
  static Bus bus("memq://");
  return bus;
}

std::vector<uint8_t> Op(uint8_t op, const std::vector<uint8_t>& bytes) {
  std::vector<uint8_t> out{op};
  AppendPod(out, static_cast<uint16_t>(bytes.size()));
  return Concat(out, bytes);
}

map::MapDelta SampleDelta(int64_t id, int n) {
  map::MapDelta delta;
  delta.source = "tsdf";
  delta.delta_id = id;
  delta.clear_regions.push_back(
      map::ClearRegion::Box(Eigen::Vector3d(-0.1, -0.1, 0.0), Eigen::Vector3d(0.5, 0.3, 0.5)));
  delta.clear_regions.push_back(map::ClearRegion::Sphere(Eigen::Vector3d(0.2, 0.2, 0.2), 0.1));
  for (int i = 0; i < n; ++i) {
    map::Element e;
    e.position_W = Eigen::Vector3f(0.013f * i, 0.1f + 0.29f * (i % 3), 0.2f);
    e.radius_m = 0.005f;
    (i % 3 ? delta.surfels : delta.frontels).push_back(e);
  }
  return delta;
}

}  // namespace

std::vector<Seed> TargetSeeds() {
  std::vector<Seed> seeds;
  std::vector<uint8_t> payload(3000);
  for (size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<uint8_t>(i * 7);
  const auto chunks = SplitPayload(payload, 0x1234, "sensor", 5, 1000, 1);
  std::vector<uint8_t> in_order, shuffled;
  for (const auto& c : chunks) in_order = Concat(in_order, Op(0, EncodeLcm(c)));
  for (size_t i : {2, 0, 2, 1}) shuffled = Concat(shuffled, Op(0, EncodeLcm(chunks[i])));
  seeds.push_back({"chunks-in-order", in_order});
  seeds.push_back({"chunks-shuffled-duplicate", shuffled});
  seeds.push_back({"chunks-expired", Concat(Op(0, EncodeLcm(chunks[0])), Concat(Op(2, std::vector<uint8_t>(60)), Op(0, EncodeLcm(chunks[1]))))});

  for (int8_t layout : {map_block_t::LAYOUT_FLOAT32, map_block_t::LAYOUT_COMPACT16}) {
    const auto deltas = map::EncodeDelta(SampleDelta(3, 40), 0.25, layout, 600, 1);
    std::vector<uint8_t> ops;
    for (const auto& d : deltas) ops = Concat(ops, Op(1, EncodeLcm(d)));
    for (const auto& d : deltas) ops = Concat(ops, Op(1, EncodeLcm(d)));  // the resend: a duplicate
    map_sync_request_t request{};
    request.client_id = "scorer";
    request.request_id = 1;
    request.mode = map_sync_request_t::MODE_SINCE;
    ops = Concat(ops, Op(3, EncodeLcm(request)));
    seeds.push_back({"delta-" + std::to_string(layout) + "-" + std::to_string(deltas.size()) + "-chunks", ops});
  }
  return seeds;
}

}  // namespace frontel::fuzz

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace frontel;
  using namespace frontel::fuzz;
  Reassembler reassembler(ReassemblerLimits{1.0, kMaxPayload, kMaxPending});
  map::MapParams params;
  params.snapshot_dir = "";
  params.max_pending_delta_bytes = kMaxPending;
  params.max_delta_chunks = 16;
  params.delta_timeout_s = 1.0;
  map::MapService map(params);
  double now_s = 0;
  Input in(data, size);
  while (!in.empty()) {
    const uint8_t op = in.Get<uint8_t>() % 4;
    const uint16_t length = in.Get<uint16_t>();
    const std::vector<uint8_t> bytes = in.Take(op == 2 ? 0 : length);
    if (op == 0) {
      chunk_t chunk;
      if (!TheBus().Decode(bytes.data(), bytes.size(), "CHUNK", chunk)) continue;
      try {
        const auto whole = reassembler.Add(chunk, now_s);
        if (whole && static_cast<int64_t>(whole->bytes.size()) != chunk.payload_size) {
          Fail("a payload claiming " + std::to_string(chunk.payload_size) + " bytes reassembled to " +
               std::to_string(whole->bytes.size()));
        }
      } catch (const std::invalid_argument&) {
      }
      if (reassembler.pending_bytes() < 0 || reassembler.pending_bytes() > kMaxPending) {
        Fail("the reassembler holds " + std::to_string(reassembler.pending_bytes()) + " bytes, its cap is " +
             std::to_string(kMaxPending));
      }
    } else if (op == 1) {
      map_delta_t chunk;
      if (!TheBus().Decode(bytes.data(), bytes.size(), "MAP_DELTA", chunk)) continue;
      std::string error;
      if (map.OnDeltaChunk(chunk, now_s, &error) == map::MapService::DeltaResult::kRejected && error.empty()) {
        Fail("a delta chunk was rejected without a reason");
      }
    } else if (op == 2) {
      now_s += length / 10.0;
      reassembler.Expire(now_s);
      map.Expire(now_s);
    } else {
      map_sync_request_t request;
      if (!TheBus().Decode(bytes.data(), bytes.size(), "MAP_SYNC", request)) continue;
      try {
        (void)map.OnSyncRequest(request, 1);
      } catch (const std::invalid_argument&) {
      }
    }
  }
  return 0;
}
