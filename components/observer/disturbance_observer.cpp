#include "disturbance_observer.hpp"

#include <cmath>

namespace quad::observer {

void DisturbanceObserver::configure(const VehicleParams& vehicle, const ObserverParams& params) {
  vehicle_ = vehicle;
  params_ = params;
  for (int i = 0; i < 6; ++i) {
    gain_[i] = params.gain_l[i];
    output_filter_[i].configure(params.output_lpf_hz);
  }
  drag_nominal_ = nominal_drag(vehicle);
  decay_dt_ = -1.0;
  reset();
}

void DisturbanceObserver::reset() {
  estimate_.setZero();
  output_.setZero();
  has_prev_ = false;
  for (auto& f : output_filter_) f.reset(0.0);
}

void DisturbanceObserver::hold(const RigidState& measured) {
  velocity_prev_ << measured.velocity, measured.euler_rates;
  state_prev_ = measured;
  trig_prev_ = EulerTrig(measured.attitude);
  has_prev_ = true;
}

Vector6 DisturbanceObserver::internal_state() const {
  Vector6 z;
  for (int i = 0; i < 6; ++i) z[i] = estimate_[i] - gain_[i] * velocity_prev_[i];
  return z;
}

const Vector6& DisturbanceObserver::step(const ObserverInput& in, double dt_s) {
  Vector6 velocity;
  velocity << in.measured.velocity, in.measured.euler_rates;
  if (!has_prev_ || !(dt_s > 0.0)) {
    velocity_prev_ = velocity;
    state_prev_ = in.measured;
    trig_prev_ = EulerTrig(in.measured.attitude);
    has_prev_ = true;
    return output_;
  }
  // A_i + B_i U_i over the interval with the held wrench: the mean of its
  // values at both ends (trapezoid), so fast attitude motion does not leak
  // into the estimate.
  const EulerTrig trig(in.measured.attitude);
  const Vector6 model_accel =
      0.5 * (drift_terms(vehicle_, drag_nominal_, state_prev_.velocity, state_prev_.euler_rates, in.sigma_bar) +
             input_accelerations(vehicle_, trig_prev_, in.applied_wrench) +
             drift_terms(vehicle_, drag_nominal_, in.measured.velocity, in.measured.euler_rates, in.sigma_bar) +
             input_accelerations(vehicle_, trig, in.applied_wrench));
  // Exact ZOH solution of Delta-hat' = L (Delta - Delta-hat) with the
  // interval's mean Delta = (chi_{i+1}(k+1) - chi_{i+1}(k)) / T - (A + B U).
  if (dt_s != decay_dt_) {
    for (int i = 0; i < 6; ++i) decay_[i] = std::exp(-gain_[i] * dt_s);
    decay_dt_ = dt_s;
  }
  for (int i = 0; i < 6; ++i) {
    const double decay = decay_[i];
    const double mean_disturbance = (velocity[i] - velocity_prev_[i]) / dt_s - model_accel[i];
    estimate_[i] = decay * estimate_[i] + (1.0 - decay) * mean_disturbance;
    output_[i] = output_filter_[i].step(estimate_[i], dt_s);
  }
  velocity_prev_ = velocity;
  state_prev_ = in.measured;
  trig_prev_ = trig;
  return output_;
}

}  // namespace quad::observer
