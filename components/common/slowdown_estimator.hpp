// The machine-stall probe's second measure (docs/timing.md#attribution): a vCPU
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
// only.
//
// A starved episode (traced: docs/timing.md#starved-episodes): for
// 34 ms the chain's vCPU ran 5-10x slower, with a few free samples between
// the slow ones; the loops, above everything else the stack runs, then needed
// more than the CPU had, and the receive threads below them got 1.6 ms of the
// 34, so a sample waited the whole episode although only part of the CPU's
// time was lost. The stack is designed to leave half of each core free (stack
// CPU <= 50 %): a CPU delivering less than half its speed has no headroom
// left, and whatever runs below the top may wait for all of it. So a run of
// samples (its slow ones fewer than kRunEndFree free samples apart) with at
// least kEpisodeSlow slow samples and a mean speed (baseline / duration, its
// free samples included) below kStarvedSpeed is lost as a whole: from the end
// of the sample before the run to the end of its latest slow sample, credited
// as each slow sample arrives (the next slow one fills the free samples
// between). These records overlap the partial credits logged before the run
// qualified; the stall log counts their union (StallLog::stalled_ns).
// Pure: no clock, no I/O.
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
  // A starved episode: at least this many slow samples ...
  static constexpr int kEpisodeSlow = 4;
  // ... at a mean speed below this share of the free CPU's (the headroom the
  // stack is designed to leave) ...
  static constexpr double kStarvedSpeed = 0.5;
  // ... in a run that this many free samples in a row end (the traced
  // episode's CPU never idled while three in a row ran free).
  static constexpr int kRunEndFree = 4;

  // baseline_ns: the work's duration on a free CPU (calibrated by the probe);
  // period_ns: the probe's period.
  SlowdownEstimator(int64_t baseline_ns, int64_t period_ns)
      : period_ns_(period_ns), baseline_avg_ns_(static_cast<double>(std::max<int64_t>(1, baseline_ns))) {}

  // The fixed work ran from start_ns to end_ns: the lost time to log, if any.
  LostInterval step(int64_t start_ns, int64_t end_ns) {
    const int64_t took = std::max<int64_t>(1, end_ns - start_ns);
    const int64_t base = baseline();
    const bool slow = took >= kSlowFactor * base && took - base >= kMinLostNs;
    // Right after the previous sample (no skipped wake-up between).
    const bool follows = has_prev_ && start_ns > prev_end_ns_ && start_ns - prev_end_ns_ <= period_ns_ + period_ns_ / 2;
    const double speed = std::min(1.0, static_cast<double>(base) / static_cast<double>(took));
    const bool prev_slow = prev_slow_;
    const int64_t prev_end_ns = prev_end_ns_;
    track_run(slow, follows, speed, start_ns);
    has_prev_ = true;
    prev_slow_ = slow;
    prev_end_ns_ = end_ns;
    LostInterval out;
    if (!slow) {
      // A free sample: the baseline follows slow drifts (frequency, cache),
      // 1/16 a sample; not inside a run, whose free samples may still be
      // slowed up to 2x (17-19 us of 15 in the traced episode).
      if (run_samples_ == 0) baseline_avg_ns_ += (static_cast<double>(took) - baseline_avg_ns_) / 16.0;
      return out;
    }
    const double lost_share = 1.0 - speed;
    out.any = true;
    out.end_ns = end_ns;
    if (run_slow_ >= kEpisodeSlow && run_speed_sum_ < kStarvedSpeed * run_samples_) {
      out.start_ns = episode_ ? credited_until_ns_ : run_from_ns_;  // since the last credit, or the whole run
      episode_ = true;
      credited_until_ns_ = end_ns;
    } else {
      episode_ = false;
      out.start_ns = start_ns + base;  // what the work itself lost
      if (prev_slow && follows) {
        const auto between = static_cast<int64_t>(static_cast<double>(start_ns - prev_end_ns) * 0.5 *
                                                  (lost_share + prev_lost_share_));
        out.start_ns -= between;  // one interval: the share between, then the work's own excess
      }
    }
    prev_lost_share_ = lost_share;
    return out;
  }
  int64_t baseline() const { return static_cast<int64_t>(baseline_avg_ns_); }

 private:
  // The run the episode rule looks at (see the top), before prev_* move on.
  void track_run(bool slow, bool follows, double speed, int64_t start_ns) {
    if (run_samples_ > 0 && !follows) run_samples_ = 0;  // a skipped wake-up ends a run
    if (run_samples_ == 0) {
      if (!slow) return;
      run_from_ns_ = follows ? prev_end_ns_ : start_ns;  // the probe slept before it: from the sample before
      run_speed_sum_ = 0.0;
      run_slow_ = 0;
      run_free_in_row_ = 0;
      episode_ = false;
    }
    ++run_samples_;
    run_speed_sum_ += speed;
    if (slow) {
      ++run_slow_;
      run_free_in_row_ = 0;
    } else if (++run_free_in_row_ >= kRunEndFree) {
      run_samples_ = 0;
    }
  }

  int64_t period_ns_;
  double baseline_avg_ns_;  // >= 1: the calibration, then the free samples' moving mean
  bool has_prev_ = false;
  bool prev_slow_ = false;
  int64_t prev_end_ns_ = 0;
  double prev_lost_share_ = 0.0;
  int run_samples_ = 0;  // 0: no run
  int run_slow_ = 0;
  int run_free_in_row_ = 0;
  double run_speed_sum_ = 0.0;  // of the run's samples
  int64_t run_from_ns_ = 0;     // where its credit starts
  bool episode_ = false;        // the run qualified: each slow sample credits all since the last credit
  int64_t credited_until_ns_ = 0;
};

}  // namespace quad
