// Periodic loop: absolute-time clock_nanosleep(TIMER_ABSTIME) on
// CLOCK_MONOTONIC, optional SCHED_FIFO and mlockall (falls back with a
// warning where not permitted). Measures period error (actual - nominal),
// execution time and overruns in fixed-memory histograms.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <vector>
#include <sys/types.h>

#include "../common/histogram.hpp"
#include "../common/starvation_guard.hpp"
#include "clock.hpp"
#include "pi_mutex.hpp"

namespace quad::dds {

struct RealtimeOptions {
  bool enable = false;  // SCHED_FIFO + mlockall + the wake-latency request
  int priority = 80;
  // PM QoS request on /dev/cpu_dma_latency while the process lives (-1: none).
  // 0 keeps the CPUs out of idle states they wake from slowly: on this VM the
  // 1 kHz loop's period error p99 drops from ~120 us to ~17 us (docs/realtime.md#real-time-set-up).
  int wake_latency_us = 0;
  // The stack of the threads started from here on [KiB] (0: the system's):
  // mlockall locks each whole (runtime.thread_stack_kib).
  int thread_stack_kib = 0;
};

// Applies SCHED_FIFO/mlockall to the calling thread and places the
// wake-latency request; returns a warning text for what was not permitted
// (empty on success or when disabled).
std::string apply_realtime(const RealtimeOptions& options);
// The calling thread's policy: SCHED_FIFO at `priority` (1..99), SCHED_OTHER
// for 0. Returns a warning where not permitted (empty on success).
std::string set_thread_priority(int priority);
// Pins every thread of the process (and so the threads started later) to the
// CPUs of a runtime.cpus spec (common/cpu_list.hpp). Returns a warning (empty
// when fine); *applied is the CPU list used (empty: not pinned).
std::string apply_cpu_affinity(const std::string& spec, std::string* applied);
// The same for the threads `tids` alone (a component of a vehicle process).
std::string apply_cpu_affinity(const std::string& spec, std::string* applied, const std::vector<pid_t>& tids);
// Every thread of the process but those listed: SCHED_FIFO at `priority`
// (SCHED_OTHER for 0). Returns a warning (empty when fine).
std::string set_other_threads_priority(int priority, const std::vector<pid_t>& except);

// The clock a PeriodicLoop reads and sleeps on: CLOCK_MONOTONIC in every
// node; a test drives the loop's logic on a clock of its own (no sleeps,
// exact assertions, docs/testing.md#loop-logic).
class LoopClock {
 public:
  virtual ~LoopClock() = default;
  virtual int64_t now_ns() = 0;
  // Absolute-time sleep to t_ns; false when stop was set meanwhile (a signal).
  virtual bool sleep_to(int64_t t_ns, const std::atomic<bool>& stop) = 0;
  // Busy-wait to t_ns.
  virtual void spin_to(int64_t t_ns) = 0;
};
// clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC, retried on EINTR.
LoopClock& monotonic_loop_clock();

struct LoopStats {
  HistogramStats period_error;  // |actual period - nominal| [us]
  HistogramStats exec_time;     // body execution time [us]
  uint64_t ticks = 0, overruns = 0;
  uint64_t overruns_machine = 0;  // of the overruns, those a machine stall explains (stall_log.hpp)
  uint64_t late = 0;              // run_released: releases that took their input on its late arrival
  uint64_t retimes = 0;           // retime(): releases moved to a new offset (position, trajectory)
  uint64_t input_wakes = 0;       // set_input_wake: releases whose input came before the spin lead's start
  uint64_t starved_yields = 0;    // set_starvation_yield: times the loop dropped to its inputs' priority
  double rate_hz = 0.0;         // achieved, over the whole run
};

class PeriodicLoop {
 public:
  explicit PeriodicLoop(double rate_hz, LoopClock& clock = monotonic_loop_clock())
      : period_ns_(static_cast<int64_t>(1e9 / rate_hz + 0.5)), clock_(&clock) {}
  // After a stall of up to `periods`, run the missed ticks back to back instead
  // of skipping them (the plant: its clock must keep up with wall time).
  void set_catch_up(int periods) { catch_up_ = periods; }
  int64_t period_ns() const { return period_ns_; }
  // How long run_triggered waits for its input before a tick without it.
  int64_t input_fallback_ns() const { return period_ns_ + period_ns_ / 2; }
  // Releases run()'s ticks at k * period + offset of CLOCK_MONOTONIC (the
  // clock every process of the host shares): loops of several processes at
  // the same rate keep fixed phases to each other (runtime.trigger=phased).
  void set_release_offset(int64_t offset_ns) { aligned_ = true; offset_ns_ = offset_ns % period_ns_; }
  // Moves a running loop's releases to offset_ns (from its body; run_released
  // applies it after the tick): the next release is the one at the new offset
  // nearest to the one due, or the first after now when that has passed.
  void retime(int64_t offset_ns) {
    pending_offset_ns_ = offset_ns % period_ns_;
    retime_pending_ = true;
  }
  // Sleeps to lead_ns before each release and spins the rest (clamped to
  // [0, period / 2]): a timer wake-up late by up to lead_ns no longer delays
  // the tick, for lead_ns of CPU a release. On this VM a timer that expires on
  // an idle vCPU is late by tens to hundreds of us now and then (docs/timing.md#attribution); a 100 Hz loop at 50 us: lateness p99 34 -> 0.1 us for
  // 0.5 % of a core (docs/realtime.md#spin-lead). 0 (the default): sleep only.
  void set_spin_lead(int64_t lead_ns) { spin_lead_ns_ = std::clamp<int64_t>(lead_ns, 0, period_ns_ / 2); }
  int64_t spin_lead_ns() const { return spin_lead_ns_; }
  // run_released only: from window_ns before each release the loop waits for
  // its input, not for a timer (wait(release - spin lead)), and spins to the
  // release from the input's arrival (or from the wait's end, as the spin
  // lead). An input on time then wakes the loop ahead of its release (its
  // receive thread's hand-over on the same CPU), so a timer interrupt that
  // the host delivers late no longer delays the tick; and the spin starts
  // after the input, so it never holds that input's receive thread (a longer
  // spin lead did: docs/realtime.md#spin-lead). Costs the time from the arrival to
  // the release, at most window_ns, a release. Clamped to [0, period / 2]; 0:
  // off (the timer, as run()).
  void set_input_wake(int64_t window_ns) { input_wake_ns_ = std::clamp<int64_t>(window_ns, 0, period_ns_ / 2); }
  int64_t input_wake_ns() const { return input_wake_ns_; }
  // The loop thread drops from loop_priority to yield_priority (its receive
  // threads') once its input has missed after_releases releases in a row, and
  // returns after recover_releases releases with input in a row
  // (common/starvation_guard.hpp, docs/realtime.md#starved-inputs): a loop above its
  // inputs' delivery never keeps the CPU from it for longer than that. Off
  // unless 0 < yield_priority < loop_priority and after_releases > 0.
  // run_released reports its releases itself; any other loop's body calls
  // input_seen() once a tick, on the loop thread.
  void set_starvation_yield(int loop_priority, int yield_priority, int after_releases, int recover_releases) {
    const bool on = after_releases > 0 && yield_priority > 0 && yield_priority < loop_priority;
    guard_ = StarvationGuard(on ? after_releases : 0, recover_releases);
    loop_priority_ = loop_priority;
    yield_priority_ = yield_priority;
  }
  // This release's input came (true) or not; applies the guard's change to the
  // calling thread (one system call on a change only).
  void input_seen(bool came);
  // The first release of an aligned loop after now_ns + period (else now_ns + period).
  int64_t first_release(int64_t now_ns) const {
    const int64_t next = now_ns + period_ns_;
    return aligned_ ? next_phase_ns(next, period_ns_, offset_ns_) : next;
  }

  // Calls body(tick_start_ns) every period until `stop` is set. An overrun
  // (a tick ending after the next one was due) skips the missed wake-ups,
  // unless catch-up is set and the stall is shorter than that.
  template <typename Body>
  void run(const std::atomic<bool>& stop, Body&& body);

  // Input-triggered variant: wait(deadline_ns) blocks until the primary input
  // arrives (true) or the deadline passes (false); body(now) runs on every
  // wake-up and returns how many input samples it processed (a burst after a
  // stall may bring several): those count as ticks. The rate is then the
  // input's, enforced by the reader deadline.
  template <typename Wait, typename Body>
  void run_triggered(const std::atomic<bool>& stop, Wait&& wait, Body&& body);

  // Timer-released with a late-input fallback (runtime.trigger=phased): on
  // each release body(now) returns how many input samples it processed; when
  // none had come, wait(until_ns) blocks until one arrives or until_ns (the
  // next release less late_guard_ns) passes, and on an arrival body runs again
  // at once: a sample later than its release is taken when it comes, not a
  // period later (a late hop then adds its lateness to the chain, not a whole
  // period). The execution time excludes the wait; stats().late counts them.
  template <typename Wait, typename Body>
  void run_released(const std::atomic<bool>& stop, int64_t late_guard_ns, Wait&& wait, Body&& body);

  LoopStats stats() const;

 private:
  // Absolute-time sleep to release_ns (to spin_lead_ns_ before it, then a
  // spin); false when stop was set meanwhile (a signal). Never returns
  // before release_ns.
  bool sleep_until(int64_t release_ns, const std::atomic<bool>& stop);
  // run_released's wait for its release: sleep_until, or with an input wake
  // the timer to the window, wait(release - spin lead), the spin (false: stop).
  template <typename Wait>
  bool await_release(int64_t release_ns, const std::atomic<bool>& stop, Wait& wait);
  void record(int64_t start_ns, int64_t exec_ns, uint64_t ticks = 1);
  // After a timer tick that ended at end_ns: the next release, an overrun counted
  // (and skipped past unless catch-up covers it).
  void advance(int64_t& next_ns, int64_t end_ns);
  // A pending retime() applied to the release next_ns (now_ns: the time).
  void apply_retime(int64_t& next_ns, int64_t now_ns);
  int64_t period_ns_;
  LoopClock* clock_;
  int catch_up_ = 0;
  int64_t spin_lead_ns_ = 0;
  int64_t input_wake_ns_ = 0;
  StarvationGuard guard_{0, 1};
  int loop_priority_ = 0, yield_priority_ = 0;
  bool aligned_ = false;
  int64_t offset_ns_ = 0;
  bool retime_pending_ = false;
  int64_t pending_offset_ns_ = 0;
  // How far the last retime moved the next release: that interval's period
  // error is measured against period + shift (a planned move is not jitter;
  // stats().retimes counts them).
  int64_t retime_shift_ns_ = 0;
  mutable PiMutex mutex_;  // stats are read by the health publisher at 2 Hz (housekeeping: priority-inheriting)
  LatencyHistogram period_error_, exec_time_;
  uint64_t ticks_ = 0, overruns_ = 0, overruns_machine_ = 0, late_ = 0, retimes_ = 0, input_wakes_ = 0, starved_yields_ = 0;
  int64_t first_ns_ = 0, last_start_ns_ = 0;
};

}  // namespace quad::dds

#include "periodic_loop_impl.hpp"
