#pragma once
#include <time.h>

#include "clock.hpp"
#include "stall_log.hpp"

namespace quad::dds {

inline bool PeriodicLoop::sleep_to(int64_t t_ns, const std::atomic<bool>& stop) {
  const timespec ts = to_timespec(t_ns);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (stop.load(std::memory_order_relaxed)) return false;
  }
  return true;
}

inline void PeriodicLoop::spin_to(int64_t t_ns) {
  while (monotonic_ns() < t_ns) cpu_relax();
}

inline bool PeriodicLoop::sleep_until(int64_t release_ns, const std::atomic<bool>& stop) {
  if (!sleep_to(release_ns - spin_lead_ns_, stop)) return false;
  if (spin_lead_ns_ > 0) spin_to(release_ns);
  return true;
}

template <typename Wait>
bool PeriodicLoop::await_release(int64_t release_ns, const std::atomic<bool>& stop, Wait& wait) {
  if (input_wake_ns_ <= 0) return sleep_until(release_ns, stop);
  if (!sleep_to(release_ns - input_wake_ns_, stop)) return false;  // a late wake-up here costs nothing
  const bool arrived = wait(release_ns - spin_lead_ns_);
  if (stop.load(std::memory_order_relaxed)) return false;
  if (arrived) {
    std::lock_guard<PiMutex> lock(mutex_);
    ++input_wakes_;
  }
  spin_to(release_ns);
  return true;
}

template <typename Body>
void PeriodicLoop::run(const std::atomic<bool>& stop, Body&& body) {
  int64_t next = first_release(monotonic_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    if (!sleep_until(next, stop)) return;
    const int64_t start = monotonic_ns();
    body(start);
    const int64_t end = monotonic_ns();
    record(start, end - start);
    advance(next, end);
  }
}

template <typename Wait, typename Body>
void PeriodicLoop::run_released(const std::atomic<bool>& stop, int64_t late_guard_ns, Wait&& wait, Body&& body) {
  int64_t next = first_release(monotonic_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    if (!await_release(next, stop, wait)) return;
    const int64_t start = monotonic_ns();
    const int processed = body(start);
    int64_t end = monotonic_ns();
    int64_t exec = end - start;
    const int64_t until = next + period_ns_ - late_guard_ns;
    bool came = processed > 0;
    if (!came && end < until && wait(until) && !stop.load(std::memory_order_relaxed)) {
      const int64_t late_start = monotonic_ns();
      if (body(late_start) > 0) {
        came = true;
        std::lock_guard<PiMutex> lock(mutex_);
        ++late_;
      }
      end = monotonic_ns();
      exec += end - late_start;
    }
    input_seen(came);
    record(start, exec);
    advance(next, end);
    if (retime_pending_) apply_retime(next, monotonic_ns());
  }
}

template <typename Wait, typename Body>
void PeriodicLoop::run_triggered(const std::atomic<bool>& stop, Wait&& wait, Body&& body) {
  while (!stop.load(std::memory_order_relaxed)) {
    // Allow half a period of lateness before the fallback tick.
    const int64_t deadline = monotonic_ns() + input_fallback_ns();
    wait(deadline);
    if (stop.load(std::memory_order_relaxed)) return;
    const int64_t start = monotonic_ns();
    const int processed = body(start);
    if (processed > 0) record(start, monotonic_ns() - start, static_cast<uint64_t>(processed));
  }
}

}  // namespace quad::dds
