#include "flight_metrics.hpp"

#include <cmath>

namespace quad {

void FlightMetrics::configure(double w0, double w1, const VerdictThresholds& th) {
  acc_.configure(w0, w1, th);
  ring_time_.fill(-1.0);
}

void FlightMetrics::on_estimate(double sim_time, const Vector6& estimate) {
  estimate_ = estimate;
  // Keep the true disturbance of the estimate's own sim_time as its reference.
  const int slot = static_cast<int>(std::lround(sim_time * 1000.0)) % kRing;
  if (slot >= 0 && std::abs(ring_time_[slot] - sim_time) < 5e-4) estimate_error_basis_ = lumped_ring_[slot];
}

double FlightMetrics::on_true_state(double t, const Vector3& position, const Vector3& attitude, const Vector6& lumped) {
  last_time_ = t;
  const int slot = static_cast<int>(std::lround(t * 1000.0)) % kRing;
  if (slot >= 0) { lumped_ring_[slot] = lumped; ring_time_[slot] = t; }
  if (!has_reference_) return 0.0;
  const double age = std::clamp(t - reference_.sim_time, 0.0, 0.05);
  MetricSample s;
  s.t = t;
  s.position = position;
  s.reference = reference_.position + reference_.velocity * age + 0.5 * reference_.acceleration * age * age;
  s.attitude = attitude;
  const double sp_age = std::clamp(t - setpoint_time_, 0.0, 0.02);
  s.attitude_sp = has_setpoint_ ? Vector3(setpoint_ + setpoint_rate_ * sp_age) : attitude;
  s.disturbance_true = estimate_error_basis_;
  s.disturbance_hat = estimate_;
  s.wrench = wrench_;
  s.rotor_saturated = saturated_;
  acc_.add(s);
  return (s.position - s.reference).norm();
}

}  // namespace quad
