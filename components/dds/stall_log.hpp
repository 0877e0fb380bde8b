// The machine-stall log (docs/timing.md#attribution): quad-probe's highest-priority
// thread per CPU wakes every 1 ms and writes each late wake-up here as a stall
// interval [due, woke] (CLOCK_MONOTONIC, the same clock in every process),
// and before each sleep when it is due next: a CPU whose probe is overdue now
// is stalled now. Every node maps the log read-only and asks, for each
// deadline miss and loop overrun, how much of the late interval the machine
// itself was stalled: a miss is `machine` when, without the stall, it would
// not have been one.
//
// A fixed-size ring per CPU in one shared-memory file per DDS domain
// (/dev/shm/quad_stalls.<domain>); one writer per ring, lock-free readers; no
// allocation or system call after open().
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <string>

namespace quad::dds {

class StallLog {
 public:
  static constexpr int kMaxCpus = 16;
  static constexpr int kRing = 1024;  // per CPU; ~10 s of stalls at 100 per second
  static constexpr uint32_t kMagic = 0x51535433;  // "QST3"
  static constexpr int64_t kProbePeriodNs = 1'000'000;  // quad-probe wakes every 1 ms
  static constexpr int64_t kLateNs = 100'000;  // a wake-up this late is a stall
  // A probe overdue by more than this is gone (killed), not stalled: its
  // CPU's ongoing stall is no longer credited.
  static constexpr int64_t kOverdueMaxNs = 1'000'000'000;

  struct Record {
    std::atomic<int64_t> start_ns{0};  // a late wake-up: when the probe was due; lost time: its start
    std::atomic<int64_t> end_ns{0};    // when it ran; lost time: its end
    std::atomic<int64_t> lead_in_ns{0};  // credited before start (see stalled_ns)
  };
  struct Shared {
    std::atomic<uint32_t> magic{0};
    std::atomic<uint32_t> cpus{0};
    std::atomic<uint64_t> count[kMaxCpus];  // records ever written per CPU
    std::atomic<int64_t> next_due_ns[kMaxCpus];  // when the CPU's probe is due next (0: none running)
    Record ring[kMaxCpus][kRing];
  };

  StallLog() = default;
  ~StallLog();
  StallLog(const StallLog&) = delete;
  StallLog& operator=(const StallLog&) = delete;

  static std::string path_for_domain(int domain_id);
  // The probe: creates (or takes over) the file. False with *why on failure.
  bool create(const std::string& path, std::string* why);
  // A node: maps the file read-only if the probe has created it (call again
  // later when it has not: cheap, from housekeeping).
  bool open_readonly(const std::string& path);
  // Over caller-owned memory (unit tests).
  void attach(Shared* memory) { shared_ = memory; }
  bool attached() const { return shared_ != nullptr && shared_->magic.load(std::memory_order_acquire) == kMagic; }

  // Probe side: one writer per CPU index. A late wake-up [due, woke].
  void record(int cpu, int64_t start_ns, int64_t end_ns);
  // Time the probe measured as lost while it ran on time (a slowed vCPU,
  // common/slowdown_estimator.hpp): credited as it is, no lead-in.
  void record_lost(int cpu, int64_t start_ns, int64_t end_ns);
  // Before each sleep: when the CPU's probe is due next (0 when it stops).
  void set_next_due(int cpu, int64_t due_ns);
  // The longest stall time any one CPU's log shows inside [from_ns, to_ns]
  // (the union of its records' overlaps with the interval) [ns]. 0 when no log.
  // The writer appends a CPU's records in order of their ends.
  // A late wake-up [due, woke] is credited with up to one probe period before
  // `due` (as much as its own length at most): the probe slept then and cannot
  // see when inside that sleep the CPU was taken. Lost time is credited as logged.
  // A stall still going on at to_ns (the CPU's probe overdue by kLateNs or
  // more, e.g. a gap on this CPU that another one's stall caused, seen before
  // that stall ended) is credited as a late wake-up at to_ns would be.
  int64_t stalled_ns(int64_t from_ns, int64_t to_ns) const;
  // A late interval [from_ns, to_ns] that exceeded its allowance by
  // excess_ns: machine when the stall inside it covers the excess.
  bool machine_caused(int64_t from_ns, int64_t to_ns, int64_t excess_ns) const {
    return attached() && excess_ns > 0 && stalled_ns(from_ns, to_ns) >= excess_ns;
  }
  void unlink_file();

 private:
  void write(int cpu, int64_t start_ns, int64_t end_ns, int64_t lead_in_ns);
  // A late wake-up's credit before it was due: the probe slept up to one
  // period then, and took the CPU back lateness_ns late (at most that much).
  static int64_t lead_in_ns(int64_t lateness_ns) { return std::min(lateness_ns, kProbePeriodNs); }
  Shared* shared_ = nullptr;
  bool mapped_ = false;
  std::string path_;
};

// This process's view of the log (opened by the Runtime for its domain, again
// from housekeeping until the probe has created it).
StallLog& process_stall_log();

}  // namespace quad::dds
