// What a stage reports from a tick (a rejection, a mode change, a start):
// a fixed-size outbox the node drains into its health log and quadsim into
// its result. No allocation: a tick that overfills it loses the newest
// events and counts them.
#pragma once
#include <array>
#include <atomic>
#include <cstdarg>
#include <cstdint>
#include <cstdio>

namespace quad {

struct StageEvent {
  static constexpr int kLen = 112;
  double sim_time = 0.0;  // [s]
  bool notice = false;    // a line for the log only, not a health event
  char text[kLen] = {};
};

class EventOutbox {
 public:
  static constexpr int kCapacity = 8;  // events per tick, drained after each

  // An event (the node's health log and the log).
  __attribute__((format(printf, 3, 4))) void push(double sim_time, const char* format, ...) {
    va_list args;
    va_start(args, format);
    add(sim_time, false, format, args);
    va_end(args);
  }
  // A notice (the log only: a start, inputs complete).
  __attribute__((format(printf, 3, 4))) void notice(double sim_time, const char* format, ...) {
    va_list args;
    va_start(args, format);
    add(sim_time, true, format, args);
    va_end(args);
  }
  // Hands every pending event to f (oldest first) and empties the outbox.
  template <typename F> void drain(F&& f) {
    for (int i = 0; i < count_; ++i) f(events_[static_cast<size_t>(i)]);
    count_ = 0;
  }
  // The events lost since the last call (a tick that overfilled the outbox).
  uint64_t take_dropped() {
    const uint64_t n = dropped_;
    dropped_ = 0;
    return n;
  }

 private:
  void add(double sim_time, bool notice, const char* format, va_list args) {
    if (count_ == kCapacity) {
      ++dropped_;
      return;
    }
    StageEvent& e = events_[static_cast<size_t>(count_++)];
    e.sim_time = sim_time;
    e.notice = notice;
    std::vsnprintf(e.text, sizeof e.text, format, args);
  }

  std::array<StageEvent, kCapacity> events_{};
  int count_ = 0;
  uint64_t dropped_ = 0;
};

// Counts the samples an input rule rejects and says when one starts a run of
// them: one event per run, so a bad writer at 1 kHz does not flood the log.
// count() may be read from another thread (the node's health).
class RunLimitedReporter {
 public:
  // A rejected sample; true when it is the first since the last accepted one.
  bool reject() {
    count_.fetch_add(1, std::memory_order_relaxed);
    const bool first = !in_run_;
    in_run_ = true;
    return first;
  }
  void accept() { in_run_ = false; }
  uint64_t count() const { return count_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> count_{0};
  bool in_run_ = false;
};

}  // namespace quad
