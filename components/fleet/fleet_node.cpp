// quad-fleet: the fleet's separation failsafe in flight
// (docs/fleet.md#separation-failsafe). One participant per vehicle, as a
// ground station has a link per vehicle (under --secure the identity
// NAME.fleet, which may read only that vehicle's true_state and write only
// its control/select); each vehicle's true_state at fleet.monitor_hz, filtered
// at the plant; the SeparationFailsafe core on the newest positions; on a new
// separation event with fleet.separation_action hold, a hold request to both
// vehicles' trajectories. Every thread at SCHED_OTHER: below all flying ones.
#include <spdlog/spdlog.h>

#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/fleet.hpp"
#include "dds/node.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

constexpr const char* kUsage =
    "The fleet's separation failsafe (docs/fleet.md#separation-failsafe): reads every vehicle's\n"
    "quad/NAME/plant/true_state at fleet.monitor_hz; when two vehicles come closer than\n"
    "fleet.min_separation_m it logs a separation event and, with fleet.separation_action hold,\n"
    "sends both vehicles' trajectories a hold (quad/NAME/control/select). --profile: the fleet's\n"
    "profile (RUN/profile.yaml of deploy/up.sh --vehicles N).";

// One vehicle's link: its participant and the endpoints on it (destroyed first).
struct VehicleLink {
  std::string name;
  std::unique_ptr<Runtime> rt;
  std::unique_ptr<Reader<::quad::TrueState>> state;
  std::unique_ptr<Writer<::quad::ControlSelect>> select;
  std::unique_ptr<Reader<::quad::ControlStatus>> status;
  uint32_t hold_request = 0;  // the hold sent, 0: none
  int64_t sent_ns = 0;
  bool heard = false, confirmed = false;
};

void send_hold(VehicleLink& link, uint32_t request_id, int64_t now_ns) {
  ::quad::ControlSelect req;
  req.request_id(request_id);
  req.target("trajectory");
  req.law("hold");
  link.hold_request = request_id;
  link.sent_ns = now_ns;
  if (!link.select->publish(req, 0.0)) spdlog::warn("{}: the hold request could not be sent", link.name);
}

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
    std::vector<VehicleLink> links(n);
    for (size_t i = 0; i < n; ++i) {
      const Profile vp = fleet::vehicle_profile(fp, i);
      VehicleLink& l = links[i];
      l.name = vp.vehicle.name;
      RuntimeConfig rc = runtime_config(vp, "fleet");
      rc.security = security_config(vp, "fleet");
      l.rt = std::make_unique<Runtime>(rc);
      l.state = l.rt->make_reader<::quad::TrueState>(topics::kTrueState, decimated_for(vp, fp.fleet.monitor_hz, 0));
      l.select = l.rt->make_writer<::quad::ControlSelect>(topics::kControlSelect);
      l.status = l.rt->make_reader<::quad::ControlStatus>(topics::kControlStatus);
      l.status->enable_queue(64);
    }
    fleet::SeparationFailsafe failsafe(fp.fleet.vehicles, fp.fleet);
    spdlog::info("watching {} vehicles at {} Hz: separation under {} m {}", n, fp.fleet.monitor_hz, fp.fleet.min_separation_m,
                 fp.fleet.separation_action == "hold" ? "holds both vehicles" : "is reported");
    const uint32_t id_base = static_cast<uint32_t>(monotonic_ns() & 0x3fffffff);
    uint32_t requests = 0;
    size_t events = 0;
    std::vector<size_t> hold;
    hold.reserve(n);
    ::quad::TrueState state;
    PeriodicLoop loop(fp.fleet.monitor_hz);
    const int64_t start_ns = monotonic_ns();
    loop.run(g_stop, [&](int64_t now_ns) {
      const double t = (now_ns - start_ns) * 1e-9;
      if (opts.duration_s > 0 && t > opts.duration_s) g_stop.store(true);
      for (size_t i = 0; i < n; ++i) {
        VehicleLink& l = links[i];
        if (l.state->latest(state)) {
          if (!l.heard) spdlog::info("{}: heard (true_state at sim {:.2f} s)", l.name, state.hdr().sim_time());
          l.heard = true;
          failsafe.set_position(i, Vector3(state.position()[0], state.position()[1], state.position()[2]));
        }
        l.status->drain([&](const ::quad::ControlStatus& s, int64_t) {
          if (l.hold_request == 0 || s.controller() != "trajectory") return;
          // Back on the mission after the hold (resumed by hand, or restarted): released; held again while still too close.
          if (l.confirmed && s.active_law() == "mission" && s.last_request_id() != l.hold_request) {
            spdlog::info("{}: its trajectory flies the mission again ({})", l.name,
                         s.last_request_id() == 0 ? "restarted" : "resumed");
            l.confirmed = false;
            l.hold_request = 0;
            failsafe.release(i);
            return;
          }
          if (l.confirmed || s.last_request_id() != l.hold_request) return;
          l.confirmed = true;
          if (s.last_request_ok()) spdlog::info("{}: {} {}", l.name, s.instance().c_str(), s.last_result().c_str());
          else spdlog::warn("{}: the hold was REJECTED: {}", l.name, s.last_result().c_str());
        });
        // Unconfirmed after a second (a sample lost, a trajectory restarting): sent again, the same request.
        if (l.hold_request != 0 && !l.confirmed && now_ns - l.sent_ns > 1'000'000'000LL) send_hold(l, l.hold_request, now_ns);
      }
      for (const fleet::SeparationEvent& e : failsafe.check(t, &hold)) {
        ++events;
        spdlog::warn("separation: {} and {} {:.3f} m apart (bound {} m){}", e.first, e.second, e.distance_m, fp.fleet.min_separation_m,
                     hold.empty() ? "" : ": holding");
      }
      for (size_t i : hold) send_hold(links[i], id_base + ++requests, now_ns);
    });
    const fleet::FleetSummary& s = failsafe.summary();
    size_t held = 0;
    for (size_t i = 0; i < n; ++i) held += failsafe.held(i) ? 1 : 0;
    spdlog::info("summary: {} checks, min separation {:.3f} m ({}-{}), {} separation events, {} vehicles held ({} hold requests)",
                 s.samples, s.min_separation_m, s.closest_first, s.closest_second, events, held, requests);
    return 0;
  });
}
