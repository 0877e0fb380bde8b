#pragma once
#include "clock.hpp"
#include "stall_log.hpp"

namespace quad::dds {

inline bool PeriodicLoop::sleep_until(int64_t release_ns, const std::atomic<bool>& stop) {
  if (!clock_->sleep_to(release_ns - spin_lead_ns_, stop)) return false;
  if (spin_lead_ns_ > 0) clock_->spin_to(release_ns);
  return true;
}

template <typename Wait>
bool PeriodicLoop::await_release(int64_t release_ns, const std::atomic<bool>& stop, Wait& wait) {
  if (input_wake_ns_ <= 0) return sleep_until(release_ns, stop);
  if (!clock_->sleep_to(release_ns - input_wake_ns_, stop)) return false;  // a late wake-up here costs nothing
  const bool arrived = wait(release_ns - spin_lead_ns_);
  if (stop.load(std::memory_order_relaxed)) return false;
  if (arrived) {
    std::lock_guard<PiMutex> lock(mutex_);
    ++input_wakes_;
  }
  clock_->spin_to(release_ns);
  return true;
}

template <typename Body>
void PeriodicLoop::run(const std::atomic<bool>& stop, Body&& body) {
  int64_t next = first_release(clock_->now_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    if (!sleep_until(next, stop)) return;
    const int64_t start = clock_->now_ns();
    body(start);
    const int64_t end = clock_->now_ns();
    record(start, end - start);
    advance(next, end);
  }
}

template <typename Wait, typename Body>
void PeriodicLoop::run_released(const std::atomic<bool>& stop, int64_t late_guard_ns, Wait&& wait, Body&& body) {
  int64_t next = first_release(clock_->now_ns());
  while (!stop.load(std::memory_order_relaxed)) {
    if (!await_release(next, stop, wait)) return;
    const int64_t start = clock_->now_ns();
    const int processed = body(start);
    int64_t end = clock_->now_ns();
    int64_t exec = end - start;
    const int64_t until = next + period_ns_ - late_guard_ns;
    bool came = processed > 0;
    if (!came && end < until && wait(until) && !stop.load(std::memory_order_relaxed)) {
      const int64_t late_start = clock_->now_ns();
      if (body(late_start) > 0) {
        came = true;
        std::lock_guard<PiMutex> lock(mutex_);
        ++late_;
      }
      end = clock_->now_ns();
      exec += end - late_start;
    }
    input_seen(came);
    record(start, exec);
    advance(next, end);
    if (retime_pending_) apply_retime(next, clock_->now_ns());
  }
}

template <typename Wait, typename Body>
void PeriodicLoop::run_triggered(const std::atomic<bool>& stop, Wait&& wait, Body&& body) {
  while (!stop.load(std::memory_order_relaxed)) {
    // Allow half a period of lateness before the fallback tick.
    const int64_t deadline = clock_->now_ns() + input_fallback_ns();
    wait(deadline);
    if (stop.load(std::memory_order_relaxed)) return;
    const int64_t start = clock_->now_ns();
    const int processed = body(start);
    if (processed > 0) record(start, clock_->now_ns() - start, static_cast<uint64_t>(processed));
  }
}

}  // namespace quad::dds
