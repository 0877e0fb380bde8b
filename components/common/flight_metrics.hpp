// Tracking/observer/effort metrics of a flight from its topic samples, aligned
// by sim_time (docs/recording.md#summaryjson): the true state against the latest
// reference extrapolated to the same sim_time, the observer estimate against
// the true lumped disturbance of the same sim_time. Pure core: the recorder
// feeds it from DDS, quad-report from a recording.
#pragma once
#include <array>

#include "metrics.hpp"

namespace quad {

class FlightMetrics {
 public:
  void configure(double window_start_s, double window_end_s, const VerdictThresholds& thresholds);
  void on_reference(const ReferenceData& r) { reference_ = r; has_reference_ = true; }
  void on_setpoint(double sim_time, const Vector3& attitude, const Vector3& rate) {
    setpoint_time_ = sim_time; setpoint_ = attitude; setpoint_rate_ = rate; has_setpoint_ = true;
  }
  void on_command(const Wrench& achieved, bool saturated) { wrench_ = achieved; saturated_ = saturated; }
  void on_estimate(double sim_time, const Vector6& estimate);
  // One plant tick: feeds the accumulator. Returns the current position error norm [m].
  double on_true_state(double sim_time, const Vector3& position, const Vector3& attitude, const Vector6& lumped);
  MetricsSummary summary() const { return acc_.summary(); }
  double last_sim_time() const { return last_time_; }

 private:
  static constexpr int kRing = 512;  // true disturbance history, by plant tick
  MetricsAccumulator acc_;
  ReferenceData reference_;
  Vector3 setpoint_ = Vector3::Zero(), setpoint_rate_ = Vector3::Zero();
  double setpoint_time_ = 0.0, last_time_ = 0.0;
  Wrench wrench_ = Wrench::Zero();
  Vector6 estimate_ = Vector6::Zero();
  bool saturated_ = false, has_reference_ = false, has_setpoint_ = false;
  std::array<Vector6, kRing> lumped_ring_{};
  std::array<double, kRing> ring_time_{};
  Vector6 estimate_error_basis_ = Vector6::Zero();
};

}  // namespace quad
