// The bus on memq:// (in-process): typed pub/sub, the guard against bad
// messages and failing handlers, timers, heartbeat, request/retry.

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <unistd.h>

#include "frontel/bus/bus.h"
#include "frontel/bus/heartbeat.h"
#include "frontel/bus/request.h"
#include "frontel/common/time.h"
#include "frontel/heartbeat_t.hpp"
#include "frontel/observe_t.hpp"
#include "frontel/pose_t.hpp"
#include "frontel/request_ack_t.hpp"
#include "support/alloc_counter.h"

namespace frontel {
namespace {

constexpr double kSpin = 0.2;  // s: memq delivers at once; this only bounds a failing test

TEST(Bus, PublishesAndReceivesTypedMessages) {
  Bus bus("memq://");
  std::vector<int64_t> got;
  bus.Subscribe<observe_t>("OBSERVE", [&](const observe_t& m, const MessageInfo& info) {
    EXPECT_EQ(info.channel, "OBSERVE");
    got.push_back(m.request_id);
  });
  observe_t m{};
  m.request_id = 7;
  bus.Publish("OBSERVE", m);
  m.request_id = 8;
  bus.Publish("OBSERVE", m);
  bus.Publish("OTHER", m);
  EXPECT_TRUE(bus.SpinUntil([&] { return got.size() == 2; }, kSpin));
  EXPECT_EQ(got, (std::vector<int64_t>{7, 8}));
  EXPECT_EQ(bus.counters().published, 3);
}

TEST(Bus, BadMessagesAreCountedAndDropped) {
  Bus bus("memq://");
  int good = 0;
  bus.Subscribe<observe_t>("OBSERVE", [&](const observe_t&, const MessageInfo&) { ++good; });
  observe_t m{};
  std::vector<uint8_t> bytes(m.getEncodedSize());
  m.encode(bytes.data(), 0, static_cast<int>(bytes.size()));

  bus.PublishRaw("OBSERVE", bytes.data(), bytes.size() - 3);  // truncated
  bus.Publish("OBSERVE", pose_t());                           // wrong fingerprint
  const uint8_t garbage[] = {0xde, 0xad};
  bus.PublishRaw("OBSERVE", garbage, sizeof(garbage));
  std::vector<uint8_t> trailing = bytes;
  trailing.push_back(0);
  bus.PublishRaw("OBSERVE", trailing.data(), trailing.size());  // trailing bytes
  bus.Publish("OBSERVE", m);                                    // and a good one still gets through
  EXPECT_TRUE(bus.SpinUntil([&] { return good == 1; }, kSpin));
  bus.SpinFor(0.02);
  EXPECT_EQ(bus.counters().bad, 4);
  EXPECT_EQ(bus.counters().received, 5);
  EXPECT_NE(bus.counters().last_error.find("as observe_t"), std::string::npos);
}

TEST(Bus, HostileArraySizeIsBadNotFatal) {
  Bus bus("memq://");
  int good = 0;
  bus.Subscribe<request_ack_t>("ACK", [&](const request_ack_t&, const MessageInfo&) { ++good; });
  // A heartbeat claiming two billion counters in a message of a few bytes.
  heartbeat_t h{};
  std::vector<uint8_t> bytes(h.getEncodedSize());
  h.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  int hostile_seen = 0;
  bus.Subscribe<heartbeat_t>("HB", [&](const heartbeat_t&, const MessageInfo&) { ++hostile_seen; });
  // num_counters is the int32 just before the two (empty) arrays at the end.
  const size_t at = bytes.size() - 4;
  bytes[at] = 0x7f;
  bytes[at + 1] = 0xff;
  bytes[at + 2] = 0xff;
  bytes[at + 3] = 0xff;
  bus.PublishRaw("HB", bytes.data(), bytes.size());
  bus.Publish("ACK", request_ack_t());
  {
    // LCM's decoder alone would resize counter_names to 2^31-1 strings (64
    // GiB) before finding the bytes missing; the guard's pre-decode check
    // refuses the count first, so delivering both messages asks for little.
    test::CountAllocations count;
    EXPECT_TRUE(bus.SpinUntil([&] { return good == 1; }, kSpin));
    bus.SpinFor(0.02);
    EXPECT_LT(count.requested(), uint64_t{1} << 20) << "largest request " << count.largest() << " bytes";
  }
  EXPECT_EQ(hostile_seen, 0);
  EXPECT_EQ(bus.counters().bad, 1);
  EXPECT_NE(bus.counters().last_error.find("heartbeat_t.counter_names[num_counters]: count 2147483647"),
            std::string::npos)
      << bus.counters().last_error;
}

TEST(Bus, HandlerExceptionsAreCountedAndTheBusGoesOn) {
  Bus bus("memq://");
  int calls = 0;
  bus.Subscribe<observe_t>("OBSERVE", [&](const observe_t& m, const MessageInfo&) {
    ++calls;
    if (m.num_frames < 0) throw std::invalid_argument("num_frames must be >= 0");
  });
  observe_t bad{};
  bad.num_frames = -1;
  bus.Publish("OBSERVE", bad);
  bus.Publish("OBSERVE", observe_t());
  EXPECT_TRUE(bus.SpinUntil([&] { return calls == 2; }, kSpin));
  EXPECT_EQ(bus.counters().handler_errors, 1);
  EXPECT_NE(bus.counters().last_error.find("num_frames must be >= 0"), std::string::npos);
}

TEST(Bus, HandlerMayUnsubscribeItself) {
  Bus bus("memq://");
  int calls = 0;
  Bus::SubscriptionId id = 0;
  id = bus.Subscribe<observe_t>("OBSERVE", [&](const observe_t&, const MessageInfo&) {
    ++calls;
    bus.Unsubscribe(id);
  });
  bus.Publish("OBSERVE", observe_t());
  bus.Publish("OBSERVE", observe_t());
  bus.SpinFor(0.05);
  EXPECT_EQ(calls, 1);
}

// (That a raised capacity keeps a burst LCM would drop needs udpm:
// bus_multiprocess_test. memq checks the queue only at dispatch.)
TEST(Bus, AQueueCapacityOutsideItsRangeOrForNoSubscriptionIsRefused) {
  Bus bus("memq://");
  const auto id = bus.Subscribe<observe_t>("OBSERVE", [](const observe_t&, const MessageInfo&) {});
  EXPECT_NO_THROW(bus.SetQueueCapacity(id, 1000));
  EXPECT_THROW(bus.SetQueueCapacity(id, 0), std::invalid_argument);  // LCM: unlimited
  EXPECT_THROW(bus.SetQueueCapacity(id, 100001), std::invalid_argument);
  EXPECT_THROW(bus.SetQueueCapacity(id + 1, 10), std::invalid_argument);
}

TEST(Bus, TimersFireAtTheirPeriodAndCanBeCancelled) {
  Bus bus("memq://");
  int fast = 0, cancelled = 0;
  bus.AddTimer(0.01, [&] { ++fast; });
  const auto id = bus.AddTimer(
      0.01, [&] { ++cancelled; }, 0.05);
  bus.CancelTimer(id);
  bus.AddTimer(0.01, [&] { throw std::runtime_error("timer boom"); });
  bus.SpinFor(0.1);
  EXPECT_GE(fast, 5);
  EXPECT_LE(fast, 12);
  EXPECT_EQ(cancelled, 0);
  EXPECT_GE(bus.counters().handler_errors, 5);
}

TEST(Bus, WatchedFdsAreServedBesideMessagesAndCanBeUnwatched) {
  Bus bus("memq://");
  int pipe_fds[2];
  ASSERT_EQ(pipe(pipe_fds), 0);
  std::string read_text;
  int calls = 0;
  const auto watch = bus.WatchFd(pipe_fds[0], [&] {
    ++calls;
    char buffer[64];
    const ssize_t n = read(pipe_fds[0], buffer, sizeof buffer);
    if (n > 0) read_text.append(buffer, static_cast<size_t>(n));
  });
  std::vector<int64_t> got;
  bus.Subscribe<observe_t>("OBSERVE",
                           [&](const observe_t& m, const MessageInfo&) { got.push_back(m.request_id); });

  // Nothing ready: SpinOnce waits and calls nothing.
  EXPECT_FALSE(bus.SpinOnce(0.02));
  EXPECT_EQ(calls, 0);

  ASSERT_EQ(write(pipe_fds[1], "abc", 3), 3);
  observe_t m{};
  m.request_id = 5;
  bus.Publish("OBSERVE", m);
  EXPECT_TRUE(bus.SpinUntil([&] { return read_text == "abc" && got.size() == 1; }, kSpin));
  EXPECT_EQ(got, std::vector<int64_t>{5});

  bus.UnwatchFd(watch);
  ASSERT_EQ(write(pipe_fds[1], "d", 1), 1);
  bus.SpinFor(0.05);
  EXPECT_EQ(read_text, "abc");  // no longer watched

  // A callback that throws is counted; the bus goes on.
  bus.WatchFd(pipe_fds[0], [&] { throw std::runtime_error("fd boom"); });
  bus.SpinOnce(kSpin);
  EXPECT_GE(bus.counters().handler_errors, 1);
  close(pipe_fds[0]);
  close(pipe_fds[1]);
}

// After a long handler the timers must see what already waits: the tsdf's
// MAP_DELTA re-send timer fired before the queued MAP_STATUS that confirmed
// the delta was read, and nearly every delta of a 512^3 demo went twice.
TEST(Bus, DueTimersRunAfterTheMessagesAlreadyWaiting) {
  Bus bus("memq://");
  std::vector<int64_t> got;
  bus.Subscribe<observe_t>("OBSERVE",
                           [&](const observe_t& m, const MessageInfo&) { got.push_back(m.request_id); });
  std::vector<size_t> seen_by_timer;
  bus.AddTimer(0.01, [&] { seen_by_timer.push_back(got.size()); }, 0.01);
  for (int64_t id = 1; id <= 3; ++id) {
    observe_t m{};
    m.request_id = id;
    bus.Publish("OBSERVE", m);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(30));  // the timer is due, three messages wait
  EXPECT_TRUE(bus.SpinOnce(0.0));
  EXPECT_EQ(got, (std::vector<int64_t>{1, 2, 3}));
  ASSERT_EQ(seen_by_timer.size(), 1u);
  EXPECT_EQ(seen_by_timer[0], 3u) << "the timer ran before the waiting messages were handled";
}

TEST(Heartbeat, PublishesStateAndCounters) {
  Bus bus("memq://");
  std::vector<heartbeat_t> beats;
  bus.Subscribe<heartbeat_t>("HEARTBEAT",
                             [&](const heartbeat_t& m, const MessageInfo&) { beats.push_back(m); });
  Heartbeat heartbeat(bus, "HEARTBEAT", "frontel-test", 0.05);
  int64_t frames = 11;  // a component's plain field, read at every beat
  const Heartbeat::CounterRegistration registration =
      heartbeat.AddCounters([&frames](const Heartbeat::CounterSink& put) { put("frames", frames); });
  ++frames;
  bus.CountBad("a bad one");
  EXPECT_TRUE(bus.SpinUntil([&] { return beats.size() >= 2; }, 1.0));
  heartbeat.SetState(heartbeat_t::STATE_READY);  // a change goes out at once
  bus.SpinFor(0.01);
  const heartbeat_t& last = beats.back();
  EXPECT_EQ(last.process, "frontel-test");
  EXPECT_EQ(last.state, heartbeat_t::STATE_READY);
  EXPECT_EQ(last.msgs_bad, 1);
  EXPECT_EQ(last.last_error, "a bad one");
  ASSERT_EQ(last.num_counters, 1);
  EXPECT_EQ(last.counter_names[0], "frames");
  EXPECT_EQ(last.counter_values[0], 12);
  EXPECT_EQ(last.instance.rfind("frontel-test@", 0), 0u);
}

TEST(Heartbeat, ACounterSourceLeavesWithItsRegistration) {
  Bus bus("memq://");
  Heartbeat heartbeat(bus, "HEARTBEAT", "frontel-test", 10.0);
  Heartbeat::CounterRegistration kept =
      heartbeat.AddCounters([](const Heartbeat::CounterSink& put) { put("kept", 1); });
  {
    const Heartbeat::CounterRegistration gone =
        heartbeat.AddCounters([](const Heartbeat::CounterSink& put) { put("gone", 2); });
    EXPECT_EQ(heartbeat.Make().num_counters, 2);
  }
  const heartbeat_t beat = heartbeat.Make();
  ASSERT_EQ(beat.num_counters, 1);
  EXPECT_EQ(beat.counter_names[0], "kept");
  Heartbeat::CounterRegistration moved = std::move(kept);  // moving keeps the source
  EXPECT_EQ(heartbeat.Make().num_counters, 1);
  moved = Heartbeat::CounterRegistration();  // an empty one in its place removes it
  EXPECT_EQ(heartbeat.Make().num_counters, 0);
}

/// A responder that ignores the first `ignore` requests it sees (lost on the
/// bus) and answers the rest once each, from its cache on retries.
struct FlakyResponder {
  Bus& bus;
  int ignore;
  int seen = 0, executed = 0;
  ReplyCache<request_ack_t> cache{8};

  FlakyResponder(Bus& b, int ignore_first) : bus(b), ignore(ignore_first) {
    bus.Subscribe<observe_t>("OBSERVE", [this](const observe_t& m, const MessageInfo&) { OnRequest(m); });
  }
  void OnRequest(const observe_t& m) {
    if (seen++ < ignore) return;
    if (const auto* cached = cache.Find(m.request_id)) {
      bus.Publish("ACK", *cached);
      return;
    }
    ++executed;
    request_ack_t ack{};
    ack.request_id = m.request_id;
    ack.status = request_ack_t::STATUS_OK;
    ack.frames_integrated = m.num_frames;
    cache.Store(m.request_id, ack);
    bus.Publish("ACK", ack);
  }
};

TEST(Request, RetriesUntilAnswered) {
  Bus bus("memq://");
  FlakyResponder responder(bus, 2);
  observe_t request{};
  request.request_id = NewRequestId();
  request.num_frames = 4;
  const auto result = Call<request_ack_t>(bus, "OBSERVE", request, "ACK", RetryPolicy{0.05, 5});
  ASSERT_TRUE(result.reply);
  EXPECT_EQ(result.attempts, 3);
  EXPECT_EQ(result.reply->frames_integrated, 4);
  EXPECT_EQ(responder.executed, 1);
}

TEST(Request, GivesUpAfterMaxAttempts) {
  Bus bus("memq://");
  FlakyResponder responder(bus, 100);
  observe_t request{};
  request.request_id = NewRequestId();
  const auto result = Call<request_ack_t>(bus, "OBSERVE", request, "ACK", RetryPolicy{0.02, 3});
  EXPECT_FALSE(result.reply);
  EXPECT_EQ(result.attempts, 3);
  EXPECT_EQ(responder.seen, 3);
}

TEST(Request, IgnoresRepliesToOtherRequests) {
  Bus bus("memq://");
  bus.Subscribe<observe_t>("OBSERVE", [&](const observe_t& m, const MessageInfo&) {
    request_ack_t stray{};
    stray.request_id = m.request_id + 1;
    bus.Publish("ACK", stray);
  });
  observe_t request{};
  request.request_id = 1000;
  EXPECT_FALSE(Call<request_ack_t>(bus, "OBSERVE", request, "ACK", RetryPolicy{0.02, 2}).reply);
}

TEST(Request, RetriedRequestsExecuteOnce) {
  Bus bus("memq://");
  FlakyResponder responder(bus, 0);
  observe_t request{};
  request.request_id = NewRequestId();
  for (int i = 0; i < 3; ++i) bus.Publish("OBSERVE", request);  // three copies of one request
  bus.SpinFor(0.05);
  EXPECT_EQ(responder.seen, 3);
  EXPECT_EQ(responder.executed, 1);
}

TEST(Request, IdsArePositiveAndDistinct) {
  std::set<int64_t> ids;
  for (int i = 0; i < 10000; ++i) {
    const int64_t id = NewRequestId();
    EXPECT_GT(id, 0);
    ids.insert(id);
  }
  EXPECT_EQ(ids.size(), 10000u);
}

}  // namespace
}  // namespace frontel
