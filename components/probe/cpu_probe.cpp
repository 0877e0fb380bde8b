#include "cpu_probe.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <fstream>
#include <mutex>

#include "common/kernel_pass_tracker.hpp"
#include "common/slowdown_estimator.hpp"
#include "dds/clock.hpp"

namespace quad::probe {

using namespace quad::dds;

namespace {
constexpr int64_t kWorkNs = 5'000;  // the fixed work timed on each wake-up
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

}  // namespace

void SubsampledPeriodError::add(int64_t woke_ns, int64_t period_ns) {
  if (++count % every != 0) return;
  if (prev_ns > 0) histogram.add(period_error_us(woke_ns, prev_ns, every * period_ns));
  prev_ns = woke_ns;
}

void KernelDaemons::find() {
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

int64_t KernelDaemons::run_total_ns() const {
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

KernelDaemons::~KernelDaemons() {
  for (int fd : schedstat_fds) close(fd);
}

std::vector<std::unique_ptr<CpuProbe>> probes_for_allowed_cpus() {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  sched_getaffinity(0, sizeof allowed, &allowed);
  std::vector<std::unique_ptr<CpuProbe>> probes;
  for (int c = 0; c < CPU_SETSIZE && static_cast<int>(probes.size()) < StallLog::kMaxCpus; ++c) {
    if (!CPU_ISSET(c, &allowed)) continue;
    probes.push_back(std::make_unique<CpuProbe>());
    probes.back()->cpu = c;
  }
  return probes;
}

void add_measures(Node& node, const std::vector<std::unique_ptr<CpuProbe>>& probes, std::vector<std::unique_ptr<std::string>>* names) {
  for (const auto& p : probes) {
    CpuProbe* raw = p.get();
    const std::pair<const char*, LatencyHistogram CpuProbe::*> measures[] = {
        {"probe_lateness_cpu", &CpuProbe::lateness},
        {"probe_stalls_cpu", &CpuProbe::stalls},
        {"probe_slow_cpu", &CpuProbe::slow},
        {"probe_period_error_cpu", &CpuProbe::period_error},
    };
    for (const auto& [prefix, histogram] : measures) {
      names->push_back(std::make_unique<std::string>(prefix + std::to_string(raw->cpu)));
      node.add_measure(names->back()->c_str(), [raw, histogram = histogram] {
        std::lock_guard<PiMutex> lock(raw->mutex);
        return (raw->*histogram).stats();
      });
    }
  }
  // As a 200 / 100 Hz loop would see it: the worse CPU's (one measure each: a health message holds 12).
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
  if (probes.empty()) return;
  CpuProbe* first = probes.front().get();
  node.add_measure("probe_kdamond_passes", [first] {
    std::lock_guard<PiMutex> lock(first->mutex);
    return first->kdamond_passes.stats();
  });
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


}  // namespace quad::probe
