// External disturbances Delta(t) of the scenarios (docs/paper.md)
// and the seeded random drag process of scenario 2. Pure core.
#pragma once
#include <array>
#include <string>

#include "../common/dynamics.hpp"
#include "../common/params.hpp"
#include "../common/random.hpp"

namespace quad::plant {

// One building block on one channel: constant, step amplitude*H(t - t0),
// or sine amplitude*sin(omega t + phase).
struct DisturbanceTerm {
  enum class Kind { kConstant, kStep, kSine } kind = Kind::kConstant;
  int channel = 0;          // 0..5 = x, y, z, phi, theta, psi
  double amplitude = 0.0;   // [m/s^2] or [rad/s^2]
  double param = 0.0;       // step time [s] or angular frequency [rad/s]
  double phase = 0.0;       // [rad] (sine)
};

class DisturbanceProfile {
 public:
  static constexpr int kMaxTerms = 48;
  // Adds a term; throws std::invalid_argument when full.
  void add(const DisturbanceTerm& term);
  Vector6 at(double t_s) const;
  int size() const { return count_; }
  // at(t) for a plant that calls at times period_s apart: each sine the
  // previous one rotated by omega * period (two products, no libm sine),
  // from libm again every kResyncSteps calls and at any other interval.
  // Agrees with at() to 1e-12 of each amplitude (sensors_test).
  void set_period(double period_s);
  Vector6 next(double t_s);

  // "phi:step:2:12; x:sine:0.4:0.8[:phase]; z:const:0.1" (usable from YAML and --set).
  // Throws std::invalid_argument naming the bad term.
  void add_from_text(const std::string& text);

 private:
  static constexpr int kResyncSteps = 1000;
  struct Oscillator {
    double sin_step = 0.0, cos_step = 1.0;  // of omega * period
    double s = 0.0, c = 1.0;                // of the term's argument at last_t_
  };
  std::array<DisturbanceTerm, kMaxTerms> terms_{};
  std::array<Oscillator, kMaxTerms> osc_{};
  int count_ = 0;
  double period_s_ = 0.0, last_t_ = 0.0;
  int steps_left_ = 0;  // recurrence steps before the next libm resync
};

// The scenario's Delta (square: paper scenario 1; figure8: scenario 2; hover: none).
DisturbanceProfile scenario_disturbance(const std::string& scenario_name);

// True drag K = K_nominal + U(0, Kmax), redrawn every `redraw_s` (scenario 2).
class RandomDrag {
 public:
  void configure(const Vector6& nominal, double kmax_trans, double kmax_rot, double redraw_s,
                 bool enabled, unsigned long seed);
  // Piecewise constant in time; call with non-decreasing t.
  const Vector6& at(double t_s);

 private:
  Vector6 nominal_ = Vector6::Zero();
  Vector6 current_ = Vector6::Zero();
  double kmax_trans_ = 0.0, kmax_rot_ = 0.0, redraw_s_ = 0.5, next_redraw_s_ = 0.0;
  bool enabled_ = false;
  Random rng_;
};

// The scenario's environment from a profile: Delta(t) (scenario profile plus
// scenario.extra_disturbance) and the drag process (scenario.random_drag:
// auto = on for figure8, the paper's scenario 2). The one place that decides
// it, for the plant node and quadsim alike. Throws std::invalid_argument on a
// bad extra_disturbance term.
struct Environment {
  DisturbanceProfile disturbance;
  RandomDrag drag;
};
void configure_environment(const Profile& profile, Environment* env);

}  // namespace quad::plant
