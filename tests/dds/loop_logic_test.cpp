// PeriodicLoop's logic on a clock of the test's own (docs/testing.md#loop-logic):
// releases, spin lead, input wake, late-input fallback, retime and catch-up,
// with every wake-up's lateness chosen by the test. No sleeps: the
// assertions are exact, whatever the machine's timing.
#include <catch2/catch.hpp>

#include <atomic>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "dds/periodic_loop.hpp"

using namespace quad::dds;

namespace {
// Time moves only when the loop sleeps or spins (and when a test's body or
// wait moves it): a sleep wakes late by lateness(), chosen by the test.
class TestClock final : public LoopClock {
 public:
  explicit TestClock(int64_t start_ns = 1'000'000'000) : now_(start_ns) {}
  int64_t now_ns() override { return now_; }
  bool sleep_to(int64_t t_ns, const std::atomic<bool>&) override {
    ++sleeps;
    if (t_ns > now_) now_ = t_ns;
    now_ += lateness ? lateness() : 0;
    return true;
  }
  void spin_to(int64_t t_ns) override {
    ++spins;
    if (t_ns > now_) now_ = t_ns;
  }
  void advance(int64_t ns) { now_ += ns; }
  void set(int64_t t_ns) { if (t_ns > now_) now_ = t_ns; }
  std::function<int64_t()> lateness;
  int sleeps = 0, spins = 0;

 private:
  int64_t now_;
};
}  // namespace

TEST_CASE("periodic loop: absolute-time releases, a late wake-up delays only its own tick (no drift)") {
  TestClock clock;
  std::mt19937 rng(7);
  std::vector<int64_t> late_ns;
  clock.lateness = [&] { late_ns.push_back(std::uniform_int_distribution<int64_t>(0, 400'000)(rng)); return late_ns.back(); };
  PeriodicLoop loop(1000.0, clock);
  const int64_t first = loop.first_release(clock.now_ns());
  std::atomic<bool> stop{false};
  std::vector<int64_t> starts;
  loop.run(stop, [&](int64_t now) { starts.push_back(now); clock.advance(50'000); if (starts.size() == 1000) stop = true; });
  REQUIRE(starts.size() == 1000);
  for (size_t k = 0; k < starts.size(); ++k) CHECK(starts[k] == first + static_cast<int64_t>(k) * 1'000'000 + late_ns[k]);
  const LoopStats s = loop.stats();
  CHECK(s.ticks == 1000);
  CHECK(s.overruns == 0);
  CHECK(s.exec_time.p50_us == Approx(50.0).margin(1.0));
  CHECK(s.rate_hz == Approx(1e9 * 999 / (starts.back() - starts.front())));
}

TEST_CASE("periodic loop: an overrun skips the missed releases and keeps the phase") {
  TestClock clock;
  PeriodicLoop loop(1000.0, clock);
  const int64_t first = loop.first_release(clock.now_ns());
  std::atomic<bool> stop{false};
  std::vector<int64_t> starts;
  loop.run(stop, [&](int64_t now) {
    starts.push_back(now);
    if (starts.size() == 3) clock.advance(3'500'000);  // the third tick takes 3.5 ms
    if (starts.size() == 6) stop = true;
  });
  // Releases 3, 4 and 5 (first + 3..5 ms) passed during the long tick: the next one is at + 6 ms.
  CHECK(starts == std::vector<int64_t>{first, first + 1'000'000, first + 2'000'000, first + 6'000'000, first + 7'000'000,
                                       first + 8'000'000});
  CHECK(loop.stats().overruns == 1);
}

TEST_CASE("periodic loop with catch-up: a stall is made up back to back, the tick count stays exact") {
  TestClock clock;
  PeriodicLoop loop(1000.0, clock);
  loop.set_catch_up(50);
  const int64_t first = loop.first_release(clock.now_ns());
  std::atomic<bool> stop{false};
  int calls = 0;
  int64_t last = 0;
  loop.run(stop, [&](int64_t now) {
    if (++calls == 100) clock.advance(20'000'000);  // a 20 ms stall
    last = now;
    if (now - first >= 499'000'000) stop = true;
  });
  // Every tick that ended after the next release was due: the stalled one and
  // the catch-up ticks until the loop is level with the clock again.
  CHECK(loop.stats().overruns == 19);
  CHECK(calls == 500);  // 500 releases in 0.5 s despite the stall
  CHECK(last == first + 499'000'000);
  // A stall longer than the catch-up skips instead.
  TestClock clock2;
  PeriodicLoop skipping(1000.0, clock2);
  skipping.set_catch_up(5);
  const int64_t first2 = skipping.first_release(clock2.now_ns());
  calls = 0;
  stop = false;
  skipping.run(stop, [&](int64_t now) {
    if (++calls == 100) clock2.advance(20'000'000);
    if (now - first2 >= 499'000'000) stop = true;
  });
  CHECK(calls == 480);  // the 20 releases of the stall skipped
}

TEST_CASE("periodic loop with a release offset: ticks at k * period + offset of the clock") {
  TestClock clock(5'000'123);
  PeriodicLoop loop(1000.0, clock);
  CHECK(loop.first_release(5'000'123) == 6'000'123);  // not aligned: now + period
  loop.set_release_offset(300'000);
  CHECK(loop.first_release(5'000'123) == 6'300'000);
  CHECK(loop.first_release(5'300'000) == 6'300'000);  // exactly on a release: one period on
  CHECK(loop.first_release(5'300'001) == 7'300'000);
  loop.set_release_offset(1'200'000);                 // reduced mod the period
  CHECK(loop.first_release(0) == 1'200'000);
  loop.set_release_offset(300'000);
  std::atomic<bool> stop{false};
  std::vector<int64_t> phases;
  loop.run(stop, [&](int64_t now) { phases.push_back(now % 1'000'000); if (phases.size() == 300) stop = true; });
  for (const int64_t phase : phases) CHECK(phase == 300'000);
}

TEST_CASE("periodic loop with a spin lead: sleeps to the lead, spins, never starts a tick before its release") {
  TestClock clock;
  PeriodicLoop loop(100.0, clock);  // 10 ms
  loop.set_spin_lead(20'000'000);
  CHECK(loop.spin_lead_ns() == 5'000'000);  // at most half a period
  loop.set_spin_lead(-1);
  CHECK(loop.spin_lead_ns() == 0);
  // Releases at 5 ms of each 10, the sleep ending 4 ms before; the timer
  // wakes 0, 1, ..., 5 ms late in turn: up to the lead the tick is on time,
  // beyond it late by the rest.
  loop.set_release_offset(5'000'000);
  loop.set_spin_lead(4'000'000);
  int n = 0;
  clock.lateness = [&] { return static_cast<int64_t>(n++ % 6) * 1'000'000; };
  std::atomic<bool> stop{false};
  std::vector<int64_t> phases;
  loop.run(stop, [&](int64_t now) { phases.push_back(now % 10'000'000); if (phases.size() == 12) stop = true; });
  const std::vector<int64_t> expected = {5'000'000, 5'000'000, 5'000'000, 5'000'000, 5'000'000, 6'000'000};
  for (size_t k = 0; k < phases.size(); ++k) CHECK(phases[k] == expected[k % 6]);
  CHECK(clock.spins == 12);
}

TEST_CASE("periodic loop with an input wake: waits for its input from the window and spins from its arrival to the release") {
  TestClock clock;
  PeriodicLoop loop(100.0, clock);  // 10 ms
  loop.set_input_wake(20'000'000);
  CHECK(loop.input_wake_ns() == 5'000'000);  // at most half a period
  // Releases at 5 ms of each 10; the wait for the input from 1 ms (the
  // window, 4 ms) to 4 ms (the 1 ms spin lead). Of every two releases the
  // input arrives at 2 ms (the wait returns then) or not at all (the wait
  // ends at the spin lead).
  loop.set_release_offset(5'000'000);
  loop.set_input_wake(4'000'000);
  loop.set_spin_lead(1'000'000);
  std::atomic<bool> stop{false};
  int waits = 0, arrivals = 0, wrong_until = 0, wait_outside_window = 0;
  std::vector<int64_t> phases;
  auto wait = [&](int64_t until) {
    ++waits;
    if (until % 10'000'000 != 4'000'000) ++wrong_until;
    if (clock.now_ns() % 10'000'000 != 1'000'000) ++wait_outside_window;
    if (waits % 2 == 1) {
      ++arrivals;
      clock.set(until - 2'000'000);
      return true;
    }
    clock.set(until);
    return false;
  };
  loop.run_released(stop, 1'000'000, wait, [&](int64_t now) {
    phases.push_back(now % 10'000'000);
    if (phases.size() >= 40) stop = true;
    return 1;  // the input is there: no late-input wait
  });
  REQUIRE(phases.size() == 40);
  CHECK(waits == 40);
  CHECK(wrong_until == 0);
  CHECK(wait_outside_window == 0);
  for (const int64_t phase : phases) CHECK(phase == 5'000'000);
  CHECK(loop.stats().input_wakes == static_cast<uint64_t>(arrivals));
  PeriodicLoop plain(100.0, clock);  // off (the default): no wait before the release, as run()
  CHECK(plain.input_wake_ns() == 0);
}

TEST_CASE("periodic loop released with a late-input fallback: a late sample is taken on arrival, a dead input passes") {
  // Releases at 500 us of each ms. Of every four: the input is there at the
  // release (two), arrives 200 us after it (one), never comes (one).
  TestClock clock;
  PeriodicLoop loop(1000.0, clock);
  loop.set_release_offset(500'000);
  std::atomic<bool> stop{false};
  int releases = 0, pending = 0, processed = 0, waits = 0, wrong_until = 0, late_expected = 0;
  bool arrival = false;
  std::vector<int64_t> late_delay_ns;
  int64_t release_ns = 0;
  auto body = [&](int64_t now) {
    if (!arrival) {
      ++releases;
      release_ns = now;
      pending = releases % 4 >= 2 ? 1 : 0;
      if (releases >= 401) stop = true;  // a dead one last: the loop then takes no late sample
    } else {
      late_delay_ns.push_back(now - release_ns);
    }
    arrival = false;
    clock.advance(20'000);  // 20 us of work
    const int n = pending;
    pending = 0;
    processed += n;
    return n;
  };
  auto wait = [&](int64_t until) {
    ++waits;
    if (until % 1'000'000 != 400'000) ++wrong_until;  // a tenth of a period before the next release
    if (releases % 4 == 0) {  // the late one: comes 200 us after the release
      ++late_expected;
      clock.set(release_ns + 200'000);
      pending = 1;
      arrival = true;
      return true;
    }
    clock.set(until);
    return false;  // dead: nothing until the next release
  };
  loop.run_released(stop, 100'000, wait, body);
  const LoopStats s = loop.stats();
  CHECK(wrong_until == 0);
  CHECK(waits == releases / 2 + 1);  // the late and the dead releases of every four, and the last (dead)
  CHECK(late_expected == releases / 4);
  CHECK(s.late == static_cast<uint64_t>(late_expected));
  CHECK(processed == releases / 2 + late_expected);
  REQUIRE(late_delay_ns.size() == static_cast<size_t>(late_expected));
  for (const int64_t d : late_delay_ns) CHECK(d == 200'000);  // on the arrival, not at the next release
  // The wait is not execution time: only the two 20 us bodies of a late release count.
  CHECK(s.exec_time.max_us < 45);
  CHECK(s.ticks == static_cast<uint64_t>(releases));
  CHECK(s.overruns == 0);
}

TEST_CASE("periodic loop retimed while it runs: the releases move to the new offset") {
  TestClock clock;
  PeriodicLoop loop(1000.0, clock);
  loop.set_release_offset(300'000);
  std::atomic<bool> stop{false};
  std::vector<int64_t> phases;
  int releases = 0;
  const int64_t start = clock.now_ns();
  loop.run_released(stop, 100'000, [](int64_t) { return false; }, [&](int64_t now) {
    ++releases;
    phases.push_back(now % 1'000'000);
    if (releases == 200) loop.retime(800'000);  // 500 us later in the ms
    if (releases >= 400) stop = true;
    return 1;
  });
  for (int k = 0; k < 400; ++k) CHECK(phases[k] == (k < 200 ? 300'000 : 800'000));
  // One release moved half a period, none added or lost.
  CHECK(clock.now_ns() - start < 401'000'000);
  CHECK(clock.now_ns() - start > 399'000'000);
  CHECK(loop.stats().retimes == 1);
}

TEST_CASE("periodic loop retimed on every release: a planned move is counted, not measured as period error") {
  TestClock clock;
  PeriodicLoop loop(100.0, clock);  // 10 ms
  loop.set_release_offset(1'000'000);
  std::atomic<bool> stop{false};
  int releases = 0, at_planned_phase = 0;
  loop.run_released(stop, 1'000'000, [](int64_t) { return false; }, [&](int64_t now) {
    const int64_t planned = releases % 2 == 0 ? 1'000'000 : 5'000'000;  // the first at 1 ms, then alternating
    if (now % 10'000'000 == planned) ++at_planned_phase;
    ++releases;
    loop.retime(releases % 2 == 0 ? 1'000'000 : 5'000'000);  // the next one 4 ms later or earlier than due
    if (releases >= 40) stop = true;
    return 1;
  });
  const LoopStats s = loop.stats();
  CHECK(at_planned_phase == 40);
  CHECK(s.retimes == 40);
  // Every interval is 10 ms +- 4 ms by plan: as jitter it would be 4000 us.
  CHECK(s.period_error.max_us < 1.0);
}

TEST_CASE("periodic loop, input-triggered: a tick per arrival, a fallback tick after 1.5 periods of silence") {
  TestClock clock;
  PeriodicLoop loop(1000.0, clock);
  CHECK(loop.input_fallback_ns() == 1'500'000);
  std::atomic<bool> stop{false};
  int wakes = 0, fallbacks = 0;
  std::vector<int64_t> deadlines;
  loop.run_triggered(stop,
                     [&](int64_t deadline) {
                       deadlines.push_back(deadline - clock.now_ns());
                       if (++wakes % 5 == 0) { clock.set(deadline); ++fallbacks; return false; }  // silence
                       clock.advance(1'000'000);  // an input every ms
                       return true;
                     },
                     [&](int64_t) {
                       if (wakes >= 100) stop = true;
                       return wakes % 5 == 0 ? 0 : 1;
                     });
  for (const int64_t d : deadlines) CHECK(d == 1'500'000);
  CHECK(fallbacks == 20);
  CHECK(loop.stats().ticks == 80);  // the fallbacks processed nothing: no tick counted
}
