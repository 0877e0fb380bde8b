// Run metrics (docs/recording.md#summaryjson): RMSE and max per axis over a time
// window, observer error, input total variation, and a verdict. Running sums
// only: add() does not allocate.
#pragma once
#include <array>
#include <string>

#include "dynamics.hpp"

namespace quad {

struct MetricSample {
  double t = 0.0;                 // sim time [s]
  Vector3 position, reference;    // true position and reference [m]
  Vector3 attitude, attitude_sp;  // true attitude and (filtered) setpoint [rad]
  Vector6 disturbance_true;       // lumped true disturbance
  Vector6 disturbance_hat;        // observer output
  Wrench wrench;                  // achieved wrench
  bool rotor_saturated = false;
};

// Verdict thresholds (docs/paper.md#verdicts):
//   diverged     a non-finite state, max position error > 2 m, or tilt > 60 deg in the window
//   limit_cycle  rotors saturated in > 5 % of the window's samples, or a torque
//                whose total variation per
//                second exceeds 80 times its authority (loop-rate chattering:
//                the paper form reaches ~100/s with perfect sensing, the
//                practical form ~65/s from sensor noise)
//   ok           otherwise
//   no_data      no state sample in the window (an empty or truncated recording)
struct VerdictThresholds {
  double max_position_error_m = 2.0;
  double max_tilt_rad = 60.0 * M_PI / 180.0;
  double saturation_fraction = 0.05;
  double normalised_torque_tv_per_s = 80.0;
  Vector3 torque_authority_nm = Vector3::Ones();  // max |U_phi|, |U_theta|, |U_psi| [N m]
};

// Torque authority of the plus frame from Table 1: l b w_max^2 (roll, pitch), 2 d w_max^2 (yaw).
inline Vector3 torque_authority(const VehicleParams& v) {
  const double w2 = v.rotor_max_rad_s * v.rotor_max_rad_s;
  return {v.arm_m * v.b_thrust * w2, v.arm_m * v.b_thrust * w2, 2.0 * v.d_drag * w2};
}

struct MetricsSummary {
  std::array<double, 3> rmse_m{}, max_m{}, rmse_rad{};
  std::array<double, 6> observer_rmse{};
  std::array<double, 4> tv_per_s{};
  double saturation_fraction = 0.0;
  double window_s[2] = {0, 0};
  long samples = 0;
  std::string verdict = "ok";
};

class MetricsAccumulator {
 public:
  void configure(double window_start_s, double window_end_s, VerdictThresholds th = {});
  void add(const MetricSample& s);
  MetricsSummary summary() const;

 private:
  double w0_ = 10.0, w1_ = 50.0;
  VerdictThresholds th_;
  long n_ = 0, saturated_ = 0;
  Vector3 sq_pos_ = Vector3::Zero(), max_pos_ = Vector3::Zero(), sq_att_ = Vector3::Zero();
  Vector6 sq_obs_ = Vector6::Zero();
  Wrench tv_ = Wrench::Zero(), last_wrench_ = Wrench::Zero();
  bool has_last_ = false, non_finite_ = false;
  double max_tilt_ = 0.0, t_first_ = 0.0, t_last_ = 0.0;
};

}  // namespace quad
