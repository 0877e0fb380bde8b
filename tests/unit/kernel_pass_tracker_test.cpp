#include <catch2/catch.hpp>

#include "common/kernel_pass_tracker.hpp"

using quad::KernelPassStep;
using quad::KernelPassTracker;

namespace {
constexpr int64_t us = 1000, ms = 1000 * us;
}

TEST_CASE("kernel pass tracker: idle check-ins are not machine time, the first poll only starts the count") {
  KernelPassTracker t;
  CHECK_FALSE(t.step(0, 7 * ms).lost.any);  // whatever the daemon ran before the probe started
  int64_t run = 7 * ms;
  for (int k = 1; k <= 100; ++k) {
    run += 20 * us;  // a daemon waking to look at its timers
    const KernelPassStep s = t.step(k * ms, run);
    CHECK_FALSE(s.lost.any);
    CHECK(s.pass_ended_ns == 0);
  }
}

TEST_CASE("kernel pass tracker: a pass's run time is credited before each wake-up was due, then reported whole") {
  KernelPassTracker t;
  t.step(0, 0);
  const int64_t ran[] = {300 * us, 900 * us, 1000 * us, 700 * us};
  int64_t run = 0;
  for (int k = 0; k < 4; ++k) {
    run += ran[k];
    const KernelPassStep s = t.step((k + 1) * ms, run);
    REQUIRE(s.lost.any);
    CHECK(s.lost.end_ns == (k + 1) * ms);
    CHECK(s.lost.length_ns() == ran[k]);
    CHECK(s.pass_ended_ns == 0);
  }
  // The next poll sees nothing more: the pass ended with 2.9 ms of run time.
  const KernelPassStep end = t.step(5 * ms, run);
  CHECK_FALSE(end.lost.any);
  CHECK(end.pass_ended_ns == 2900 * us);
  CHECK(t.step(6 * ms, run).pass_ended_ns == 0);  // reported once
}

TEST_CASE("kernel pass tracker: never more than the time between polls, a shrinking total restarts") {
  KernelPassTracker t;
  t.step(10 * ms, 50 * ms);
  // Two daemons' totals summed can advance faster than the wall clock: capped at the 1 ms between.
  CHECK(t.step(11 * ms, 52 * ms).lost.length_ns() == 1 * ms);
  // A daemon went away: its total left the sum, nothing is credited, the pass ends.
  const KernelPassStep gone = t.step(12 * ms, 10 * ms);
  CHECK_FALSE(gone.lost.any);
  CHECK(gone.pass_ended_ns == 1 * ms);
  CHECK(t.step(13 * ms, 10 * ms + 400 * us).lost.length_ns() == 400 * us);
}
