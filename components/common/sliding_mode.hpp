// One channel of the paper's sliding-mode laws (eq. 8, 17-18, 23-24). The
// attitude and position laws apply it per axis; one place owns the math.
#pragma once
#include <cmath>

#include "math_util.hpp"
#include "params.hpp"

namespace quad {

enum class LawForm { kPaper, kPractical };

inline const char* to_string(LawForm f) { return f == LawForm::kPaper ? "paper" : "practical"; }

class SlidingModeAxis {
 public:
  void configure(const SmcGains& gains, LawForm form, bool supertwisting,
                 const PracticalParams& practical, double eps_edot, double eps_sigma) {
    g_ = gains;
    form_ = form;
    supertwisting_ = supertwisting;
    eps_edot_ = eps_edot;
    eps_sigma_ = eps_sigma;
    integral_limit_ = practical.st_integral_limit;
  }
  void reset() { sign_integral_ = 0.0; }

  // Nonsingular terminal sliding surface, eq. (8): sigma = e + kappa |e'|^gamma sign(e').
  double sigma(double e, double e_dot) const { return e + g_.kappa * sig_pow(e_dot, g_.gamma); }

  // The feedback part of eq. (18)/(24), in acceleration units:
  //   -|e'|^(2-gamma) sign(e') / (kappa gamma) - tau1 sigma - tau2 sign(sigma)
  //   [- beta1 |sigma|^(1/2) sign(sigma) - beta2 int_0^t sign(sigma) dt]   (ERRATA #13, #14)
  // practical form: e'/(|e'|+eps)^(gamma-1) and sat(sigma/eps) (ERRATA practical notes).
  double step(double e, double e_dot, double dt_s) {
    const double s = sigma(e, e_dot);
    const double switching = form_ == LawForm::kPaper ? sign(s) : sat(s, eps_sigma_);
    const double terminal =
        form_ == LawForm::kPaper
            ? sig_pow(e_dot, 2.0 - g_.gamma)
            : e_dot / std::pow(std::abs(e_dot) + eps_edot_, g_.gamma - 1.0);
    double u = -terminal / (g_.kappa * g_.gamma) - g_.tau1 * s - g_.tau2 * switching;
    if (supertwisting_) {
      sign_integral_ += switching * dt_s;
      if (form_ == LawForm::kPractical && g_.beta2 > 0.0)  // anti-windup
        sign_integral_ = clamp_abs(sign_integral_, integral_limit_ / g_.beta2);
      u += -g_.beta1 * std::sqrt(std::abs(s)) * switching - g_.beta2 * sign_integral_;
    }
    last_sigma_ = s;
    return u;
  }
  double last_sigma() const { return last_sigma_; }

 private:
  SmcGains g_;
  LawForm form_ = LawForm::kPractical;
  bool supertwisting_ = true;
  double eps_edot_ = 0.05, eps_sigma_ = 0.02, integral_limit_ = 10.0;
  double sign_integral_ = 0.0;
  double last_sigma_ = 0.0;
};

}  // namespace quad
