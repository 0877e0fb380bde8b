// The machine-stall probe's measurement, one per CPU (docs/timing.md#attribution):
// a thread pinned to its CPU at SCHED_FIFO wakes every 1 ms on an absolute
// schedule and measures its own lateness, as cyclictest does; it times ~5 us
// of fixed work (64 page reads and arithmetic) after each wake-up, so a vCPU
// slowed without being late shows too (common/slowdown_estimator.hpp); the
// first CPU's thread also polls the run time of the kernel's DAMON daemons
// (common/kernel_pass_tracker.hpp). Every late wake-up, slowed work and
// daemon pass goes into the shared stall log (dds/stall_log.hpp).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "common/histogram.hpp"
#include "dds/node.hpp"
#include "dds/pi_mutex.hpp"
#include "dds/stall_log.hpp"

namespace quad::probe {

constexpr int64_t kPeriodNs = dds::StallLog::kProbePeriodNs;  // 1 kHz: the period the log's credits assume
constexpr int64_t kThresholdNs = dds::StallLog::kLateNs;     // lateness recorded as a stall
constexpr int64_t kLongStallNs = 2'000'000;                 // summary.json stalls_over_2ms

// The period error of every n-th wake-up interval of n ms: what a loop at
// 1000/n Hz on this CPU, at the probe's priority, would measure. A loop's p99
// compares with this one at its own rate: rare machine events (a stall a few
// times a second) fill a tenth of the 1 kHz probe's 1 % but all of a 100 Hz
// loop's (docs/timing.md#attribution).
struct SubsampledPeriodError {
  explicit SubsampledPeriodError(int every) : every(every) {}
  void add(int64_t woke_ns, int64_t period_ns);
  int every;
  int64_t count = 0, prev_ns = 0;
  LatencyHistogram histogram;
};

struct CpuProbe {
  int cpu = 0;
  dds::PiMutex mutex;  // health reads the histograms at health_hz (SCHED_OTHER: the probe must not wait behind it)
  LatencyHistogram lateness, stalls, slow;
  LatencyHistogram period_error;  // |wake-up interval - 1 ms|, as the loops measure theirs (dds/clock.hpp)
  SubsampledPeriodError period_error_5ms{5}, period_error_10ms{10};  // as a 200 / 100 Hz loop's
  LatencyHistogram kdamond_passes;  // the first CPU's thread only: it polls the daemons
  std::thread thread;
};

// The kernel's DAMON daemons, each as its open /proc/PID/schedstat (whose
// first field is the thread's cumulative run time [ns]), found once at start.
struct KernelDaemons {
  std::vector<int> schedstat_fds;
  std::vector<std::string> names;

  KernelDaemons() = default;
  KernelDaemons(const KernelDaemons&) = delete;  // owns the descriptors
  KernelDaemons& operator=(const KernelDaemons&) = delete;
  ~KernelDaemons();
  void find();
  int64_t run_total_ns() const;  // their summed run time; one that went away adds 0
};

// One probe per CPU this process may use (at most the stall log's).
std::vector<std::unique_ptr<CpuProbe>> probes_for_allowed_cpus();

// Health measures per CPU (probe_lateness_cpuN, _stalls_, _slow_, _period_error_),
// the worse CPU's subsampled period errors and the first CPU's daemon passes.
// `names` keeps the measures' names (the node keeps their pointers).
void add_measures(dds::Node& node, const std::vector<std::unique_ptr<CpuProbe>>& probes, std::vector<std::unique_ptr<std::string>>* names);

// The probe loop of one CPU until g_stop. daemons: the kernel daemons to poll
// on this CPU's thread (nullptr: none). release_offset_ns: where in each
// 1 ms its wake-ups fall (-1: the start's phase).
void probe_cpu(CpuProbe& p, dds::StallLog& log, int priority, const KernelDaemons* daemons, int64_t release_offset_ns);

}  // namespace quad::probe
