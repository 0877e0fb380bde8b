// quad-probe: the machine-stall probe (docs/timing.md#attribution). One thread per
// CPU this process may use, pinned to it at SCHED_FIFO runtime.rt_priority
// (99 from deploy/up.sh: above everything of the stack), measures its own
// wake-up lateness, a fixed work's slowdown and the kernel's DAMON passes
// (cpu_probe.hpp). Nothing of the stack can delay it, so what it measures is
// the machine's (a descheduled vCPU, the hypervisor, the kernel); it goes
// into the shared stall log (components/dds/stall_log.hpp) where the nodes
// classify their deadline misses and overruns, and into health (per CPU),
// which the recorder turns into summary.json's `machine` section.
#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cpu_probe.hpp"
#include "dds/node.hpp"
#include "dds/stall_log.hpp"

using namespace quad;
using namespace quad::dds;
using namespace quad::probe;

int main(int argc, char** argv) {
  NodeOptions opts = parse_node_args(argc, argv, "quad-probe",
      "The machine-stall probe: a SCHED_FIFO thread per CPU (runtime.rt_priority) waking at 1 kHz;\n"
      "its late wake-ups go into /dev/shm/quad_stalls.<domain> for the nodes' miss classification.");
  // Its threads place themselves, one per CPU: never the whole process on one.
  opts.profile.runtime.placement["probe"] = "none";
  return run_guarded([&]() -> int {
    std::vector<std::unique_ptr<std::string>> measure_names;  // add_measure keeps each name's pointer: they outlive the node
    Node node("probe", opts);
    StallLog log;
    std::string why;
    if (!log.create(StallLog::path_for_domain(node.runtime().domain_id()), &why)) {
      spdlog::error("{}", why);
      return 1;
    }
    const std::vector<std::unique_ptr<CpuProbe>> probes = probes_for_allowed_cpus();
    add_measures(node, probes, &measure_names);
    KernelDaemons daemons;
    daemons.find();
    if (daemons.names.empty()) spdlog::info("no kdamond thread: no DAMON passes to log");
    for (const auto& name : daemons.names) spdlog::info("polling {}: its passes are machine time", name);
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
