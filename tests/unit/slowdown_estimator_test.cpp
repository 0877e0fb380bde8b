#include <catch2/catch.hpp>

#include "common/slowdown_estimator.hpp"

using quad::LostInterval;
using quad::SlowdownEstimator;

namespace {
constexpr int64_t us = 1000, ms = 1000 * us;
}

TEST_CASE("slowdown estimator: free samples lose nothing, the baseline follows them slowly") {
  SlowdownEstimator e(5 * us, 1 * ms);
  for (int k = 0; k < 200; ++k) CHECK_FALSE(e.step(k * ms, k * ms + 6 * us).any);
  CHECK(e.baseline() >= 5900);  // converged on the 6 us the work now takes
  CHECK(e.baseline() <= 6000);
  // Under twice the baseline (a short interrupt) is not a slowdown.
  CHECK_FALSE(e.step(300 * ms, 300 * ms + 11 * us).any);
  // Five times, but less than 10 us lost: not one either.
  SlowdownEstimator tiny(2 * us, 1 * ms);
  CHECK_FALSE(tiny.step(0, 10 * us).any);
  CHECK(tiny.step(1 * ms, 1 * ms + 13 * us).any);
}

TEST_CASE("slowdown estimator: an isolated slow sample loses its own excess only") {
  SlowdownEstimator e(5 * us, 1 * ms);
  const LostInterval l = e.step(10 * ms, 10 * ms + 100 * us);
  REQUIRE(l.any);
  CHECK(l.end_ns == 10 * ms + 100 * us);
  CHECK(l.length_ns() == 95 * us);
  // The next sample is free: nothing, and a later slow one is isolated again.
  CHECK_FALSE(e.step(11 * ms, 11 * ms + 5 * us).any);
  CHECK(e.step(12 * ms, 12 * ms + 100 * us).length_ns() == 95 * us);
}

TEST_CASE("slowdown estimator: slow samples in a row credit the time between them with their lost share") {
  SlowdownEstimator e(10 * us, 1 * ms);
  REQUIRE(e.step(0, 100 * us).length_ns() == 90 * us);  // lost share 0.9
  // The next, 1 ms later, lost share 0.8: the 0.9 ms between at 0.85, then its own 40 us.
  const LostInterval l = e.step(1 * ms, 1 * ms + 50 * us);
  REQUIRE(l.any);
  CHECK(l.end_ns == 1 * ms + 50 * us);
  CHECK(l.length_ns() == Approx(0.85 * 900 * us + 40 * us).margin(2));
  // A slow sample after a gap of over 1.5 periods (a skipped wake-up) is isolated.
  CHECK(e.step(3 * ms, 3 * ms + 100 * us).length_ns() == 90 * us);
}
