#pragma once
#include <time.h>

#include "clock.hpp"
#include "stall_log.hpp"

namespace quad::dds {

template <typename Body>
void PeriodicLoop::run(const std::atomic<bool>& stop, Body&& body) {
  int64_t next = first_release(monotonic_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    const timespec ts = to_timespec(next);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      if (stop.load(std::memory_order_relaxed)) return;
    }
    const int64_t start = monotonic_ns();
    body(start);
    const int64_t end = monotonic_ns();
    record(start, end);
    next += period_ns_;
    if (end > next) {  // overrun
      std::lock_guard<std::mutex> lock(mutex_);
      ++overruns_;
      // The tick was due at next - period: machine when the probe saw a stall covering the excess.
      if (process_stall_log().machine_caused(next - period_ns_, end, end - next)) ++overruns_machine_;
      const int64_t behind = (end - next) / period_ns_ + 1;
      if (behind > catch_up_) next += behind * period_ns_;  // skip, keep the phase
    }
  }
}

template <typename Wait, typename Body>
void PeriodicLoop::run_triggered(const std::atomic<bool>& stop, Wait&& wait, Body&& body) {
  while (!stop.load(std::memory_order_relaxed)) {
    // Allow half a period of lateness before the fallback tick.
    const int64_t deadline = monotonic_ns() + period_ns_ + period_ns_ / 2;
    wait(deadline);
    if (stop.load(std::memory_order_relaxed)) return;
    const int64_t start = monotonic_ns();
    const int processed = body(start);
    if (processed > 0) record(start, monotonic_ns(), static_cast<uint64_t>(processed));
  }
}

}  // namespace quad::dds
