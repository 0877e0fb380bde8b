// ReleaseAligner (common/release_aligner.hpp): where a decimated consumer's
// release goes, learned from its input's arrivals.
#include <catch2/catch.hpp>
#include <cstdint>

#include "common/release_aligner.hpp"

namespace {
constexpr int64_t kPeriod = 5'000'000;  // the position controller's 200 Hz
constexpr int64_t kMargin = 100'000;

// A repeatable jitter in [0, span_ns): a linear congruential sequence.
struct Jitter {
  uint64_t state = 12345;
  int64_t next(int64_t span_ns) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<int64_t>((state >> 33) % static_cast<uint64_t>(span_ns));
  }
};

// Distance of two phases on the period's circle.
int64_t circle_distance(int64_t a, int64_t b) {
  int64_t d = ((a - b) % kPeriod + kPeriod) % kPeriod;
  return d > kPeriod / 2 ? kPeriod - d : d;
}
}  // namespace

TEST_CASE("release aligner: the release follows the arrivals' 95th percentile plus the margin") {
  quad::ReleaseAligner aligner(kPeriod, 100, 0.95, kMargin);
  Jitter jitter;
  const int64_t t0 = 7'000'000'000;
  CHECK_FALSE(aligner.aligned());
  // Arrivals 1.3 ms into each period, up to 200 us late (uniform).
  for (int k = 0; k < 101; ++k) aligner.add(t0 + k * kPeriod + 1'300'000 + jitter.next(200'000));
  REQUIRE(aligner.aligned());
  const int64_t phase0 = t0 % kPeriod;
  const int64_t expected = (phase0 + 1'300'000 + 190'000 + kMargin) % kPeriod;  // 95 % of 200 us
  CHECK(circle_distance(aligner.offset_ns(), expected) < 15'000);
  // Steady arrivals: no further retiming.
  const uint64_t retimes = aligner.retimes();
  for (int k = 101; k < 1001; ++k) aligner.add(t0 + k * kPeriod + 1'300'000 + jitter.next(200'000));
  CHECK(aligner.retimes() == retimes);
  CHECK(retimes == 0);
}

TEST_CASE("release aligner: arrivals that straddle the period's boundary stay one cluster") {
  quad::ReleaseAligner aligner(kPeriod, 100, 0.95, kMargin);
  Jitter jitter;
  // Around 4.95 ms of each 5 ms period, +-100 us: half of them wrap to the next period.
  for (int k = 0; k < 201; ++k) aligner.add(k * kPeriod + 4'850'000 + jitter.next(200'000));
  // 4.85 + 0.19 + 0.1 = 5.14 ms: 140 us into the next period, not ~2.5 ms (a mean over both ends).
  CHECK(circle_distance(aligner.offset_ns(), 140'000) < 15'000);
}

TEST_CASE("release aligner: a stall's few late arrivals do not move the release, a drift of the clocks is followed") {
  Jitter jitter;
  SECTION("three arrivals of a window 20 ms late") {
    quad::ReleaseAligner aligner(kPeriod, 100, 0.95, kMargin);
    for (int k = 0; k < 101; ++k) {
      const int64_t late = (k >= 40 && k < 43) ? 20'000'000 + 1'700'000 : 0;
      aligner.add(k * kPeriod + 2'000'000 + jitter.next(100'000) + late);
    }
    CHECK(circle_distance(aligner.offset_ns(), 2'000'000 + 95'000 + kMargin) < 15'000);
  }
  SECTION("the sender's clock runs 200 ppm slow: the arrivals drift 1 us per period") {
    quad::ReleaseAligner aligner(kPeriod, 100, 0.95, kMargin);
    int64_t phase = 1'000'000;
    for (int k = 0; k < 2001; ++k) {
      aligner.add(k * kPeriod + phase + jitter.next(100'000));
      phase += 1'000;
    }
    // 2 ms of drift in 2000 periods: the release kept within a window's drift (100 us) of it.
    CHECK(aligner.retimes() >= 15);
    CHECK(circle_distance(aligner.offset_ns(), phase + 95'000 + kMargin) < 150'000);
  }
}
