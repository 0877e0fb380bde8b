// The position controller's stage: the controller plus its input rule, one
// for quad-position and quadsim. The newest reference is the one in use (an
// older one is stale: a writer without the plant's clock, a replay; counted,
// one event per run); the controller is reset on the first complete inputs
// and steps over the interval since its last step (at most kMaxStepPeriods);
// each recovery of the reference governor is reported. Pure: time is passed in.
#pragma once
#include "../common/event_outbox.hpp"
#include "../common/math_util.hpp"
#include "position_laws.hpp"

namespace quad::position {

class PositionStage {
 public:
  static constexpr double kMaxStepPeriods = 4.0;  // a longer gap flies as 4 periods (the governor takes the rest)

  void configure(const Profile& p) {
    ctrl_.configure(p);
    interval_ = StepInterval(1.0 / p.rates.position_hz, kMaxStepPeriods);
  }

  // The newest reference the transport holds, at plant time t.
  void offer_reference(double t, const ReferenceData& r) {
    if (!has_reference_ || r.sim_time >= reference_.sim_time) {
      reference_ = r;
      has_reference_ = true;
      rejected_.accept();
    } else if (rejected_.reject()) {
      events_.push(t, "rejected reference of t=%.3f (older than the one in use, t=%.3f)", r.sim_time, reference_.sim_time);
    }
  }
  bool has_reference() const { return has_reference_; }

  // One step at plant time t once a reference is in use.
  const PositionOutput& step(double t, const RigidState& measured, const Vector3& disturbance_hat) {
    const PositionInput in{measured, reference_, disturbance_hat, t};
    if (!ready_) {
      events_.notice(t, "inputs complete: %s (%s) active", ctrl_.active_law(), to_string(ctrl_.form()));
      ctrl_.reset(measured);
      ready_ = true;
    }
    out_ = ctrl_.step(in, interval_.next(t));
    if (ctrl_.governor().recoveries() > recoveries_reported_) {  // docs/fault-tolerance.md#failsafe: the reference governor
      recoveries_reported_ = ctrl_.governor().recoveries();
      events_.push(t, "recovery: closing on the reference from %.2f m", (reference_.position - measured.position).norm());
    }
    return out_;
  }

  PositionController& controller() { return ctrl_; }
  bool ready() const { return ready_; }
  const RunLimitedReporter& rejected_references() const { return rejected_; }
  EventOutbox& events() { return events_; }

 private:
  PositionController ctrl_;
  StepInterval interval_{1e-3, kMaxStepPeriods};
  ReferenceData reference_;
  bool has_reference_ = false;
  PositionOutput out_;
  bool ready_ = false;
  uint64_t recoveries_reported_ = 0;
  RunLimitedReporter rejected_;
  EventOutbox events_;
};

}  // namespace quad::position
