// How well an estimate follows the truth over a flight's window (summary.json
// `estimator`): RMSE of what the controllers were given (the present output)
// and the consistency of the filter at its horizon (mean NEES, 15 if the
// covariance is honest). Pure: fed truth and estimate; no allocation.
#pragma once
#include <cmath>

#include "ekf.hpp"

namespace quad::estimator {

struct EstimatorSummary {
  std::string kind = "none";
  double rmse_position_m = 0.0, rmse_velocity_mps = 0.0, rmse_attitude_rad = 0.0, rmse_gyro_bias_radps = 0.0;
  double nees_mean = 0.0;  // 15 dof
  long samples = 0, nees_samples = 0;
  EkfCounters counters;
};

class EstimatorScore {
 public:
  void configure(double window_start_s, double window_end_s) { w0_ = window_start_s; w1_ = window_end_s; }
  // The present output at t_s against the truth then.
  void add_output(double t_s, const RigidState& estimate, const RigidState& truth) {
    if (t_s < w0_ || t_s > w1_) return;
    pos_ += (estimate.position - truth.position).squaredNorm();
    vel_ += (estimate.velocity - truth.velocity).squaredNorm();
    const double a = angle(estimate.attitude, truth.attitude);
    att_ += a * a;
    ++n_;
  }
  // The filter at its horizon against the truth and the IMU's biases then.
  void add_horizon(double t_s, const Ekf& ekf, const RigidState& truth, const Vector3& gyro_bias, const Vector3& accel_bias) {
    if (t_s < w0_ || t_s > w1_) return;
    const Vector15 e = state_error(ekf.horizon_state(), truth, gyro_bias, accel_bias);
    nees_ += nees(e, ekf.covariance());
    bias_ += e.segment<3>(9).squaredNorm();
    ++m_;
  }
  // counters: the filter's (quadsim: its own; the recorder: the last status sample's).
  EstimatorSummary summary(const EkfCounters& counters) const {
    EstimatorSummary s;
    s.kind = "ekf";
    const auto rms = [](double sum, long n) { return n > 0 ? std::sqrt(sum / n) : 0.0; };
    s.rmse_position_m = rms(pos_, n_);
    s.rmse_velocity_mps = rms(vel_, n_);
    s.rmse_attitude_rad = rms(att_, n_);
    s.rmse_gyro_bias_radps = rms(bias_, m_);
    s.nees_mean = m_ > 0 ? nees_ / m_ : 0.0;
    s.samples = n_;
    s.nees_samples = m_;
    s.counters = counters;
    return s;
  }

 private:
  // The rotation angle between two attitudes [rad].
  static double angle(const Vector3& a, const Vector3& b) {
    return Eigen::AngleAxisd(quaternion_from_euler(a).conjugate() * quaternion_from_euler(b)).angle();
  }
  double w0_ = 0.0, w1_ = 1e9;
  double pos_ = 0.0, vel_ = 0.0, att_ = 0.0, bias_ = 0.0, nees_ = 0.0;
  long n_ = 0, m_ = 0;
};

}  // namespace quad::estimator
