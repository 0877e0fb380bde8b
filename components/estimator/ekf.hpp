// The state estimator (docs/estimation.md): an error-state EKF on position,
// velocity, attitude and the gyro and accelerometer biases, driven by the IMU
// and corrected by motion capture (position + yaw), as a flight stack's EKF.
//
// Delayed measurements (the motion capture arrives 5-20 ms after the moment
// it measures) are fused the way PX4's EKF2 does: the filter itself runs a
// fixed horizon (estimator.horizon_ms) behind the newest IMU sample, where
// every measurement has arrived, and the present state is predicted from it
// over the buffered IMU samples on every tick. The covariance belongs to the
// horizon; the output is the prediction.
//
// Error state (15): dp [m], dv [m/s], dtheta [rad] (body-frame attitude error,
// q_true = q_hat * Exp(dtheta)), dbg [rad/s], dba [m/s^2]. World z up,
// gravity (0, 0, -g); the IMU measures body rates and the body-frame specific
// force, as sensors::SensorModel makes them.
//
// Pure core: times are passed in; fixed-size buffers, no allocation after
// configure().
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "../common/dynamics.hpp"
#include "../common/params.hpp"

namespace quad::estimator {

using Vector15 = Eigen::Matrix<double, 15, 1>;
using Matrix15 = Eigen::Matrix<double, 15, 15>;

struct ImuSample {
  double t_s = 0.0;                  // sim time of the sample [s]
  Vector3 gyro = Vector3::Zero();    // body rates [rad/s]
  Vector3 accel = Vector3::Zero();   // body specific force [m/s^2]
};

struct MocapMeasurement {
  double t_s = 0.0;                     // the moment it measures (not its arrival) [s]
  Vector3 position = Vector3::Zero();   // world [m]
  double yaw_rad = 0.0;
};

// The nominal state.
struct NavState {
  Vector3 position = Vector3::Zero();
  Vector3 velocity = Vector3::Zero();
  Eigen::Quaterniond attitude = Eigen::Quaterniond::Identity();  // world from body
  Vector3 gyro_bias = Vector3::Zero();
  Vector3 accel_bias = Vector3::Zero();
};

enum class MocapResult { kQueued, kNonFinite, kTooOld };

struct EkfCounters {
  unsigned long imu_rejected = 0;     // non-finite IMU samples (the filter did not step on them)
  unsigned long mocap_fused = 0;
  unsigned long mocap_nonfinite = 0;  // rejected where they enter
  unsigned long mocap_too_old = 0;    // measured before the horizon: could not be fused
  unsigned long mocap_gated = 0;      // NIS above estimator.gate_nis: not fused
  unsigned long mocap_forced = 0;     // fused after gate_limit gated ones in a row
  unsigned long resets = 0;           // non-finite filter state: restarted on a measurement
};

class Ekf {
 public:
  void configure(const EstimatorParams& p, double gravity_m_s2);
  // Start (again) from a guess at time t_s, with the profile's initial uncertainty.
  void reset(const RigidState& guess, double t_s);
  // The newest IMU sample (in time order). Steps the filter up to the horizon
  // and predicts the present. False: non-finite or older than the last one,
  // rejected (nothing changes); one of the same time changes nothing either
  // (the plant's clock stands still before the flight) but is no fault.
  bool imu(const ImuSample& s);
  // A motion-capture measurement as it arrives; fused once the horizon reaches it.
  MocapResult mocap(const MocapMeasurement& m);

  // The present estimate in the controllers' terms (Euler rates from the
  // bias-corrected gyro).
  const RigidState& output() const { return output_; }
  double output_time() const { return output_time_; }
  // The filter at its horizon, where its covariance holds.
  const NavState& horizon_state() const { return x_; }
  double horizon_time() const { return filter_t_; }
  const Matrix15& covariance() const { return P_; }
  // The last fused (or gated) measurement's innovation [m, m, m, rad] and NIS.
  const Eigen::Vector4d& innovation() const { return innovation_; }
  double nis() const { return nis_; }
  const EkfCounters& counters() const { return counters_; }
  bool running() const { return filter_started_; }

 private:
  void predict(const ImuSample& from, const ImuSample& to);
  void fuse(const MocapMeasurement& m);
  void predict_output();

  EstimatorParams p_;
  double g_ = 9.81;
  NavState x_;
  Matrix15 P_ = Matrix15::Identity();
  Matrix15 P0_ = Matrix15::Identity();
  double filter_t_ = 0.0, output_time_ = 0.0;
  bool filter_started_ = false;
  ImuSample filter_imu_;  // the sample the filter stands on
  // IMU samples newer than the filter (at most the horizon's worth, validated).
  std::array<ImuSample, 128> imu_ring_{};
  size_t imu_head_ = 0, imu_tail_ = 0;
  std::array<MocapMeasurement, 128> mocap_ring_{};  // 100 ms at 1 kHz, the largest horizon
  size_t mocap_head_ = 0, mocap_tail_ = 0;
  RigidState output_;
  Eigen::Vector4d innovation_ = Eigen::Vector4d::Zero();
  double nis_ = 0.0;
  int gated_in_row_ = 0;
  EkfCounters counters_;
};

// Conversions between the controllers' ZYX Euler angles and the quaternion.
Eigen::Quaterniond quaternion_from_euler(const Vector3& att);
Vector3 euler_from_quaternion(const Eigen::Quaterniond& q);

// The error of an estimate against the truth, in the filter's error state
// (for NEES and the summary's RMSE).
Vector15 state_error(const NavState& estimate, const RigidState& truth, const Vector3& true_gyro_bias,
                     const Vector3& true_accel_bias);
// Normalised estimation error squared: e^T P^-1 e (chi-square, 15 dof, if consistent).
double nees(const Vector15& error, const Matrix15& covariance);

}  // namespace quad::estimator
