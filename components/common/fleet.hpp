// A fleet (docs/fleet.md): the profile of each of its vehicles, and the
// metrics of their flight together (separation, formation error, time to
// assemble). The same for quadsim's fleet and a distributed one (quad-report
// over each vehicle's recording). Pure: positions and times are passed in.
#pragma once
#include <string>
#include <vector>

#include "dynamics.hpp"
#include "params.hpp"

namespace quad::fleet {

// N vehicles v1..vN on a square grid (row-major, ceil(sqrt N) columns) at
// `spacing_m`, each starting at its place.
std::vector<FleetVehicle> grid(int n, double spacing_m);

// Vehicle i's profile: the fleet's with its name, place and start, seed + i
// (its own noise), and no fleet list of its own; in a fleet of two or more,
// the position controller's and trajectory's release spins off when they are
// the defaults (runtime.*_spin_us, *_input_wake_us: 0).
Profile vehicle_profile(const Profile& fleet_profile, size_t i);

struct SeparationEvent {
  double t_s = 0.0;
  std::string first, second;  // the two vehicles' names
  double distance_m = 0.0;    // at the first sample under the bound
};

struct FleetSummary {
  size_t vehicles = 0;
  long samples = 0;
  double min_separation_m = 0.0;  // over the whole flight (on the ground too); 0 vehicles or 1: infinity
  double min_separation_t_s = 0.0;
  std::string closest_first, closest_second;
  // Each vehicle's place in the formation against its planned one (both
  // about the centroid), in the scenario's window: RMS over vehicles and samples, and the largest.
  double formation_error_m = 0.0, formation_error_max_m = 0.0;
  double time_to_assemble_s = -1.0;  // from then on every vehicle within fleet.assemble_tolerance_m; -1: never
  std::vector<SeparationEvent> events;  // each run of samples under fleet.min_separation_m, until 5 % beyond it (the first 64)
  std::vector<std::string> held;        // the vehicles whose trajectory held in flight (the separation failsafe, or by hand)
};

// The fleet's verdict: "separation" after a separation event, else the first
// vehicle's that is not ok ("v2: diverged"), else ok; "no_data" without a sample.
std::string verdict(const FleetSummary& s, const std::vector<FleetVehicle>& vehicles, const std::vector<std::string>& vehicle_verdicts);

class FleetMetrics {
 public:
  static constexpr size_t kMaxEvents = 64;
  static constexpr double kSeparationHysteresis = 1.05;  // an event's run ends at this times the bound
  FleetMetrics(const std::vector<FleetVehicle>& vehicles, const FleetParams& bounds, double window_start_s,
               double window_end_s);
  // One sample of every vehicle's position at time t [s], in the vehicles' order; a sample with a non-finite position is skipped.
  void add(double t_s, const std::vector<Vector3>& positions);
  const FleetSummary& summary() const { return s_; }
  // Vehicles i < j under the bound at the last sample (in a separation event's run).
  bool under(size_t i, size_t j) const { return under_[i * vehicles_.size() + j] != 0; }

 private:
  std::vector<FleetVehicle> vehicles_;
  FleetParams bounds_;
  double w0_, w1_;
  std::vector<Vector3> planned_;  // offsets about their centroid
  std::vector<char> under_;       // per pair (i < j, row-major): under the bound at the previous sample
  FleetSummary s_;
  double sq_sum_ = 0.0;
  long sq_n_ = 0;
  bool assembled_ = false;
};

// The separation failsafe in flight (quad-fleet, docs/fleet.md#separation-failsafe):
// FleetMetrics on each vehicle's newest position, checked at fleet.monitor_hz.
// With fleet.separation_action hold, both vehicles of every pair under the
// bound (from its event until 5 % beyond) are to hold; a vehicle released
// (its trajectory back on the mission: resumed or restarted) is held again
// while its pair is still under. A vehicle not heard from yet stands at its
// start point on the ground.
class SeparationFailsafe {
 public:
  SeparationFailsafe(const std::vector<FleetVehicle>& vehicles, const FleetParams& bounds);
  void set_position(size_t vehicle, const Vector3& position_m);
  // One check at time t [s]: the events that began now, and in `hold` the
  // indices of the vehicles to hold from now on.
  const std::vector<SeparationEvent>& check(double t_s, std::vector<size_t>* hold);
  // The vehicle's trajectory flies its mission again.
  void release(size_t vehicle) { held_.at(vehicle) = 0; }
  const FleetSummary& summary() const { return metrics_.summary(); }
  bool held(size_t vehicle) const { return held_.at(vehicle) != 0; }

 private:
  std::vector<FleetVehicle> vehicles_;
  bool hold_;
  FleetMetrics metrics_;
  std::vector<Vector3> positions_;
  std::vector<char> held_;
  size_t events_seen_ = 0;
  std::vector<SeparationEvent> new_events_;
};

}  // namespace quad::fleet
