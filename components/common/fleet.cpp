#include "fleet.hpp"

#include <cmath>
#include <limits>

namespace quad::fleet {

std::vector<FleetVehicle> grid(int n, double spacing_m) {
  std::vector<FleetVehicle> v;
  const int columns = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(std::max(n, 1)))));
  for (int i = 0; i < n; ++i) {
    FleetVehicle f;
    f.name = "v" + std::to_string(i + 1);
    f.offset_m = {spacing_m * (i % columns), spacing_m * (i / columns)};
    f.start_m = f.offset_m;
    v.push_back(f);
  }
  return v;
}

Profile vehicle_profile(const Profile& fleet_profile, size_t i) {
  Profile p = fleet_profile;
  const FleetVehicle& v = fleet_profile.fleet.vehicles.at(i);
  p.vehicle.name = v.name;
  p.vehicle.offset_m = v.offset_m;
  p.vehicle.start_m = v.start_m;
  if (!v.deployment.empty()) p.vehicle.deployment = v.deployment;
  p.seed = fleet_profile.seed + i;
  p.fleet.vehicles.clear();
  // Several vehicles on one host: the 200 / 100 Hz loops wait by timer and
  // input alone, without their release spins, whose CPU the other vehicles'
  // loops need (docs/fleet.md#cost); spins set to other values stay.
  const RuntimeParams defaults;
  RuntimeParams& rt = p.runtime;
  if (fleet_profile.fleet.vehicles.size() > 1 && rt.position_spin_us == defaults.position_spin_us &&
      rt.trajectory_spin_us == defaults.trajectory_spin_us && rt.position_input_wake_us == defaults.position_input_wake_us &&
      rt.trajectory_input_wake_us == defaults.trajectory_input_wake_us)
    rt.position_spin_us = rt.trajectory_spin_us = rt.position_input_wake_us = rt.trajectory_input_wake_us = 0;
  return p;
}

std::string verdict(const FleetSummary& s, const std::vector<FleetVehicle>& vehicles, const std::vector<std::string>& vehicle_verdicts) {
  if (s.samples == 0) return "no_data";
  if (!s.events.empty()) return "separation";
  for (size_t i = 0; i < vehicles.size() && i < vehicle_verdicts.size(); ++i)
    if (vehicle_verdicts[i] != "ok") return vehicles[i].name + ": " + vehicle_verdicts[i];
  return "ok";
}

FleetMetrics::FleetMetrics(const std::vector<FleetVehicle>& vehicles, const FleetParams& bounds, double window_start_s,
                           double window_end_s)
    : vehicles_(vehicles), bounds_(bounds), w0_(window_start_s), w1_(window_end_s) {
  const size_t n = vehicles_.size();
  Vector3 centroid = Vector3::Zero();
  for (const FleetVehicle& v : vehicles_) centroid += Vector3(v.offset_m[0], v.offset_m[1], 0.0);
  if (n > 0) centroid /= static_cast<double>(n);
  for (const FleetVehicle& v : vehicles_) planned_.push_back(Vector3(v.offset_m[0], v.offset_m[1], 0.0) - centroid);
  under_.assign(n * n, 0);
  s_.vehicles = n;
  s_.min_separation_m = std::numeric_limits<double>::infinity();
}

void FleetMetrics::add(double t, const std::vector<Vector3>& p) {
  const size_t n = vehicles_.size();
  if (p.size() != n) return;
  for (const Vector3& x : p)
    if (!x.allFinite()) return;
  ++s_.samples;
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      const double d = (p[i] - p[j]).norm();
      if (d < s_.min_separation_m) {
        s_.min_separation_m = d;
        s_.min_separation_t_s = t;
        s_.closest_first = vehicles_[i].name;
        s_.closest_second = vehicles_[j].name;
      }
      char& under = under_[i * n + j];
      // A run ends 5 % beyond the bound: a pair hovering at it (held there) is one event, not one per noise crossing.
      const bool now = d < bounds_.min_separation_m * (under ? kSeparationHysteresis : 1.0);
      if (now && !under && s_.events.size() < kMaxEvents) s_.events.push_back({t, vehicles_[i].name, vehicles_[j].name, d});
      under = now;
    }
  // Formation error about the centroid (a fleet of one is always in formation).
  Vector3 centroid = Vector3::Zero();
  for (const Vector3& x : p) centroid += x;
  if (n > 0) centroid /= static_cast<double>(n);
  double worst = 0.0;
  for (size_t i = 0; i < n; ++i) {
    const double e = ((p[i] - centroid) - planned_[i]).norm();
    worst = std::max(worst, e);
    if (t >= w0_ && t <= w1_) {
      sq_sum_ += e * e;
      ++sq_n_;
      s_.formation_error_max_m = std::max(s_.formation_error_max_m, e);
    }
  }
  if (sq_n_ > 0) s_.formation_error_m = std::sqrt(sq_sum_ / static_cast<double>(sq_n_));
  if (worst < bounds_.assemble_tolerance_m) {
    if (!assembled_) s_.time_to_assemble_s = t;
    assembled_ = true;
  } else {
    assembled_ = false;
    s_.time_to_assemble_s = -1.0;
  }
}

SeparationFailsafe::SeparationFailsafe(const std::vector<FleetVehicle>& vehicles, const FleetParams& bounds)
    : vehicles_(vehicles), hold_(bounds.separation_action == "hold"),
      metrics_(vehicles, bounds, 0.0, std::numeric_limits<double>::infinity()), held_(vehicles.size(), 0) {
  for (const FleetVehicle& v : vehicles_) positions_.push_back(Vector3(v.start_m[0], v.start_m[1], 0.0));
  new_events_.reserve(FleetMetrics::kMaxEvents);
}

void SeparationFailsafe::set_position(size_t vehicle, const Vector3& p) {
  if (vehicle < positions_.size() && p.allFinite()) positions_[vehicle] = p;
}

const std::vector<SeparationEvent>& SeparationFailsafe::check(double t, std::vector<size_t>* hold) {
  new_events_.clear();
  if (hold) hold->clear();
  metrics_.add(t, positions_);
  const std::vector<SeparationEvent>& events = metrics_.summary().events;
  for (; events_seen_ < events.size(); ++events_seen_) new_events_.push_back(events[events_seen_]);
  if (!hold_ || !hold) return new_events_;
  const size_t n = vehicles_.size();
  for (size_t i = 0; i < n; ++i)
    for (size_t j = i + 1; j < n; ++j) {
      if (!metrics_.under(i, j)) continue;
      for (size_t k : {i, j})
        if (!held_[k]) {
          held_[k] = 1;
          hold->push_back(k);
        }
    }
  return new_events_;
}

}  // namespace quad::fleet
