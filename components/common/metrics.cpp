#include "metrics.hpp"

#include <cmath>

namespace quad {

void MetricsAccumulator::configure(double w0, double w1, VerdictThresholds th) {
  *this = MetricsAccumulator();
  w0_ = w0;
  w1_ = w1;
  th_ = th;
}

void MetricsAccumulator::add(const MetricSample& s) {
  if (!s.position.allFinite() || !s.attitude.allFinite()) non_finite_ = true;
  if (s.t < w0_ || s.t > w1_) return;
  if (n_ == 0) t_first_ = s.t;
  t_last_ = s.t;
  ++n_;
  const Vector3 e = s.position - s.reference;
  sq_pos_ += e.cwiseProduct(e);
  max_pos_ = max_pos_.cwiseMax(e.cwiseAbs());
  Vector3 ea = s.attitude - s.attitude_sp;
  ea[2] = wrap_pi(ea[2]);
  sq_att_ += ea.cwiseProduct(ea);
  const Vector6 eo = s.disturbance_hat - s.disturbance_true;
  sq_obs_ += eo.cwiseProduct(eo);
  if (has_last_) tv_ += (s.wrench - last_wrench_).cwiseAbs();
  last_wrench_ = s.wrench;
  has_last_ = true;
  saturated_ += s.rotor_saturated;
  max_tilt_ = std::max(max_tilt_, std::max(std::abs(s.attitude[0]), std::abs(s.attitude[1])));
}

MetricsSummary MetricsAccumulator::summary() const {
  MetricsSummary out;
  out.window_s[0] = w0_;
  out.window_s[1] = w1_;
  out.samples = n_;
  const double n = std::max<long>(n_, 1);
  const double span = std::max(t_last_ - t_first_, 1e-9);
  for (int i = 0; i < 3; ++i) {
    out.rmse_m[i] = std::sqrt(sq_pos_[i] / n);
    out.max_m[i] = max_pos_[i];
    out.rmse_rad[i] = std::sqrt(sq_att_[i] / n);
  }
  for (int i = 0; i < 6; ++i) out.observer_rmse[i] = std::sqrt(sq_obs_[i] / n);
  for (int i = 0; i < 4; ++i) out.tv_per_s[i] = tv_[i] / span;
  out.saturation_fraction = saturated_ / n;
  bool finite = !non_finite_;
  for (double v : out.rmse_m) finite &= std::isfinite(v);
  const double max_err = std::max({out.max_m[0], out.max_m[1], out.max_m[2]});
  if (n_ == 0 && !non_finite_) {
    out.verdict = "no_data";  // no state in the window: nothing to judge (an empty or cut recording)
  } else if (!finite || n_ == 0 || max_err > th_.max_position_error_m || max_tilt_ > th_.max_tilt_rad) {
    out.verdict = "diverged";
  } else {
    bool chattering = false;
    for (int i = 0; i < 3; ++i)
      chattering |= out.tv_per_s[1 + i] > th_.normalised_torque_tv_per_s * th_.torque_authority_nm[i];
    if (out.saturation_fraction > th_.saturation_fraction || chattering)
      out.verdict = "limit_cycle";
  }
  return out;
}

}  // namespace quad
