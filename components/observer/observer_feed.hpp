// The observer's input rule, one for quad-observer and quadsim (so a quadsim
// run and a distributed run differ only in transport and timing):
// - what the observer is told was applied is the newest *valid* actuator
//   command: its achieved wrench and the sigma-bar of its rotor speeds; a
//   non-finite or out-of-range one (common/command_check.hpp) is rejected,
//   counted, and refreshes nothing;
// - without a valid command for the plant's command timeout
//   (failsafe.cmd_timeout_ms) the applied wrench is unknown (the plant's
//   failsafe flies): the observer holds its estimate and tracks the state;
// - before the plant's clock moves (sim time 0, on the ground) it stays reset:
//   the ground reaction would look like a disturbance.
// Pure core: time is the plant's sim time, passed in.
#pragma once
#include "../common/command_check.hpp"
#include "../common/math_util.hpp"
#include "disturbance_observer.hpp"

namespace quad::observer {

// The observer's parameters for a profile: the paper form is the law as
// printed, without the output low-pass.
inline ObserverParams observer_params(const Profile& p) {
  ObserverParams op = p.observer;
  if (p.controller.form == "paper") op.output_lpf_hz = 0.0;
  return op;
}

class ObserverFeed {
 public:
  void configure(const VehicleParams& vehicle, double cmd_timeout_ms) {
    vehicle_ = vehicle;
    timeout_ms_ = cmd_timeout_ms;
    has_valid_ = false;
    rejected_ = 0;
  }

  // A command that arrived at plant time t_s. False (and counted) when rejected.
  bool offer(double t_s, const Vector4& rotor_speed_rad_s, const Wrench& achieved) {
    if (check_rotor_speeds(vehicle_, rotor_speed_rad_s) != CommandFault::kNone || !achieved.allFinite()) {
      ++rejected_;
      return false;
    }
    applied_ = achieved;
    sigma_bar_ = sigma_bar_of(rotor_speed_rad_s);
    valid_t_ = t_s;
    has_valid_ = true;
    return true;
  }

  // A valid command within the timeout at t_s.
  bool live(double t_s) const { return has_valid_ && (t_s - valid_t_) * 1e3 <= timeout_ms_; }

  // One observer tick on the measurement at plant time t_s: steps over the
  // interval since the last step, holds, or stays reset (the rule above).
  // True when it stepped.
  bool tick(DisturbanceObserver& dob, StepInterval& interval, const RigidState& measured, double t_s) const {
    if (live(t_s) && t_s > interval.last()) {
      dob.step({measured, applied_, sigma_bar_}, interval.next(t_s));
      return true;
    }
    if (t_s <= 0.0) dob.reset();
    else if (has_valid_) dob.hold(measured);  // flying, no valid command live
    interval.note(t_s);
    return false;
  }

  unsigned long rejected() const { return rejected_; }

 private:
  VehicleParams vehicle_;
  double timeout_ms_ = 20.0;
  Wrench applied_ = Wrench::Zero();
  double sigma_bar_ = 0.0;
  double valid_t_ = 0.0;
  bool has_valid_ = false;
  unsigned long rejected_ = 0;
};

}  // namespace quad::observer
