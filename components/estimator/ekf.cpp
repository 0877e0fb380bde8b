#include "ekf.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

namespace quad::estimator {
namespace {

Eigen::Matrix3d skew(const Vector3& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// Exp of a rotation vector [rad] as a quaternion.
Eigen::Quaterniond exp_quaternion(const Vector3& rotation) {
  const double angle = rotation.norm();
  if (angle < 1e-12) return Eigen::Quaterniond(1.0, 0.5 * rotation.x(), 0.5 * rotation.y(), 0.5 * rotation.z()).normalized();
  return Eigen::Quaterniond(Eigen::AngleAxisd(angle, rotation / angle));
}

Vector3 log_quaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.w() < 0.0 ? Eigen::Quaterniond(-q_in.w(), -q_in.x(), -q_in.y(), -q_in.z()) : q_in;
  const Vector3 v = q.vec();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v;
  return 2.0 * std::atan2(s, q.w()) * v / s;
}

bool finite(const ImuSample& s) { return std::isfinite(s.t_s) && s.gyro.allFinite() && s.accel.allFinite(); }

// The nominal state over dt [s] on the bias-corrected rate and specific force.
void propagate_nominal(NavState* x, const Vector3& rate, const Vector3& specific_force, double dt, double g) {
  const Vector3 accel_world = x->attitude * specific_force + Vector3(0.0, 0.0, -g);
  x->position += x->velocity * dt + 0.5 * accel_world * dt * dt;
  x->velocity += accel_world * dt;
  x->attitude = (x->attitude * exp_quaternion(rate * dt)).normalized();
}

}  // namespace

Eigen::Quaterniond quaternion_from_euler(const Vector3& att) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(att[2], Vector3::UnitZ()) * Eigen::AngleAxisd(att[1], Vector3::UnitY()) *
                            Eigen::AngleAxisd(att[0], Vector3::UnitX()));
}

Vector3 euler_from_quaternion(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.toRotationMatrix();
  return {std::atan2(r(2, 1), r(2, 2)), std::asin(std::clamp(-r(2, 0), -1.0, 1.0)), std::atan2(r(1, 0), r(0, 0))};
}

Vector15 state_error(const NavState& est, const RigidState& truth, const Vector3& true_gyro_bias, const Vector3& true_accel_bias) {
  Vector15 e;
  e.segment<3>(0) = truth.position - est.position;
  e.segment<3>(3) = truth.velocity - est.velocity;
  e.segment<3>(6) = log_quaternion(est.attitude.conjugate() * quaternion_from_euler(truth.attitude));
  e.segment<3>(9) = true_gyro_bias - est.gyro_bias;
  e.segment<3>(12) = true_accel_bias - est.accel_bias;
  return e;
}

double nees(const Vector15& error, const Matrix15& covariance) {
  return error.dot(covariance.ldlt().solve(error));
}

void Ekf::configure(const EstimatorParams& p, double gravity_m_s2) {
  p_ = p;
  g_ = gravity_m_s2;
  P0_.setZero();
  const double tilt2 = p.init_tilt_std_rad * p.init_tilt_std_rad;
  for (int i = 0; i < 3; ++i) {
    P0_(i, i) = p.init_position_std_m * p.init_position_std_m;
    P0_(3 + i, 3 + i) = p.init_velocity_std_m_s * p.init_velocity_std_m_s;
    P0_(9 + i, 9 + i) = p.init_gyro_bias_std_rad_s * p.init_gyro_bias_std_rad_s;
    P0_(12 + i, 12 + i) = p.init_accel_bias_std_m_s2 * p.init_accel_bias_std_m_s2;
  }
  P0_(6, 6) = tilt2;
  P0_(7, 7) = tilt2;
  P0_(8, 8) = p.init_yaw_std_rad * p.init_yaw_std_rad;
  counters_ = EkfCounters{};
  reset(RigidState{}, 0.0);
}

void Ekf::reset(const RigidState& guess, double t_s) {
  x_ = NavState{};
  x_.position = guess.position;
  x_.velocity = guess.velocity;
  x_.attitude = quaternion_from_euler(guess.attitude);
  P_ = P0_;
  filter_t_ = output_time_ = t_s;
  filter_started_ = false;
  imu_head_ = imu_tail_ = 0;
  mocap_head_ = mocap_tail_ = 0;
  gated_in_row_ = 0;
  output_ = guess;
}

bool Ekf::imu(const ImuSample& s) {
  const bool have_last = imu_tail_ != imu_head_ || filter_started_;
  const double last_t = imu_tail_ != imu_head_ ? imu_ring_[(imu_tail_ - 1) % imu_ring_.size()].t_s : filter_t_;
  if (!finite(s) || (have_last && s.t_s < last_t)) {
    ++counters_.imu_rejected;  // non-finite, or older than the last one
    return false;
  }
  if (have_last && s.t_s == last_t) return true;  // the plant's clock stands (before the flight): nothing to step
  if (imu_tail_ - imu_head_ == imu_ring_.size()) ++imu_head_;  // beyond the validated horizon: drop the oldest
  imu_ring_[imu_tail_++ % imu_ring_.size()] = s;
  const double horizon_s = 1e-3 * p_.horizon_ms;
  // Step the filter over every buffered sample now at least the horizon old.
  while (imu_head_ != imu_tail_ && imu_ring_[imu_head_ % imu_ring_.size()].t_s <= s.t_s - horizon_s + 1e-9) {
    const ImuSample next = imu_ring_[imu_head_++ % imu_ring_.size()];
    if (!filter_started_) {
      filter_started_ = true;
      filter_imu_ = next;
      filter_t_ = next.t_s;
      continue;
    }
    // Measurements of moments nearer the filter's time than the next sample's are fused here.
    const double fuse_before_s = 0.5 * (filter_t_ + next.t_s);
    while (mocap_head_ != mocap_tail_ && mocap_ring_[mocap_head_ % mocap_ring_.size()].t_s < fuse_before_s)
      fuse(mocap_ring_[mocap_head_++ % mocap_ring_.size()]);
    predict(filter_imu_, next);
  }
  predict_output();
  return true;
}

MocapResult Ekf::mocap(const MocapMeasurement& m) {
  if (!std::isfinite(m.t_s) || !m.position.allFinite() || !std::isfinite(m.yaw_rad)) {
    ++counters_.mocap_nonfinite;
    return MocapResult::kNonFinite;
  }
  // Half an IMU period of slack: it is fused on the filter's nearest step.
  const double slack_s = 5e-4;
  const bool behind_queue = mocap_head_ != mocap_tail_ && m.t_s < mocap_ring_[(mocap_tail_ - 1) % mocap_ring_.size()].t_s;
  if ((filter_started_ && m.t_s < filter_t_ - slack_s) || behind_queue) {
    ++counters_.mocap_too_old;
    return MocapResult::kTooOld;
  }
  if (mocap_tail_ - mocap_head_ == mocap_ring_.size()) {  // a stalled IMU: keep the newest
    ++mocap_head_;
    ++counters_.mocap_too_old;
  }
  mocap_ring_[mocap_tail_++ % mocap_ring_.size()] = m;
  return MocapResult::kQueued;
}

void Ekf::predict(const ImuSample& from, const ImuSample& to) {
  const double dt = to.t_s - from.t_s;
  filter_imu_ = to;
  filter_t_ = to.t_s;
  if (!(dt > 0.0)) return;
  // Trapezoidal inputs: the mean of the interval's two samples.
  const Vector3 rate = 0.5 * (from.gyro + to.gyro) - x_.gyro_bias;
  const Vector3 force = 0.5 * (from.accel + to.accel) - x_.accel_bias;
  const Eigen::Matrix3d r = x_.attitude.toRotationMatrix();
  const Eigen::Matrix3d I3 = Eigen::Matrix3d::Identity();
  // F = I + A dt of the error dynamics (dtheta' = -[w]x dtheta - dbg, dv' = -R [f]x dtheta - R dba).
  Matrix15 F = Matrix15::Identity();
  F.block<3, 3>(0, 3) = I3 * dt;
  F.block<3, 3>(3, 6) = -r * skew(force) * dt;
  F.block<3, 3>(3, 12) = -r * dt;
  F.block<3, 3>(6, 6) = exp_quaternion(-rate * dt).toRotationMatrix();
  F.block<3, 3>(6, 9) = -I3 * dt;
  P_ = F * P_ * F.transpose();
  // Per-sample white noise integrates over one step; the biases walk.
  const double qv = p_.accel_std_m_s2 * dt, qa = p_.gyro_std_rad_s * dt;
  for (int i = 0; i < 3; ++i) {
    P_(3 + i, 3 + i) += qv * qv;
    P_(6 + i, 6 + i) += qa * qa;
    P_(9 + i, 9 + i) += p_.gyro_bias_walk * p_.gyro_bias_walk * dt;
    P_(12 + i, 12 + i) += p_.accel_bias_walk * p_.accel_bias_walk * dt;
  }
  propagate_nominal(&x_, rate, force, dt, g_);
}

void Ekf::fuse(const MocapMeasurement& m) {
  using Matrix4x15 = Eigen::Matrix<double, 4, 15>;
  const Eigen::Matrix3d r = x_.attitude.toRotationMatrix();
  Matrix4x15 H = Matrix4x15::Zero();
  H.block<3, 3>(0, 0).setIdentity();
  Eigen::Vector4d y;
  y.head<3>() = m.position - x_.position;
  // Yaw = atan2(c_y, c_x) of the body x axis c = R e1; with R_true = R (I + [dtheta]x),
  // dc = -R [e1]x dtheta. Undefined with the body x axis vertical: then no yaw.
  const Vector3 c = r.col(0);
  const double horizontal2 = c.x() * c.x() + c.y() * c.y();
  if (horizontal2 > 1e-6) {
    const Eigen::RowVector3d dyaw_dc(-c.y() / horizontal2, c.x() / horizontal2, 0.0);
    H.block<1, 3>(3, 6) = dyaw_dc * (-r * skew(Vector3::UnitX()));
    y[3] = wrap_pi(m.yaw_rad - std::atan2(c.y(), c.x()));
  } else {
    y[3] = 0.0;
  }
  const Eigen::Vector4d rdiag(p_.mocap_position_std_m * p_.mocap_position_std_m, p_.mocap_position_std_m * p_.mocap_position_std_m,
                              p_.mocap_position_std_m * p_.mocap_position_std_m, p_.mocap_yaw_std_rad * p_.mocap_yaw_std_rad);
  const Eigen::Matrix<double, 15, 4> PHt = P_ * H.transpose();
  Eigen::Matrix4d S = H * PHt;
  S.diagonal() += rdiag;
  const Eigen::LDLT<Eigen::Matrix4d> S_ldlt(S);
  innovation_ = y;
  nis_ = y.dot(S_ldlt.solve(y));
  if (!(nis_ <= p_.gate_nis)) {
    if (gated_in_row_ < p_.gate_limit) {
      ++gated_in_row_;
      ++counters_.mocap_gated;
      return;
    }
    ++counters_.mocap_forced;  // the filter has drifted off: the measurement wins
  }
  gated_in_row_ = 0;
  const Eigen::Matrix<double, 15, 4> K = S_ldlt.solve(PHt.transpose()).transpose();
  const Vector15 dx = K * y;
  // Joseph form: stays symmetric positive definite in floating point.
  const Matrix15 IKH = Matrix15::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * rdiag.asDiagonal() * K.transpose();
  x_.position += dx.segment<3>(0);
  x_.velocity += dx.segment<3>(3);
  x_.attitude = (x_.attitude * exp_quaternion(dx.segment<3>(6))).normalized();
  x_.gyro_bias += dx.segment<3>(9);
  x_.accel_bias += dx.segment<3>(12);
  // The error's reset: the attitude error is now relative to the corrected attitude.
  Matrix15 G = Matrix15::Identity();
  G.block<3, 3>(6, 6) -= skew(0.5 * dx.segment<3>(6));
  P_ = G * P_ * G.transpose();
  P_ = 0.5 * (P_ + P_.transpose());
  ++counters_.mocap_fused;
  if (!P_.allFinite() || !x_.position.allFinite() || !x_.velocity.allFinite() || !x_.attitude.coeffs().allFinite()) {
    // Cannot happen with finite inputs and a positive R; if it does, restart on the measurement.
    ++counters_.resets;
    RigidState from_measurement;
    from_measurement.position = m.position;
    from_measurement.attitude = {0.0, 0.0, m.yaw_rad};
    x_ = NavState{};
    x_.position = m.position;
    x_.attitude = quaternion_from_euler(from_measurement.attitude);
    P_ = P0_;
  }
}

void Ekf::predict_output() {
  if (imu_head_ == imu_tail_ && !filter_started_) return;
  NavState x = x_;
  ImuSample prev = filter_imu_;
  bool have_prev = filter_started_;
  for (size_t i = imu_head_; i != imu_tail_; ++i) {
    const ImuSample& s = imu_ring_[i % imu_ring_.size()];
    if (have_prev && s.t_s > prev.t_s)
      propagate_nominal(&x, 0.5 * (prev.gyro + s.gyro) - x.gyro_bias, 0.5 * (prev.accel + s.accel) - x.accel_bias,
                        s.t_s - prev.t_s, g_);
    prev = s;
    have_prev = true;
  }
  output_.position = x.position;
  output_.velocity = x.velocity;
  const double last_yaw = output_.attitude[2];
  output_.attitude = euler_from_quaternion(x.attitude);
  // Yaw continuous across +-pi, as the plant's Euler angles are.
  output_.attitude[2] = last_yaw + wrap_pi(output_.attitude[2] - last_yaw);
  output_.euler_rates = euler_rates_from_body(output_.attitude, prev.gyro - x.gyro_bias);
  output_time_ = prev.t_s;
}

}  // namespace quad::estimator
