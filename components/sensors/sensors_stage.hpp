// The sensors' stage, one for quad-sensors and quadsim: one measurement (the
// full state with noise and the IMU) per plant sample at rates.sensors_hz,
// and, with estimator.kind ekf, the motion capture's poses when they are due
// (their latency after the moment they measure). Pure: time is passed in.
#pragma once
#include "mocap.hpp"
#include "sensors.hpp"

namespace quad::sensors {

class SensorsStage {
 public:
  void configure(const Profile& p) {
    model_.configure(p.sensors, p.vehicle.g, p.seed);
    mocap_.configure(p.estimator, p.seed);
    estimated_ = p.estimator.kind == "ekf";
    dt_ = 1.0 / p.rates.sensors_hz;
  }

  // One plant sample at t: the true state and its world acceleration [m/s^2].
  const Measurement& step(double t, const RigidState& truth, const Vector3& acceleration) {
    last_ = model_.sample(truth, acceleration, dt_);
    if (estimated_) mocap_.step(t, truth);
    return last_;
  }
  // The next pose due at t (estimator.kind ekf); false when none is.
  bool next_pose(double t, MocapSample* pose) { return estimated_ && mocap_.deliver(t, pose); }
  // Without an estimator the sensors publish measured_state; with one, the poses.
  bool estimated() const { return estimated_; }

 private:
  SensorModel model_;
  MocapSensor mocap_;
  Measurement last_;
  bool estimated_ = false;
  double dt_ = 1e-3;
};

}  // namespace quad::sensors
