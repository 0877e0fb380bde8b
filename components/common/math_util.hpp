// Small math helpers shared by the laws (no allocation, header only).
#pragma once
#include <algorithm>
#include <cmath>

namespace quad {

inline double sign(double v) { return (v > 0.0) - (v < 0.0); }

// sat(v/eps): the boundary-layer replacement of sign() (ERRATA, practical notes).
inline double sat(double v, double eps) {
  if (eps <= 0.0) return sign(v);
  return std::clamp(v / eps, -1.0, 1.0);
}

// |v|^p * sign(v)
inline double sig_pow(double v, double p) { return std::pow(std::abs(v), p) * sign(v); }

inline double clamp_abs(double v, double limit) { return std::clamp(v, -limit, limit); }

constexpr double kDegToRad = M_PI / 180.0;

// Discrete first-order low-pass filter, exact for a zero-order-hold input.
// cutoff_hz <= 0 disables it (output = input).
class LowPass {
 public:
  void configure(double cutoff_hz) { cutoff_hz_ = cutoff_hz; alpha_dt_ = -1.0; }
  void reset(double value) { y_ = value; initialised_ = true; }
  void clear() { initialised_ = false; }  // next input initialises the output
  double step(double x, double dt_s) {
    if (cutoff_hz_ <= 0.0 || !initialised_) { y_ = x; initialised_ = true; return y_; }
    if (dt_s != alpha_dt_) {  // the period rarely changes: cache exp()
      alpha_ = 1.0 - std::exp(-2.0 * M_PI * cutoff_hz_ * dt_s);
      alpha_dt_ = dt_s;
    }
    y_ += alpha_ * (x - y_);
    return y_;
  }
  double value() const { return y_; }

 private:
  double cutoff_hz_ = 0.0;
  double alpha_ = 0.0, alpha_dt_ = -1.0;
  double y_ = 0.0;
  bool initialised_ = false;
};

// The interval a component steps over, from the plant's clock (the sim_time
// of its input): the nominal period until the clock has moved, then the time
// since the last sample, clamped to [0.2, max_periods] periods (as PX4 clamps
// dt): a stall is stepped over once, never as a huge dt.
class StepInterval {
 public:
  StepInterval(double period_s, double max_periods) : period_(period_s), max_periods_(max_periods) {}
  double next(double now_s) {
    double dt = last_ > 0.0 ? std::clamp(now_s - last_, 0.2 * period_, max_periods_ * period_) : period_;
    // Within a nanosecond of a period it is the period: the sim clock's
    // rounding, not time; the laws' filters then keep their cached exp().
    if (std::abs(dt - period_) <= 1e-9) dt = period_;
    note(now_s);
    return dt;
  }
  void note(double now_s) { last_ = std::max(last_, now_s); }  // a sample not stepped on
  double last() const { return last_; }

 private:
  double period_, max_periods_;
  double last_ = 0.0;
};

// 2nd-order command filter with rate and acceleration limits (ERRATA #8):
// gives a smooth command and its first two derivatives without finite
// differences. Integrated with substeps <= 0.2 ms (wn h <= 0.02 at wn = 100 rad/s).
class CommandFilter2 {
 public:
  void configure(double wn_rad_s, double zeta, double rate_limit, double acc_limit) {
    wn_ = wn_rad_s; zeta_ = zeta; rate_limit_ = rate_limit; acc_limit_ = acc_limit;
  }
  void reset(double value, double rate = 0.0) { x_ = value; v_ = rate; a_ = 0.0; has_input_ = false; }
  // The input moves linearly from the previous call's value to `input` over
  // dt (first-order hold): a staircase input at the position rate would make
  // the acceleration output jump at every update.
  void step(double input, double dt_s) {
    const int substeps = std::max(1, static_cast<int>(std::ceil(dt_s / 2e-4)));
    const double h = dt_s / substeps;
    const double from = has_input_ ? last_input_ : input;
    last_input_ = input;
    has_input_ = true;
    for (int i = 0; i < substeps; ++i) {
      const double u = from + (input - from) * (i + 1) / substeps;
      const double a = clamp_abs(wn_ * wn_ * (u - x_) - 2.0 * zeta_ * wn_ * v_, acc_limit_);
      const double v_before = v_;
      v_ = clamp_abs(v_ + a * h, rate_limit_);  // semi-implicit Euler
      x_ += v_ * h;
      // The acceleration the output really had over the last substep: 0 while
      // the rate is at its limit, so a setpoint that is not accelerating
      // gets no feedforward.
      if (i == substeps - 1) a_ = (v_ - v_before) / h;
    }
  }
  double value() const { return x_; }
  double rate() const { return v_; }
  double acceleration() const { return a_; }

 private:
  double wn_ = 100.0, zeta_ = 0.7, rate_limit_ = 1e9, acc_limit_ = 1e9;
  double x_ = 0.0, v_ = 0.0, a_ = 0.0;
  double last_input_ = 0.0;
  bool has_input_ = false;
};

}  // namespace quad
