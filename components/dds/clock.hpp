// Monotonic time helpers (the nodes' clock; cores never read a clock).
#pragma once
#include <time.h>

#include <cstdint>

namespace quad::dds {

inline int64_t monotonic_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// One pause in a spin-wait: the core's hint that this is a busy loop (x86
// `pause`, arm `yield`), so a sibling hyperthread or the host gets the pipeline.
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__) || defined(__arm__)
  asm volatile("yield");
#endif
}

// Wall-clock time (CLOCK_REALTIME): only to print when something happened.
inline int64_t wall_ns() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// |interval between two wake-ups - the period| [us]: how the loops and the
// probe both measure their period error (one late wake-up counts twice: the
// long interval, then the short one), so that their p99s compare.
inline double period_error_us(int64_t start_ns, int64_t prev_start_ns, int64_t period_ns) {
  const int64_t error_ns = start_ns - prev_start_ns - period_ns;
  return static_cast<double>(error_ns < 0 ? -error_ns : error_ns) * 1e-3;
}

// The first instant after after_ns that lies offset_ns into a period of
// period_ns on this clock (k * period + offset): how a loop keeps a fixed
// phase to every other loop of the host that shares CLOCK_MONOTONIC.
inline int64_t next_phase_ns(int64_t after_ns, int64_t period_ns, int64_t offset_ns) {
  const int64_t r = ((after_ns - offset_ns) % period_ns + period_ns) % period_ns;
  return r == 0 ? after_ns : after_ns + (period_ns - r);
}

inline timespec to_timespec(int64_t ns) {
  timespec ts;
  ts.tv_sec = ns / 1000000000LL;
  ts.tv_nsec = ns % 1000000000LL;
  return ts;
}

}  // namespace quad::dds
