// The attitude controller's stage: the controller plus its input rule, one
// for quad-attitude and quadsim. It steps on each measurement once a setpoint
// and an estimate have come, over the interval since its last step (at most
// kMaxStepPeriods), with sigma-bar of its own last command; it counts an
// invalid fresh setpoint (one event per run) and reports each change of what
// it flies (setpoint, level hold, descent). Pure: time is passed in.
#pragma once
#include "../common/event_outbox.hpp"
#include "../common/math_util.hpp"
#include "attitude_laws.hpp"

namespace quad::attitude {

class AttitudeStage {
 public:
  static constexpr double kMaxStepPeriods = 20.0;  // one clamped step over a stall

  void configure(const Profile& p) {
    ctrl_.configure(p);
    interval_ = StepInterval(1.0 / p.rates.attitude_hz, kMaxStepPeriods);
  }

  // One step at plant time t on the measurement, with the newest setpoint
  // (setpoint_fresh: it came since the last step) and estimate.
  const AttitudeOutput& step(double t, const RigidState& measured, const AttitudeSetpointData& setpoint,
                             bool setpoint_fresh, const Vector3& disturbance_hat) {
    if (!ready_) {
      events_.notice(t, "inputs complete: %s (%s) active", ctrl_.active_law(), to_string(ctrl_.form()));
      ready_ = true;
    }
    AttitudeInput in;
    in.measured = measured;
    in.setpoint = setpoint;
    in.disturbance_hat = disturbance_hat;
    in.sim_time = t;
    in.sigma_bar = sigma_bar_of(out_.mix.rotor_speed);  // of the last command
    out_ = ctrl_.step(in, interval_.next(t));
    if (setpoint_fresh) {
      if (!out_.setpoint_rejected) rejected_.accept();
      else if (rejected_.reject()) events_.push(t, "rejected attitude_setpoint (non-finite or beyond the limits)");
    }
    if (out_.setpoint_use != setpoint_use_) {
      events_.push(t, "flying %s", to_string(out_.setpoint_use));
      setpoint_use_ = out_.setpoint_use;
    }
    return out_;
  }

  AttitudeController& controller() { return ctrl_; }
  const AttitudeOutput& output() const { return out_; }
  bool ready() const { return ready_; }  // has stepped: its inputs were complete
  const RunLimitedReporter& rejected_setpoints() const { return rejected_; }
  EventOutbox& events() { return events_; }

 private:
  AttitudeController ctrl_;
  StepInterval interval_{1e-3, kMaxStepPeriods};
  AttitudeOutput out_;  // motors off until the first step
  bool ready_ = false;
  SetpointUse setpoint_use_ = SetpointUse::kSetpoint;
  RunLimitedReporter rejected_;
  EventOutbox events_;
};

}  // namespace quad::attitude
