// Nonlinear disturbance observer, eq. (6), for all six channels.
//   z' = -L z - L (L chi_{i+1} + A_i(chi) + B_i U_i),   Delta-hat = z + L chi_{i+1}
// which gives Delta-hat' = L (Delta - Delta-hat): a first-order lag of gain L.
// Discretised exactly (zero-order hold over the sample period): forward
// Euler diverges when L*T > 2 (ERRATA, practical notes). Optional output
// low-pass (practical form). Pure core, no allocation in step().
#pragma once
#include "../common/dynamics.hpp"
#include "../common/math_util.hpp"
#include "../common/params.hpp"

namespace quad::observer {

struct ObserverInput {
  RigidState measured;        // measured state (velocities chi_{i+1}, attitude)
  Wrench applied_wrench;      // wrench achieved over the last interval (after saturation)
  double sigma_bar = 0.0;     // w1 - w2 + w3 - w4 of the applied rotor speeds [rad/s]
};

class DisturbanceObserver {
 public:
  void configure(const VehicleParams& vehicle, const ObserverParams& params);
  void reset();
  // Returns Delta-hat [x,y,z m/s^2; phi,theta,psi rad/s^2] after this sample.
  const Vector6& step(const ObserverInput& in, double dt_s);
  // A sample while the applied wrench is unknown (no valid command): keep the
  // estimate, but track the state, so the next step() differentiates over one
  // sample interval, not over the whole gap (a 2 s gap divided by a clamped
  // 20 ms step was a 50 m/s^2 spike that threw the controllers into saturation).
  void hold(const RigidState& measured);

  const Vector6& estimate() const { return output_; }
  const Vector6& raw_estimate() const { return estimate_; }
  // The paper's internal state z = Delta-hat - L chi_{i+1}.
  Vector6 internal_state() const;

 private:
  VehicleParams vehicle_;
  ObserverParams params_;
  Vector6 gain_ = Vector6::Zero();
  Vector6 drag_nominal_ = Vector6::Zero();
  Vector6 estimate_ = Vector6::Zero();
  Vector6 output_ = Vector6::Zero();
  Vector6 velocity_prev_ = Vector6::Zero();
  RigidState state_prev_;
  EulerTrig trig_prev_{Vector3::Zero()};  // of state_prev_.attitude
  bool has_prev_ = false;
  Vector6 decay_ = Vector6::Zero();  // exp(-L T), cached for the last T
  double decay_dt_ = -1.0;
  LowPass output_filter_[6];
};

}  // namespace quad::observer
