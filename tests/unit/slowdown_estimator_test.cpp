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

namespace {
// The probe's runs on the chain's CPU around the traced 34 ms silence
// (ftrace, docs/timing.md#starved-episodes): switched in [us from 139 ms
// of the trace] and ran [us], taken as its fixed work's duration (free ones
// ~15 us). The CPU did not idle from 1.7 ms to 39.4 ms.
struct Sample {
  int64_t at_us, took_us;
};
constexpr Sample kTracedEpisode[] = {
    {0, 15},      {999, 16},    {2002, 51},   {3113, 17},   {4039, 16},   {5044, 30},   {6065, 48},
    {7141, 87},   {8042, 85},   {9088, 79},   {10163, 161}, {11176, 131}, {12029, 131}, {13226, 17},
    {14175, 19},  {15118, 127}, {16079, 33},  {17124, 95},  {18037, 194}, {19095, 51},  {20052, 47},
    {21061, 122}, {22093, 90},  {23136, 99},  {24014, 111}, {25008, 98},  {26038, 16},  {27204, 30},
    {28019, 15},  {29022, 31},  {30197, 95},  {31194, 58},  {32030, 170}, {33116, 67},  {34056, 101},
    {35007, 16},  {36001, 15},  {36999, 15},  {38000, 16},  {39002, 15},  {46538, 82},  {47709, 14}};
}  // namespace

TEST_CASE("slowdown estimator: a starved episode broken by free samples is lost as a whole") {
  SlowdownEstimator e(15 * us, 1 * ms);
  int64_t credited_from = -1, credited_to = -1, partial_ns = 0;
  int episode_records = 0;
  for (const Sample& s : kTracedEpisode) {
    const LostInterval l = e.step(s.at_us * us, (s.at_us + s.took_us) * us);
    if (!l.any) continue;
    if ((credited_to < 0 && l.length_ns() > 2 * ms) || (credited_to >= 0 && l.start_ns == credited_to)) {
      // The episode: the run so far once it qualified, then each slow sample
      // from where the previous credit ended.
      if (credited_from < 0) credited_from = l.start_ns;
      credited_to = l.end_ns;
      ++episode_records;
    } else {
      partial_ns += l.length_ns();
    }
  }
  // One stretch, from the end of the sample before the run (999 + 16 us) to
  // the end of its last slow sample (34056 + 101 us): 33.1 ms, the run
  // qualifying at its fourth slow sample (8042 us, mean speed 0.47).
  CHECK(credited_from == 1015 * us);
  CHECK(credited_to == 34157 * us);
  CHECK(episode_records >= 15);
  // Before it qualified, and the isolated 82 us sample after the run ended:
  // the slow samples' own share only.
  CHECK(partial_ns > 0);
  CHECK(partial_ns < 1 * ms);
}
TEST_CASE("slowdown estimator: a run at over half speed or with few slow samples keeps the partial credit") {
  // Every other sample at 40 % speed: mean 0.7, never an episode.
  SlowdownEstimator half(10 * us, 1 * ms);
  for (int k = 0; k < 40; ++k) {
    const int64_t took = k % 2 == 0 ? 25 * us : 10 * us;
    const LostInterval l = half.step(k * ms, k * ms + took);
    CHECK(l.any == (k % 2 == 0));
    if (l.any) CHECK(l.length_ns() == 15 * us);  // its own excess; the free sample between breaks the pair
  }
  // Three slow samples at 10 % speed, then free: under kEpisodeSlow.
  SlowdownEstimator short_run(10 * us, 1 * ms);
  for (int k = 0; k < 3; ++k) CHECK(short_run.step(k * ms, k * ms + 100 * us).length_ns() < 1 * ms);
  CHECK_FALSE(short_run.step(3 * ms, 3 * ms + 10 * us).any);
  // kRunEndFree free samples in a row end a run: the next slow ones start a new one.
  SlowdownEstimator ended(10 * us, 1 * ms);
  constexpr int kFree = SlowdownEstimator::kRunEndFree;
  for (int k = 0; k < 3; ++k) ended.step(k * ms, k * ms + 100 * us);
  for (int k = 3; k < 3 + kFree; ++k) CHECK_FALSE(ended.step(k * ms, k * ms + 10 * us).any);
  const int first = 3 + kFree;
  for (int k = first; k < first + 3; ++k) CHECK(ended.step(k * ms, k * ms + 100 * us).length_ns() < 1 * ms);
  // The fourth slow sample of the new run qualifies it: from the end of the free sample before it.
  const LostInterval l = ended.step((first + 3) * ms, (first + 3) * ms + 100 * us);
  CHECK(l.start_ns == (first - 1) * ms + 10 * us);
  CHECK(l.end_ns == (first + 3) * ms + 100 * us);
  // A skipped wake-up (over 1.5 periods) ends a run too.
  SlowdownEstimator skipped(10 * us, 1 * ms);
  for (int k = 0; k < 3; ++k) skipped.step(k * ms, k * ms + 100 * us);
  CHECK(skipped.step(5 * ms, 5 * ms + 100 * us).length_ns() < 1 * ms);
}
