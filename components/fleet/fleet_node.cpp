// quad-fleet: the fleet's separation failsafe in flight
// (docs/fleet.md#separation-failsafe). One participant per vehicle, as a
// ground station has a link per vehicle (under --secure the identity
// NAME.fleet, which may read only that vehicle's true_state and write only
// its control/select); each vehicle's true_state at fleet.monitor_hz, filtered
// at the plant; the SeparationFailsafe core on the newest positions; on a new
// separation event with fleet.separation_action hold, a hold request to both
// vehicles' trajectories. Every thread at SCHED_OTHER: below all flying ones.
#include <spdlog/spdlog.h>

#include <memory>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/fleet.hpp"
#include "dds/node.hpp"
#include "vehicle_link.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

constexpr const char* kUsage =
    "The fleet's separation failsafe (docs/fleet.md#separation-failsafe): reads every vehicle's\n"
    "quad/NAME/plant/true_state at fleet.monitor_hz; when two vehicles come closer than\n"
    "fleet.min_separation_m it logs a separation event and, with fleet.separation_action hold,\n"
    "sends both vehicles' trajectories a hold (quad/NAME/control/select). --profile: the fleet's\n"
    "profile (RUN/profile.yaml of deploy/up.sh --vehicles N).";

}  // namespace

int main(int argc, char** argv) {
  NodeOptions opts = parse_node_args(argc, argv, "quad-fleet", kUsage);
  const Profile& fp = opts.profile;
  if (fp.fleet.vehicles.size() < 2) {
    std::fprintf(stderr, "quad-fleet: the profile has no fleet (fleet.vehicles lists %zu vehicle(s), at least 2 wanted)\n",
                 fp.fleet.vehicles.size());
    return 2;
  }
  cli::stop_on_signals();
  return run_guarded([&]() -> int {
    const size_t n = fp.fleet.vehicles.size();
    std::vector<std::unique_ptr<fleet::VehicleLink>> links;
    for (size_t i = 0; i < n; ++i) links.push_back(std::make_unique<fleet::VehicleLink>(fleet::vehicle_profile(fp, i), fp.fleet.monitor_hz));
    fleet::SeparationFailsafe failsafe(fp.fleet.vehicles, fp.fleet);
    spdlog::info("watching {} vehicles at {} Hz: separation under {} m {}", n, fp.fleet.monitor_hz, fp.fleet.min_separation_m,
                 fp.fleet.separation_action == "hold" ? "holds both vehicles" : "is reported");
    const uint32_t id_base = static_cast<uint32_t>(monotonic_ns() & 0x3fffffff);
    uint32_t requests = 0;
    size_t events = 0;
    std::vector<size_t> hold;
    hold.reserve(n);
    PeriodicLoop loop(fp.fleet.monitor_hz);
    const int64_t start_ns = monotonic_ns();
    loop.run(g_stop, [&](int64_t now_ns) {
      const double t = (now_ns - start_ns) * 1e-9;
      if (opts.duration_s > 0 && t > opts.duration_s) g_stop.store(true);
      for (size_t i = 0; i < n; ++i) {
        Vector3 position_m;
        if (links[i]->latest_position(&position_m)) failsafe.set_position(i, position_m);
        if (links[i]->poll_released()) failsafe.release(i);
        links[i]->resend_unconfirmed(now_ns);
      }
      for (const fleet::SeparationEvent& e : failsafe.check(t, &hold)) {
        ++events;
        spdlog::warn("separation: {} and {} {:.3f} m apart (bound {} m){}", e.first, e.second, e.distance_m, fp.fleet.min_separation_m,
                     hold.empty() ? "" : ": holding");
      }
      for (size_t i : hold) links[i]->send_hold(id_base + ++requests, now_ns);
    });
    const fleet::FleetSummary& s = failsafe.summary();
    size_t held = 0;
    for (size_t i = 0; i < n; ++i) held += failsafe.held(i) ? 1 : 0;
    spdlog::info("summary: {} checks, min separation {:.3f} m ({}-{}), {} separation events, {} vehicles held ({} hold requests)",
                 s.samples, s.min_separation_m, s.closest_first, s.closest_second, events, held, requests);
    return 0;
  });
}
