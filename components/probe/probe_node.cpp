// quad-probe: the machine-stall probe (docs/timing.md#attribution). One thread per
// CPU this process may use, pinned to it at SCHED_FIFO runtime.rt_priority
// (99 from deploy/up.sh: above everything of the stack), wakes every 1 ms on
// an absolute schedule and measures its own lateness, as cyclictest does.
// Nothing of the stack can delay it, so its lateness is the machine's (a
// descheduled vCPU, the hypervisor, the kernel). Every wake-up later than
// probe_threshold_us goes into the shared stall log (components/dds/
// stall_log.hpp) where the nodes classify their deadline misses and overruns;
// health carries the lateness per CPU (probe_lateness_cpuN) and the stalls of
// 2 ms and more (probe_stalls_cpuN), which the recorder turns into
// summary.json's `machine` section. On each wake-up it also times ~5 us of
// fixed work (64 page reads and arithmetic): a vCPU slowed without being late
// (common/slowdown_estimator.hpp) shows there, and its lost time goes into
// the stall log too (probe_slow_cpuN: the lost intervals, `machine.slowdowns`).
// The first CPU's thread also polls the run time of the kernel's DAMON
// daemons (kdamond.N) after its work: their passes slow the stack's other CPU
// (common/kernel_pass_tracker.hpp) and are machine time in the stall log too
// (probe_kdamond_passes: each pass's run time, `machine.kdamond_passes`).
#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "common/kernel_pass_tracker.hpp"
#include "common/slowdown_estimator.hpp"
#include "dds/clock.hpp"
#include "dds/node.hpp"
#include "dds/pi_mutex.hpp"
#include "dds/stall_log.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

constexpr int64_t kPeriodNs = StallLog::kProbePeriodNs;  // 1 kHz: the period the log's credits assume
constexpr int64_t kThresholdNs = StallLog::kLateNs;  // lateness recorded as a stall
constexpr int64_t kLongStallNs = 2'000'000;   // summary.json stalls_over_2ms

constexpr int64_t kWorkNs = 5'000;            // the fixed work timed on each wake-up

// The period error of every n-th wake-up interval of n ms: what a loop at
// 1000/n Hz on this CPU, at the probe's priority, would measure. A loop's p99
// compares with this one at its own rate: rare machine events (a stall a few
// times a second) fill a tenth of the 1 kHz probe's 1 % but all of a 100 Hz
// loop's (docs/timing.md#attribution).
struct SubsampledPeriodError {
  explicit SubsampledPeriodError(int every) : every(every) {}
  void add(int64_t woke_ns, int64_t period_ns) {
    if (++count % every != 0) return;
    if (prev_ns > 0) histogram.add(period_error_us(woke_ns, prev_ns, every * period_ns));
    prev_ns = woke_ns;
  }
  int every;
  int64_t count = 0, prev_ns = 0;
  LatencyHistogram histogram;
};

struct CpuProbe {
  int cpu = 0;
  PiMutex mutex;  // health reads the histograms at health_hz (SCHED_OTHER: the probe must not wait behind it)
  LatencyHistogram lateness, stalls, slow;
  // |wake-up interval - 1 ms|, as the loops measure theirs (dds/clock.hpp).
  LatencyHistogram period_error;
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

  void find() {
    DIR* proc = opendir("/proc");
    if (proc == nullptr) return;
    while (const dirent* e = readdir(proc)) {
      if (e->d_name[0] < '1' || e->d_name[0] > '9') continue;
      std::ifstream comm(std::string("/proc/") + e->d_name + "/comm");
      std::string name;
      if (!std::getline(comm, name) || name.rfind("kdamond", 0) != 0) continue;
      const int fd = open((std::string("/proc/") + e->d_name + "/schedstat").c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) continue;
      schedstat_fds.push_back(fd);
      names.push_back(name + " (pid " + e->d_name + ")");
    }
    closedir(proc);
  }
  // Their summed run time [ns]; a daemon that went away (read fails) adds 0.
  int64_t run_total_ns() const {
    int64_t total = 0;
    char buf[96];
    for (int fd : schedstat_fds) {
      const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
      if (n <= 0) continue;
      buf[n] = '\0';
      total += std::strtoll(buf, nullptr, 10);
    }
    return total;
  }
  ~KernelDaemons() {
    for (int fd : schedstat_fds) close(fd);
  }
};

// The fixed work: one read in each of kWorkPages pages, then a dependent
// chain the compiler cannot shorten. The reads make it feel what the loops
// feel after a TLB flush (on this paravirtual VM a refill is expensive: the
// loops ran ~8x slower through the kernel's DAMON passes, docs/timing.md#attribution),
// the chain what takes the CPU itself.
constexpr int kWorkPages = 64;
constexpr size_t kPageBytes = 4096;
uint64_t work(int iterations, const uint8_t* pages) {
  uint64_t x = 0x9E3779B97F4A7C15ull;
  for (int p = 0; p < kWorkPages; ++p) x += pages[p * kPageBytes + (x & 63)];
  for (int i = 0; i < iterations; ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
  }
  return x;
}
volatile uint64_t g_work_sink = 0;

// The work's duration on this CPU: the fastest of 50 tries (its own speed,
// whatever else ran meanwhile).
int64_t fastest_work_ns(int iterations, const uint8_t* pages) {
  int64_t fastest = INT64_MAX;
  for (int k = 0; k < 50; ++k) {
    const int64_t t0 = monotonic_ns();
    g_work_sink = work(iterations, pages);
    fastest = std::min(fastest, monotonic_ns() - t0);
  }
  return fastest;
}

// Iterations that take ~kWorkNs here, and how long they take.
std::pair<int, int64_t> calibrate_work(const uint8_t* pages) {
  constexpr int kTry = 1000;
  const int64_t tried = std::max<int64_t>(1, fastest_work_ns(kTry, pages));
  const int iterations = static_cast<int>(std::max<int64_t>(100, kTry * kWorkNs / tried));
  return {iterations, fastest_work_ns(iterations, pages)};
}

// daemons: the kernel daemons to poll on this CPU's thread (nullptr: none).
// release_offset_ns: where in each 1 ms its wake-ups fall (-1: the start's phase).
void probe_cpu(CpuProbe& p, StallLog& log, int priority, const KernelDaemons* daemons, int64_t release_offset_ns) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(p.cpu, &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) spdlog::warn("probe cpu{}: cannot pin", p.cpu);
  const std::string w = set_thread_priority(priority);
  if (!w.empty()) spdlog::warn("probe cpu{}: {}", p.cpu, w);
  std::vector<uint8_t> pages(kWorkPages * kPageBytes, 1);  // touched: resident (and locked by mlockall)
  const auto [iterations, work_ns] = calibrate_work(pages.data());
  spdlog::info("probe cpu{}: {} iterations of fixed work take {} us here", p.cpu, iterations, work_ns / 1000.0);
  SlowdownEstimator slowdown(work_ns, kPeriodNs);
  KernelPassTracker passes;
  int64_t due = monotonic_ns() + kPeriodNs;
  if (release_offset_ns >= 0) due = next_phase_ns(due, kPeriodNs, release_offset_ns);
  int64_t prev_woke = 0;  // 0: no interval yet
  while (!g_stop.load(std::memory_order_relaxed)) {
    log.set_next_due(p.cpu, due);
    const timespec ts = to_timespec(due);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t woke = monotonic_ns();
    const int64_t late = woke - due;
    // The log wants each CPU's records in order of their ends: the daemons'
    // pass (ends at due), the late wake-up (at woke), the slowed work (after).
    KernelPassStep pass;
    if (daemons != nullptr) {
      pass = passes.step(due, daemons->run_total_ns());
      if (pass.lost.any) log.record_lost(p.cpu, pass.lost.start_ns, pass.lost.end_ns);
    }
    if (late >= kThresholdNs) log.record(p.cpu, due, woke);
    const int64_t work_start = monotonic_ns();
    g_work_sink = work(iterations, pages.data());
    const LostInterval lost = slowdown.step(work_start, monotonic_ns());
    if (lost.any) log.record_lost(p.cpu, lost.start_ns, lost.end_ns);
    {
      std::lock_guard<PiMutex> lock(p.mutex);
      p.lateness.add(late * 1e-3);
      if (late >= kLongStallNs) p.stalls.add(late * 1e-3);
      if (lost.any) p.slow.add(lost.length_ns() * 1e-3);
      if (pass.pass_ended_ns > 0) p.kdamond_passes.add(pass.pass_ended_ns * 1e-3);
      if (prev_woke > 0) p.period_error.add(period_error_us(woke, prev_woke, kPeriodNs));
      p.period_error_5ms.add(woke, kPeriodNs);
      p.period_error_10ms.add(woke, kPeriodNs);
    }
    prev_woke = woke;
    due += kPeriodNs;
    if (woke - due > kPeriodNs) due += (woke - due) / kPeriodNs * kPeriodNs;  // after a stall: keep the phase, skip
  }
  log.set_next_due(p.cpu, 0);  // stopped: its CPU's silence from now on is not a stall
}

}  // namespace

int main(int argc, char** argv) {
  NodeOptions opts = parse_node_args(argc, argv, "quad-probe",
      "The machine-stall probe: a SCHED_FIFO thread per CPU (runtime.rt_priority) waking at 1 kHz;\n"
      "its late wake-ups go into /dev/shm/quad_stalls.<domain> for the nodes' miss classification.");
  // Its threads place themselves, one per CPU: never the whole process on one.
  opts.profile.runtime.placement["probe"] = "none";
  return run_guarded([&]() -> int {
    // The published measures' names: add_measure keeps each name's pointer, so
    // they outlive the node, in a deque (which never moves what it holds).
    std::deque<std::string> measure_names;
    Node node("probe", opts);
    StallLog log;
    std::string why;
    if (!log.create(StallLog::path_for_domain(node.runtime().domain_id()), &why)) {
      spdlog::error("{}", why);
      return 1;
    }
    cpu_set_t allowed;
    CPU_ZERO(&allowed);
    sched_getaffinity(0, sizeof allowed, &allowed);
    std::vector<std::unique_ptr<CpuProbe>> probes;
    for (int c = 0; c < CPU_SETSIZE && static_cast<int>(probes.size()) < StallLog::kMaxCpus; ++c) {
      if (!CPU_ISSET(c, &allowed)) continue;
      auto p = std::make_unique<CpuProbe>();
      p->cpu = c;
      probes.push_back(std::move(p));
    }
    for (auto& p : probes) {
      CpuProbe* raw = p.get();
      const std::string cpu = std::to_string(raw->cpu);
      const std::pair<const char*, LatencyHistogram CpuProbe::*> measures[] = {
          {"probe_lateness_cpu", &CpuProbe::lateness},
          {"probe_stalls_cpu", &CpuProbe::stalls},
          {"probe_slow_cpu", &CpuProbe::slow},
          {"probe_period_error_cpu", &CpuProbe::period_error},
      };
      for (const auto& [prefix, histogram] : measures) {
        measure_names.push_back(prefix + cpu);
        node.add_measure(measure_names.back().c_str(), [raw, histogram = histogram] {
          std::lock_guard<PiMutex> lock(raw->mutex);
          return (raw->*histogram).stats();
        });
      }
    }
    // As a 200 / 100 Hz loop would see it: the worse CPU's (one measure each:
    // a health message holds 12).
    const std::pair<const char*, SubsampledPeriodError CpuProbe::*> subsampled[] = {
        {"probe_period_error_5ms", &CpuProbe::period_error_5ms},
        {"probe_period_error_10ms", &CpuProbe::period_error_10ms},
    };
    for (const auto& [name, measure] : subsampled) {
      node.add_measure(name, [&probes, measure = measure] {
        HistogramStats worst;
        for (const auto& p : probes) {
          std::lock_guard<PiMutex> lock(p->mutex);
          const HistogramStats s = ((*p).*measure).histogram.stats();
          if (s.p99_us >= worst.p99_us) worst = s;
        }
        return worst;
      });
    }
    KernelDaemons daemons;
    daemons.find();
    if (daemons.names.empty()) spdlog::info("no kdamond thread: no DAMON passes to log");
    for (const auto& name : daemons.names) spdlog::info("polling {}: its passes are machine time", name);
    if (!probes.empty()) {
      CpuProbe* first = probes.front().get();
      node.add_measure("probe_kdamond_passes", [first] {
        std::lock_guard<PiMutex> lock(first->mutex);
        return first->kdamond_passes.stats();
      });
    }
    const int priority = node.profile().runtime.realtime ? node.profile().runtime.rt_priority : 0;
    // Where in the ms it wakes: runtime.probe_release_us after the plant's release (params.hpp: why it matters), -1 free.
    const Profile& profile = node.profile();
    const int64_t release_offset_ns = profile.runtime.probe_release_us < 0
                                          ? -1
                                          : after_plant_release_ns(profile, profile.runtime.probe_release_us) % kPeriodNs;
    node.start();
    for (auto& p : probes) {
      CpuProbe* raw = p.get();
      const KernelDaemons* polled = (raw == probes.front().get() && !daemons.schedstat_fds.empty()) ? &daemons : nullptr;
      raw->thread = std::thread([raw, &log, priority, polled, release_offset_ns] {
        probe_cpu(*raw, log, priority, polled, release_offset_ns);
      });
    }
    spdlog::info("probing {} CPU(s) at 1 kHz, FIFO {}, {}, stalls >= {} us logged", probes.size(), priority,
                 release_offset_ns < 0 ? std::string("at its start's phase")
                                       : "released " + std::to_string(release_offset_ns / 1000) + " us into each ms",
                 kThresholdNs / 1000);
    while (!node.stop_requested() && !g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    g_stop.store(true);
    for (auto& p : probes) p->thread.join();
    node.finish();
    log.unlink_file();
    return 0;
  });
}
