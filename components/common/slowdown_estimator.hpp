// The machine-stall probe's second measure (README "Attribution"): a vCPU
// that runs slowly without being late. A hypervisor that takes the CPU in
// slices shorter than the probe's lateness threshold leaves every wake-up on
// time while everything on that CPU runs many times slower: traced on this
// VM, the probe's own 11 us run took 80-160 us for 5 ms in a row, each loop's
// step 10x its usual, and the DDS receive threads (below the loops) were
// starved into a 4.3 ms gap that lateness alone called software.
//
// On each wake-up the probe times a fixed piece of work (baseline_ns when the
// CPU is its own). A sample slower than kSlowFactor x baseline and by at
// least kMinLostNs is slow: its lost time is the excess, [start + baseline,
// end]. Two slow samples in a row (at most 1.5 probe periods apart) mean the
// CPU was slow in between too: the interval between them is credited with the
// mean of the two samples' lost share (1 - baseline / duration) of its length,
// placed just before the second. An isolated slow sample gets its own excess
// only. Pure: no clock, no I/O.
#pragma once
#include <algorithm>
#include <cstdint>

namespace quad {

struct LostInterval {
  bool any = false;
  int64_t start_ns = 0, end_ns = 0;  // CLOCK_MONOTONIC of the probe that measured it
  int64_t length_ns() const { return end_ns - start_ns; }
};

class SlowdownEstimator {
 public:
  // The work is arithmetic and reads of its own resident pages, no system
  // call, at the highest priority: only what takes the CPU or its TLB away
  // (the hypervisor, interrupts, TLB flushes) slows it, so twice its baseline
  // is already the machine's doing.
  static constexpr double kSlowFactor = 2.0;
  static constexpr int64_t kMinLostNs = 10'000;
  // baseline_ns: the work's duration on a free CPU (calibrated by the probe);
  // period_ns: the probe's period.
  SlowdownEstimator(int64_t baseline_ns, int64_t period_ns)
      : period_ns_(period_ns), baseline_avg_ns_(static_cast<double>(std::max<int64_t>(1, baseline_ns))) {}

  // The fixed work ran from start_ns to end_ns: the lost time to log, if any.
  LostInterval step(int64_t start_ns, int64_t end_ns) {
    const int64_t took = std::max<int64_t>(1, end_ns - start_ns);
    const int64_t base = baseline();
    LostInterval out;
    if (took < kSlowFactor * base || took - base < kMinLostNs) {
      // A free sample: the baseline follows slow drifts (frequency, cache), 1/16 a sample.
      baseline_avg_ns_ += (static_cast<double>(took) - baseline_avg_ns_) / 16.0;
      prev_slow_ = false;
      return out;
    }
    const double lost_share = 1.0 - static_cast<double>(base) / static_cast<double>(took);
    out.any = true;
    out.end_ns = end_ns;
    out.start_ns = start_ns + base;  // what the work itself lost
    if (prev_slow_ && start_ns - prev_end_ns_ <= period_ns_ + period_ns_ / 2 && start_ns > prev_end_ns_) {
      const auto between = static_cast<int64_t>(static_cast<double>(start_ns - prev_end_ns_) * 0.5 *
                                                (lost_share + prev_lost_share_));
      out.start_ns -= between;  // one interval: the share between, then the work's own excess
    }
    prev_slow_ = true;
    prev_end_ns_ = end_ns;
    prev_lost_share_ = lost_share;
    return out;
  }
  int64_t baseline() const { return static_cast<int64_t>(baseline_avg_ns_); }

 private:
  int64_t period_ns_;
  double baseline_avg_ns_;  // >= 1: the calibration, then the free samples' moving mean
  bool prev_slow_ = false;
  int64_t prev_end_ns_ = 0;
  double prev_lost_share_ = 0.0;
};

}  // namespace quad
