// quadsim's fleet (quadsim --vehicles N, or a profile's fleet.vehicles;
// docs/fleet.md): every vehicle a Simulation of its own profile
// (fleet::vehicle_profile), on `threads` threads, its position sampled at
// 100 Hz on the common sim clock, and the fleet's metrics over those samples.
// With fleet.separation_action hold, the separation failsafe's holds as
// quad-fleet would send them (docs/fleet.md#separation-failsafe), each vehicle
// held flown again with its hold. The result is the same for any thread count.
#pragma once
#include <atomic>
#include <functional>
#include <vector>

#include "../../components/common/fleet.hpp"
#include "batch.hpp"
#include "simulation.hpp"

namespace quad::sim {

constexpr double kFleetSampleHz = 100.0;  // the fleet's positions on the common sim clock

struct FleetResult {
  std::vector<Profile> profiles;  // per vehicle
  std::vector<SimResult> results;
  fleet::FleetSummary fleet;
  std::string verdict;  // fleet::verdict
  size_t flown = 0;     // vehicles flown (fewer when stopped)
  double wall_time_s = 0.0;
};

FleetResult run_fleet(const Profile& fleet_profile, int threads, const std::atomic<bool>& stop,
                      const std::function<void(const BatchProgress&)>& progress = {});

}  // namespace quad::sim
