// Quadrotor plant: eq. (1) with Table 1, integrated by RK4 with substeps,
// rotor commands held between calls. Pure core: no clock, no I/O.
#pragma once
#include "../common/dynamics.hpp"
#include "../common/params.hpp"

namespace quad::plant {

class VehicleModel {
 public:
  void configure(const VehicleParams& params, int substeps);
  void reset(const RigidState& state);

  // Rotor speed commands [rad/s]; clamped to the rotor limits, held until the next call.
  void set_rotor_command(const Vector4& rotor_speed_cmd);

  // Advance by dt_s with disturbance Delta [m/s^2, rad/s^2] and true drag K.
  // Both are held over the step (they vary slowly, ERRATA #6).
  void step(double dt_s, const Vector6& disturbance, const Vector6& drag);

  const RigidState& state() const { return state_; }
  const Vector4& rotor_speed() const { return rotor_speed_; }  // actual [rad/s]
  Wrench wrench() const;                                       // from actual rotor speeds
  const Vector3& acceleration() const { return acceleration_; }  // world [m/s^2] at the end of the step
  // What an observer with Table 1's K sees: Delta plus the unmodelled drag.
  Vector6 lumped_disturbance(const Vector6& disturbance, const Vector6& drag) const;
  double sigma_bar() const;
  bool on_ground() const { return on_ground_; }
  const VehicleParams& params() const { return params_; }

 private:
  // d/dt of [pos, vel, att, rates] for the held wrench.
  Eigen::Matrix<double, 12, 1> derivative(const Eigen::Matrix<double, 12, 1>& x, const EulerTrig& trig,
                                          const Wrench& u, double sigma_bar, const Vector6& dist,
                                          const Vector6& drag) const;
  // The trig of `att`, reused when a step starts where the last one ended.
  const EulerTrig& trig_at(const Vector3& att);

  VehicleParams params_;
  int substeps_ = 4;
  Vector3 trig_attitude_ = Vector3::Zero();
  EulerTrig trig_{Vector3::Zero()};
  double lag_h_s_ = 0.0, lag_factor_ = 0.0;  // exp(-h / motor_tau_s) for the last substep h
  RigidState state_;
  Vector4 rotor_speed_ = Vector4::Zero();
  Vector4 rotor_cmd_ = Vector4::Zero();
  Vector3 acceleration_ = Vector3::Zero();
  bool on_ground_ = false;
};

}  // namespace quad::plant
