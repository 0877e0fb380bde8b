#include "sensors.hpp"

#include <cmath>

namespace quad::sensors {

void SensorModel::configure(const SensorParams& params, double gravity, unsigned long seed) {
  params_ = params;
  gravity_ = gravity;
  gyro_bias_.setZero();
  accel_bias_.setZero();
  rng_.seed_with(seed * 0xD1B54A32D192ED03ull + 5);
}

Measurement SensorModel::sample(const RigidState& truth, const Vector3& true_accel, double dt_s) {
  Measurement m;
  m.state = truth;
  const EulerTrig trig(truth.attitude);
  const Vector3 body_rates = body_rates_from_euler(trig, truth.euler_rates);
  const Vector3 specific_force =
      rotation_world_from_body(trig).transpose() * (true_accel + Vector3(0, 0, gravity_));
  if (!params_.noise) {
    m.gyro = body_rates;
    m.accel = specific_force;
    return m;
  }
  // Bias random walk: sigma grows as walk * sqrt(t).
  for (int i = 0; i < 3; ++i) gyro_bias_[i] += params_.gyro_bias_walk * std::sqrt(dt_s) * noise();
  for (int i = 0; i < 3; ++i) {
    m.state.position[i] += params_.position_std_m * noise();
    m.state.velocity[i] += params_.velocity_std_m_s * noise();
    m.state.attitude[i] += params_.attitude_std_rad * noise();
    m.gyro[i] = body_rates[i] + gyro_bias_[i] + params_.rate_std_rad_s * noise();
    m.accel[i] = specific_force[i] + params_.accel_std_m_s2 * noise();
  }
  if (params_.accel_bias_walk > 0.0) {  // drawn only when asked: the paper's noise sequence stays as it was
    for (int i = 0; i < 3; ++i) accel_bias_[i] += params_.accel_bias_walk * std::sqrt(dt_s) * noise();
    m.accel += accel_bias_;
  }
  // The measured Euler rates come from the gyro, as on a flight controller.
  m.state.euler_rates = euler_rates_from_body(m.state.attitude, m.gyro);
  m.gyro_bias = gyro_bias_;
  m.accel_bias = accel_bias_;
  return m;
}

}  // namespace quad::sensors
