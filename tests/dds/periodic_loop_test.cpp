// The periodic loop on the real monotonic clock (its logic on an injected
// clock: loop_logic_test.cpp), period errors, release offsets, rate dividers.
#include "dds_test_util.hpp"

TEST_CASE("periodic loop on the monotonic clock: 1 kHz, never faster than nominal") {
  PeriodicLoop loop(1000.0);
  std::atomic<bool> stop{false};
  const int64_t start = monotonic_ns();
  loop.run(stop, [&](int64_t now) { if (now - start >= 500'000'000) stop = true; });
  const LoopStats s = loop.stats();
  CHECK(s.ticks <= 501);               // absolute-time: a late wake-up never adds a tick
  CHECK(s.ticks >= 100);               // it ran (a stalled VM skips, never stops it)
}

TEST_CASE("period error: one late wake-up counts twice, the long interval then the short one") {
  // The loops and the probe share this measure: wake-ups due every 1 ms,
  // the third 300 us late, so intervals of 1.0, 1.3, 0.7, 1.0 ms.
  const int64_t woke_ns[] = {0, 1'000'000, 2'300'000, 3'000'000, 4'000'000};
  std::vector<double> errors_us;
  for (int i = 1; i < 5; ++i) errors_us.push_back(period_error_us(woke_ns[i], woke_ns[i - 1], 1'000'000));
  CHECK(errors_us == std::vector<double>{0.0, 300.0, 300.0, 0.0});
}

TEST_CASE("phased release offsets: after the plant's, the plant at runtime.chain_phase_us, away from the kernel tick") {
  Profile p;
  REQUIRE(p.runtime.trigger == "phased");
  // The default chain: no release at a whole millisecond (where the scheduler
  // tick fires), and no two 1 kHz loops of the chain's CPU released together.
  PeriodicLoop plant(1000.0), sensors(1000.0), observer(1000.0), attitude(1000.0);
  release_phased(plant, p, 0);
  release_phased(sensors, p, p.runtime.sensors_release_us);
  release_phased(observer, p, p.runtime.observer_release_us);
  release_phased(attitude, p, p.runtime.attitude_release_us);
  std::vector<int64_t> phases;
  for (PeriodicLoop* l : {&plant, &sensors, &observer, &attitude}) phases.push_back(l->first_release(7'000'000) % 1'000'000);
  CHECK(phases[0] == p.runtime.chain_phase_us * 1000);
  CHECK(phases[3] - phases[0] == p.runtime.attitude_release_us * 1000);
  for (size_t i = 0; i < phases.size(); ++i) {
    CHECK(phases[i] >= 50'000);  // >= 50 us after the tick's millisecond
    for (size_t j = i + 1; j < phases.size(); ++j) CHECK(std::llabs(phases[i] - phases[j]) >= 100'000);
  }
  // The attitude after the observer: it takes this tick's estimate.
  CHECK(phases[3] > phases[2]);
  // Offsets wrap inside the period; input and timer are not aligned.
  p.runtime.chain_phase_us = 900;
  PeriodicLoop wrapped(1000.0);
  release_phased(wrapped, p, 300);
  CHECK(wrapped.first_release(7'000'000) % 1'000'000 == 200'000);
  p.runtime.trigger = "input";
  PeriodicLoop free_running(1000.0);
  release_phased(free_running, p, 300);
  CHECK(free_running.first_release(7'000'123) == 8'000'123);
}

TEST_CASE("rate divider: the diagnostic copies go out at rates.diag_hz of the loop's ticks") {
  quad::dds::RateDivider every10(1000.0, 100.0);
  int fired = 0, first = -1;
  for (int k = 0; k < 1000; ++k)
    if (every10.tick()) { ++fired; if (first < 0) first = k; }
  CHECK(fired == 100);
  CHECK(first == 0);  // the first tick publishes: the recorder sees the instance at once
  quad::dds::RateDivider faster_than_loop(200.0, 1000.0);  // capped at the loop rate
  int all = 0;
  for (int k = 0; k < 50; ++k) all += faster_than_loop.tick();
  CHECK(all == 50);
}
