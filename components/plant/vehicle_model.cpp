#include "vehicle_model.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace quad::plant {

using State12 = Eigen::Matrix<double, 12, 1>;

void VehicleModel::configure(const VehicleParams& params, int substeps) {
  params_ = params;
  substeps_ = std::max(1, substeps);
  lag_h_s_ = 0.0;
}

void VehicleModel::reset(const RigidState& state) {
  state_ = state;
  rotor_speed_.setZero();
  rotor_cmd_.setZero();
  acceleration_.setZero();
}

void VehicleModel::set_rotor_command(const Vector4& cmd) {
  for (int i = 0; i < 4; ++i) {
    // A NaN never reaches the airframe: a non-finite command keeps the previous one.
    if (std::isfinite(cmd[i]))
      rotor_cmd_[i] = std::clamp(cmd[i], params_.rotor_min_rad_s, params_.rotor_max_rad_s);
  }
  if (params_.motor_tau_s <= 0.0) rotor_speed_ = rotor_cmd_;
}

Wrench VehicleModel::wrench() const { return wrench_from_rotor_speeds(params_, rotor_speed_); }

double VehicleModel::sigma_bar() const {
  return rotor_speed_[0] - rotor_speed_[1] + rotor_speed_[2] - rotor_speed_[3];
}

const EulerTrig& VehicleModel::trig_at(const Vector3& att) {
  if (std::memcmp(att.data(), trig_attitude_.data(), sizeof(double) * 3) != 0) {
    trig_attitude_ = att;
    trig_ = EulerTrig(att);
  }
  return trig_;
}

State12 VehicleModel::derivative(const State12& x, const EulerTrig& trig, const Wrench& u,
                                 double sigma_bar, const Vector6& dist, const Vector6& drag) const {
  const Vector3 vel = x.segment<3>(3), rates = x.segment<3>(9);
  const Vector6 acc = drift_terms(params_, drag, vel, rates, sigma_bar) +
                      input_accelerations(params_, trig, u) + dist;
  State12 dx;
  dx << vel, acc.head<3>(), rates, acc.tail<3>();
  return dx;
}

void VehicleModel::step(double dt_s, const Vector6& dist, const Vector6& drag) {
  const double h = dt_s / substeps_;
  State12 x;
  x << state_.position, state_.velocity, state_.attitude, state_.euler_rates;
  for (int s = 0; s < substeps_; ++s) {
    if (params_.motor_tau_s > 0.0) {  // first-order motor lag, exact over the substep
      if (h != lag_h_s_) {
        lag_factor_ = std::exp(-h / params_.motor_tau_s);
        lag_h_s_ = h;
      }
      const double a = lag_factor_;
      rotor_speed_ = a * rotor_speed_ + (1.0 - a) * rotor_cmd_;
    }
    const Wrench u = wrench();
    const double sb = sigma_bar();
    // The stages' attitudes move from the step's by h times a rate: their trig
    // from the step's (EulerTrig::shifted), a quarter of the plant's libm calls.
    const EulerTrig& trig = trig_at(x.segment<3>(6));
    const auto at = [&](double f, const State12& k) {
      return derivative(x + f * h * k, trig.shifted(f * h * k.segment<3>(6)), u, sb, dist, drag);
    };
    const State12 k1 = derivative(x, trig, u, sb, dist, drag);
    const State12 k2 = at(0.5, k1);
    const State12 k3 = at(0.5, k2);
    const State12 k4 = at(1.0, k3);
    x += h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  }
  state_.position = x.segment<3>(0);
  state_.velocity = x.segment<3>(3);
  state_.attitude = x.segment<3>(6);
  state_.euler_rates = x.segment<3>(9);
  if (state_.position.z() < 0.0) {  // ground contact: the vehicle rests on z = 0
    state_.position.z() = 0.0;
    if (state_.velocity.z() < 0.0) state_.velocity.setZero();
    // Thrust below the weight: it sits on its legs, level and still (the ground's
    // reaction and friction). Without this a vehicle that touched down with a
    // small angular rate kept spinning on the ground with its motors off.
    if (wrench()[0] < params_.mass_kg * params_.g) {
      state_.velocity.setZero();
      state_.attitude[0] = state_.attitude[1] = 0.0;
      state_.euler_rates.setZero();
    }
    on_ground_ = true;
  } else {
    on_ground_ = false;
  }
  acceleration_ = derivative(x, trig_at(x.segment<3>(6)), wrench(), sigma_bar(), dist, drag).segment<3>(3);
}

Vector6 VehicleModel::lumped_disturbance(const Vector6& dist, const Vector6& drag) const {
  const Vector6 nominal = drift_terms(params_, nominal_drag(params_), state_.velocity,
                                      state_.euler_rates, sigma_bar());
  const Vector6 actual = drift_terms(params_, drag, state_.velocity, state_.euler_rates, sigma_bar());
  return dist + (actual - nominal);
}

}  // namespace quad::plant
