// Sensor emulation: full-state measurement (as the paper assumes) and an IMU
// (gyro and accelerometer with white noise and bias random walks), seeded.
// The motion-capture sensor the estimator fuses is mocap.hpp.
// Pure core: the caller passes the true state and the sample period.
#pragma once

#include "../common/dynamics.hpp"
#include "../common/params.hpp"
#include "../common/random.hpp"

namespace quad::sensors {

struct Measurement {
  RigidState state;                    // noisy position, velocity, attitude, Euler rates
  Vector3 gyro = Vector3::Zero();      // body rates + bias + noise [rad/s]
  Vector3 accel = Vector3::Zero();     // specific force, body frame [m/s^2]
  Vector3 gyro_bias = Vector3::Zero(); // current bias (for tests and recording) [rad/s]
  Vector3 accel_bias = Vector3::Zero(); // current bias [m/s^2] (zero unless sensors.accel_bias_walk > 0)
};

class SensorModel {
 public:
  void configure(const SensorParams& params, double gravity, unsigned long seed);
  // true_accel: world-frame acceleration of the vehicle [m/s^2]; dt_s: sample period.
  Measurement sample(const RigidState& truth, const Vector3& true_accel, double dt_s);

 private:
  double noise() { return rng_.normal(); }
  SensorParams params_;
  double gravity_ = 9.81;
  Vector3 gyro_bias_ = Vector3::Zero();
  Vector3 accel_bias_ = Vector3::Zero();
  Random rng_;
};

}  // namespace quad::sensors
