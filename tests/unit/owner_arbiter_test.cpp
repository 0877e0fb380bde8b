// The readers' owner arbitration on exclusive topics (docs/fault-tolerance.md#hot-standby).
#include <catch2/catch.hpp>

#include "common/owner_arbiter.hpp"

#include <algorithm>

using quad::OwnerArbiter;
using quad::StandbyGrace;

namespace {
constexpr int64_t kMs = 1'000'000;
constexpr uint64_t kActive = 1, kStandby = 2, kInjector = 3;
int64_t no_stall(int64_t, int64_t) { return 0; }
}  // namespace

TEST_CASE("owner arbiter: the first writer owns, a weaker or equal one takes over only after real silence") {
  OwnerArbiter a(3 * kMs);
  CHECK(a.offer(kActive, 10, 1 * kMs, no_stall));
  CHECK_FALSE(a.offer(kStandby, 1, 1 * kMs + 100, no_stall));  // the standby computes along, ignored
  CHECK(a.offer(kActive, 10, 2 * kMs, no_stall));
  // The active dies after its sample at 2 ms; the standby keeps its 1 kHz.
  int64_t t = 2 * kMs;
  bool taken = false;
  while (!taken) {
    t += kMs;
    taken = a.offer(kStandby, 1, t, no_stall);
  }
  CHECK(a.owner() == kStandby);
  CHECK(a.changes() == 1);
  CHECK(t - 2 * kMs > 3 * kMs);   // not before the hand-over time
  CHECK(t - 2 * kMs <= 5 * kMs);  // within two periods after it
  // The restarted active (strength 0 as a rejoining standby) does not take it back.
  CHECK_FALSE(a.offer(kActive, 0, t + 100, no_stall));
  CHECK(a.offer(kStandby, 1, t + kMs, no_stall));
  CHECK(a.changes() == 1);
}

TEST_CASE("owner arbiter: a stall of the machine, or one both writers share, hands nothing over") {
  OwnerArbiter a(3 * kMs);
  CHECK(a.offer(kActive, 10, 1 * kMs, no_stall));
  CHECK_FALSE(a.offer(kStandby, 1, 1 * kMs + 200, no_stall));
  // A 20 ms whole-VM stall: both writers silent, the standby's sample arrives first after it.
  CHECK_FALSE(a.offer(kStandby, 1, 21 * kMs, no_stall));  // it was silent as long: shared
  CHECK(a.offer(kActive, 10, 21 * kMs + 300, no_stall));
  // The active goes silent after 21.3 ms while the standby keeps its 1 kHz,
  // and the probe saw the machine stalled from 21.5 to 36.5 ms (the active's
  // CPU): 15 ms of the silence are the machine's.
  const auto stall = [](int64_t from, int64_t to) {
    return std::max<int64_t>(0, std::min<int64_t>(to, 36'500'000) - std::max<int64_t>(from, 21'500'000));
  };
  int64_t t = 22 * kMs;
  for (; !a.offer(kStandby, 1, t, stall); t += kMs) {}
  CHECK(t == 40 * kMs);  // 18.7 ms of silence, 15 excused: 3.7 > 3
  CHECK(a.changes() == 1);
  // Without the probe's excuse the hand-over comes 3-4 ms into the silence.
  OwnerArbiter b(3 * kMs);
  CHECK(b.offer(kActive, 10, 21'300'000, no_stall));
  t = 22 * kMs;
  for (; !b.offer(kStandby, 1, t, no_stall); t += kMs) {}
  CHECK(t == 26 * kMs);
}

TEST_CASE("owner arbiter: a stronger writer takes over at once, promotion and demotion through the samples") {
  OwnerArbiter a(3 * kMs);
  CHECK(a.offer(kActive, 10, 1 * kMs, no_stall));
  CHECK(a.offer(kInjector, 1000, 1 * kMs + 10, no_stall));  // quadctl inject: stronger, immediate
  CHECK_FALSE(a.offer(kActive, 10, 2 * kMs, no_stall));
  // The injector stops after its sample at 1 ms; the active (now the weaker,
  // at 1 kHz) takes over once the injector's silence beyond the active's own
  // last period exceeds the hand-over time.
  int64_t t = 3 * kMs;
  for (; !a.offer(kActive, 10, t, no_stall); t += kMs) {}
  CHECK(t == 6 * kMs);
  // quadctl promote: the standby's samples now declare 100 > 10.
  CHECK(a.offer(kStandby, 100, 6 * kMs + 10, no_stall));
  CHECK(a.owner() == kStandby);
  // The owner lowering its strength lets the stronger writer take it on its next sample.
  CHECK(a.offer(kStandby, 5, 7 * kMs, no_stall));
  CHECK(a.offer(kActive, 10, 7 * kMs + 10, no_stall));
  CHECK(a.owner() == kActive);
  CHECK(a.changes() == 4);
}

TEST_CASE("standby grace: a standby that is ready first publishes nothing, so the active owns the topic from its first sample") {
  StandbyGrace standby(true, 1000, 1), active(false, 1000, 10);
  OwnerArbiter a(5 * kMs);
  // The standby's inputs are complete 200 ms before the active's: during its
  // grace it publishes nothing, and the arbiter never hears it.
  int64_t t = 0;
  for (; t < 200 * kMs; t += kMs) CHECK(standby.holding([&] { return static_cast<int64_t>(t); }, 1));
  for (; t < 1000 * kMs; t += kMs) {
    CHECK(standby.holding([&] { return static_cast<int64_t>(t); }, 1));
    CHECK_FALSE(active.holding([&] { return static_cast<int64_t>(t); }, 10));
    CHECK(a.offer(kActive, 10, t, no_stall));
  }
  // Its grace over, the standby's samples go out and lose to the active's.
  CHECK_FALSE(standby.holding([&] { return static_cast<int64_t>(t); }, 1));
  CHECK_FALSE(a.offer(kStandby, 1, t, no_stall));
  CHECK(a.changes() == 0);
  // Without the grace the standby would have owned the topic first: one change.
  OwnerArbiter b(5 * kMs);
  CHECK(b.offer(kStandby, 1, 0, no_stall));
  CHECK(b.offer(kActive, 10, 200 * kMs, no_stall));
  CHECK(b.changes() == 1);
}

TEST_CASE("standby grace: promotion ends it at once, zero grace never holds") {
  StandbyGrace g(true, 1000, 1);
  CHECK(g.holding([&] { return static_cast<int64_t>(0); }, 1));
  CHECK(g.holding([&] { return static_cast<int64_t>(10 * kMs); }, 1));
  CHECK_FALSE(g.holding([&] { return static_cast<int64_t>(11 * kMs); }, 100));  // quadctl promote during the grace
  CHECK_FALSE(g.holding([&] { return static_cast<int64_t>(12 * kMs); }, 1));    // over for good
  StandbyGrace none(true, 0, 1);
  CHECK_FALSE(none.holding([&] { return static_cast<int64_t>(0); }, 1));
}
