// The stall log the probe writes and the nodes read (docs/timing.md#attribution).
#include "dds_test_util.hpp"

namespace {
// A stall log over test-owned memory, as the probe would have created it.
struct TestStallLog {
  std::unique_ptr<quad::dds::StallLog::Shared> memory = std::make_unique<quad::dds::StallLog::Shared>();
  quad::dds::StallLog log;
  TestStallLog() {
    memory->magic = quad::dds::StallLog::kMagic;
    log.attach(memory.get());
  }
};
}  // namespace

TEST_CASE("stall log: a miss is machine only when a probe stall covers its excess") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // cpu 0 stalled 100-112 ms, cpu 1 stalled 105-108 ms and 200-201 ms; each
  // record is credited with up to 1 ms (its own length at most) before it.
  log.record(0, 100 * ms, 112 * ms);
  log.record(1, 105 * ms, 108 * ms);
  log.record(1, 200 * ms, 201 * ms);
  log.record(1, 300 * ms, 300 * ms + 200'000);  // a 0.2 ms lateness: credited 0.2 ms more
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 13 * ms);   // the longest single-CPU stall time inside
  CHECK(log.stalled_ns(110 * ms, 120 * ms) == 2 * ms);   // partial overlap
  CHECK(log.stalled_ns(150 * ms, 190 * ms) == 0);
  CHECK(log.stalled_ns(195 * ms, 205 * ms) == 2 * ms);
  CHECK(log.stalled_ns(299 * ms, 301 * ms) == 400'000);
  // A 30 ms gap against a 3 ms deadline (excess 27 ms) is not explained by a 12 ms stall ...
  CHECK_FALSE(log.machine_caused(95 * ms, 125 * ms, 27 * ms));
  // ... a 14 ms gap (excess 11 ms) is.
  CHECK(log.machine_caused(99 * ms, 113 * ms, 11 * ms));
  // Lost time (a slowed vCPU the probe timed while on time) counts as logged,
  // no lead-in: 2 ms at 400-402 ms explains an excess of 2 ms, not of 2.5.
  log.record_lost(1, 400 * ms, 402 * ms);
  CHECK(log.stalled_ns(395 * ms, 405 * ms) == 2 * ms);
  CHECK(log.machine_caused(399 * ms, 404 * ms, 2 * ms));
  CHECK_FALSE(log.machine_caused(399 * ms, 404 * ms, 2 * ms + ms / 2));
  // No log (no probe running): never machine.
  quad::dds::StallLog none;
  CHECK_FALSE(none.machine_caused(0, 1000 * ms, 1));
  // The ring keeps the newest kRing records per CPU.
  for (int i = 0; i < quad::dds::StallLog::kRing + 10; ++i) log.record(2, (1000 + 2 * i) * ms, (1001 + 2 * i) * ms);
  CHECK(log.stalled_ns(1000 * ms, 1018 * ms) == 0);  // overwritten (the oldest kept, 1020 ms, credits from 1019)
  const int64_t last = 1000 + 2 * (quad::dds::StallLog::kRing + 9);
  CHECK(log.stalled_ns(last * ms, (last + 1) * ms) == 1 * ms);
}

TEST_CASE("stall log: a stall still going on is credited while the CPU's probe is overdue") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // cpu 1's probe was due at 100 ms and has not run since (its vCPU stalled).
  log.set_next_due(1, 100 * ms);
  CHECK(log.stalled_ns(90 * ms, 100 * ms + 50'000) == 0);  // 50 us overdue: an ordinary wake-up latency
  // 20 ms overdue: credited from 1 ms before it was due, as a late wake-up.
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 21 * ms);
  CHECK(log.stalled_ns(110 * ms, 120 * ms) == 10 * ms);
  // A reader on cpu 0 whose input (from cpu 1) is 20.05 ms apart against a
  // 20 ms deadline, checked while cpu 1 is still stalled: machine.
  CHECK(log.machine_caused(100 * ms, 120 * ms + 50'000, 50'000));
  // The ongoing stall and a record before it count once.
  log.record(1, 98 * ms, 99 * ms + 500'000);  // credited from 97 ms
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 23 * ms);
  // The probe ran again (due at 121 ms): only the record is left ...
  log.set_next_due(1, 121 * ms);
  CHECK(log.stalled_ns(90 * ms, 120 * ms) == 2 * ms + 500'000);
  // ... a probe that stopped credits nothing, nor one overdue for over a second (gone).
  log.set_next_due(1, 0);
  CHECK(log.stalled_ns(200 * ms, 300 * ms) == 0);
  log.set_next_due(1, 200 * ms);
  CHECK(log.stalled_ns(1300 * ms, 1400 * ms) == 0);
  CHECK(log.stalled_ns(1100 * ms, 1150 * ms) == 50 * ms);
}

TEST_CASE("stall log: overlapping records count once") {
  TestStallLog test;
  quad::dds::StallLog& log = test.log;
  const int64_t ms = 1'000'000;
  // Partial credits of a slowed vCPU, then its starved episode's record over
  // all of them (slowdown_estimator.hpp), then the episode's next credit.
  log.record_lost(0, 10 * ms, 11 * ms);
  log.record_lost(0, 13 * ms, 14 * ms);
  log.record_lost(0, 9 * ms, 17 * ms);
  log.record_lost(0, 17 * ms, 18 * ms);
  CHECK(log.stalled_ns(0, 100 * ms) == 9 * ms);
  CHECK(log.stalled_ns(12 * ms, 100 * ms) == 6 * ms);
  CHECK(log.stalled_ns(10 * ms, 16 * ms) == 6 * ms);
  // A late wake-up's lead-in over a daemon pass logged just before it: 3 ms, not 4.
  log.record_lost(1, 40 * ms, 41 * ms);
  log.record(1, 41 * ms, 43 * ms);  // credited from 40 ms
  CHECK(log.stalled_ns(30 * ms, 50 * ms) == 3 * ms);
  // A 36 ms gap against a 3 ms deadline (excess 33 ms) inside a 34 ms
  // episode is machine; the same gap with only the partial credits is not.
  log.record_lost(0, 100 * ms, 134 * ms);
  CHECK(log.machine_caused(99 * ms, 135 * ms, 33 * ms));
  CHECK_FALSE(log.machine_caused(8 * ms, 44 * ms, 33 * ms));
}
