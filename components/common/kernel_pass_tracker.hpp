// The machine-stall probe's third measure (docs/timing.md#attribution): passes of
// the kernel's DAMON daemon (kdamond.N), the platform's memory monitoring and
// reclaim. Every ~512 ms on this VM a kdamond pass runs 1-12 ms on one CPU,
// rewriting accessed bits in every process's page tables; the stack's
// processes on the other CPU run up to ~8x slower meanwhile (ftrace: each
// 1 kHz loop's step, page-table refills on this paravirtual VM) while the
// probe itself, whose few pages the pass rarely touches, stays on time and
// fast. Measured over a 60 s figure8: every software miss of the chain's
// inputs (30 of 30) fell inside a kdamond pass, and a pass's run time covered
// the miss's excess in 29 of them.
//
// The probe reads the daemons' cumulative run time (schedstat) once per
// wake-up; the run time that advanced since the previous poll is machine
// time, placed just before this wake-up was due (so that it never overlaps
// the stall record of a late wake-up, which the lateness already logs).
// Polls with run time of at most kMinRunNs are the daemon's idle check-ins,
// not a pass. Consecutive polls with run time form one pass, reported when
// it ends (for summary.json's `machine.kdamond_passes`). Pure: no clock, no I/O.
#pragma once
#include <algorithm>
#include <cstdint>

#include "common/slowdown_estimator.hpp"

namespace quad {

struct KernelPassStep {
  LostInterval lost;          // the run time credited by this poll
  int64_t pass_ended_ns = 0;  // > 0: a pass ended before this poll, with this much run time
};

class KernelPassTracker {
 public:
  static constexpr int64_t kMinRunNs = 50'000;

  // due_ns: when this wake-up of the probe was due; run_total_ns: the daemons'
  // summed cumulative run time read now.
  KernelPassStep step(int64_t due_ns, int64_t run_total_ns) {
    KernelPassStep out;
    if (!started_) {
      started_ = true;
      prev_due_ns_ = due_ns;
      prev_run_ns_ = run_total_ns;
      return out;
    }
    // A daemon that went away (its total shrank) restarts the count.
    const int64_t ran = std::max<int64_t>(0, run_total_ns - prev_run_ns_);
    const int64_t span = std::max<int64_t>(0, due_ns - prev_due_ns_);
    prev_due_ns_ = due_ns;
    prev_run_ns_ = run_total_ns;
    if (ran <= kMinRunNs || span == 0) {
      if (pass_run_ns_ > 0) out.pass_ended_ns = pass_run_ns_;
      pass_run_ns_ = 0;
      return out;
    }
    const int64_t credited = std::min(ran, span);
    out.lost.any = true;
    out.lost.end_ns = due_ns;
    out.lost.start_ns = due_ns - credited;
    pass_run_ns_ += credited;
    return out;
  }

 private:
  bool started_ = false;
  int64_t prev_due_ns_ = 0;
  int64_t prev_run_ns_ = 0;
  int64_t pass_run_ns_ = 0;  // run time of the pass in progress
};

}  // namespace quad
