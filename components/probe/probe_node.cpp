// quad-probe: the machine-stall probe (README "Attribution"). One thread per
// CPU this process may use, pinned to it at SCHED_FIFO runtime.rt_priority
// (99 from deploy/up.sh: above everything of the stack), wakes every 1 ms on
// an absolute schedule and measures its own lateness, as cyclictest does.
// Nothing of the stack can delay it, so its lateness is the machine's (a
// descheduled vCPU, the hypervisor, the kernel). Every wake-up later than
// probe_threshold_us goes into the shared stall log (components/dds/
// stall_log.hpp) where the nodes classify their deadline misses and overruns;
// health carries the lateness per CPU (probe_lateness_cpuN) and the stalls of
// 2 ms and more (probe_stalls_cpuN), which the recorder turns into
// summary.json's `machine` section.
#include <pthread.h>
#include <sched.h>
#include <spdlog/spdlog.h>

#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "dds/clock.hpp"
#include "dds/node.hpp"
#include "dds/pi_mutex.hpp"
#include "dds/stall_log.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

constexpr int64_t kPeriodNs = 1'000'000;      // 1 kHz
constexpr int64_t kThresholdNs = 100'000;     // lateness recorded as a stall
constexpr int64_t kLongStallNs = 2'000'000;   // summary.json stalls_over_2ms

struct CpuProbe {
  int cpu = 0;
  std::string lateness_name, stalls_name;
  PiMutex mutex;  // health reads the histograms at health_hz (SCHED_OTHER: the probe must not wait behind it)
  LatencyHistogram lateness, stalls;
  std::thread thread;
};

void probe_cpu(CpuProbe& p, StallLog& log, int priority) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(p.cpu, &set);
  if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) != 0) spdlog::warn("probe cpu{}: cannot pin", p.cpu);
  const std::string w = set_thread_priority(priority);
  if (!w.empty()) spdlog::warn("probe cpu{}: {}", p.cpu, w);
  int64_t due = monotonic_ns() + kPeriodNs;
  while (!g_stop.load(std::memory_order_relaxed)) {
    const timespec ts = to_timespec(due);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    }
    const int64_t woke = monotonic_ns();
    const int64_t late = woke - due;
    if (late >= kThresholdNs) log.record(p.cpu, due, woke);
    {
      std::lock_guard<PiMutex> lock(p.mutex);
      p.lateness.add(late * 1e-3);
      if (late >= kLongStallNs) p.stalls.add(late * 1e-3);
    }
    due += kPeriodNs;
    if (woke - due > kPeriodNs) due += (woke - due) / kPeriodNs * kPeriodNs;  // after a stall: keep the phase, skip
  }
}

}  // namespace

int main(int argc, char** argv) {
  NodeOptions opts = parse_node_args(argc, argv, "quad-probe",
      "The machine-stall probe: a SCHED_FIFO thread per CPU (runtime.rt_priority) waking at 1 kHz;\n"
      "its late wake-ups go into /dev/shm/quad_stalls.<domain> for the nodes' miss classification.");
  // Its threads place themselves, one per CPU: never the whole process on one.
  opts.profile.runtime.placement["probe"] = "none";
  return run_guarded([&]() -> int {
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
      p->lateness_name = "probe_lateness_cpu" + std::to_string(c);
      p->stalls_name = "probe_stalls_cpu" + std::to_string(c);
      probes.push_back(std::move(p));
    }
    for (auto& p : probes) {
      CpuProbe* raw = p.get();
      node.add_measure(raw->lateness_name.c_str(), [raw] {
        std::lock_guard<PiMutex> lock(raw->mutex);
        return raw->lateness.stats();
      });
      node.add_measure(raw->stalls_name.c_str(), [raw] {
        std::lock_guard<PiMutex> lock(raw->mutex);
        return raw->stalls.stats();
      });
    }
    const int priority = node.profile().runtime.realtime ? node.profile().runtime.rt_priority : 0;
    node.start();
    for (auto& p : probes) {
      CpuProbe* raw = p.get();
      raw->thread = std::thread([raw, &log, priority] { probe_cpu(*raw, log, priority); });
    }
    spdlog::info("probing {} CPU(s) at 1 kHz, FIFO {}, stalls >= {} us logged", probes.size(), priority,
                 kThresholdNs / 1000);
    while (!node.stop_requested() && !g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    g_stop.store(true);
    for (auto& p : probes) p->thread.join();
    node.finish();
    log.unlink_file();
    return 0;
  });
}
