// The disturbance observer's stage, one for quad-observer and quadsim: the
// observer, its input rule (ObserverFeed: the newest valid command, hold
// without one, reset on the ground), the interval it steps over (at most
// kMaxStepPeriods) and what it reports (one event per run of rejected
// commands; the notice when the plant's clock starts). Pure: time is passed in.
#pragma once
#include "../common/event_outbox.hpp"
#include "observer_feed.hpp"

namespace quad::observer {

class ObserverStage {
 public:
  static constexpr double kMaxStepPeriods = 20.0;

  void configure(const Profile& p) {
    dob_.configure(p.vehicle, observer_params(p));
    feed_.configure(p.vehicle, p.failsafe.cmd_timeout_ms);
    interval_ = StepInterval(1.0 / p.rates.observer_hz, kMaxStepPeriods);
  }

  // A command that arrived at plant time t (its rotor speeds and achieved wrench).
  void offer_command(double t, const Vector4& rotor_speed_rad_s, const Wrench& achieved) {
    if (feed_.offer(t, rotor_speed_rad_s, achieved)) rejected_.accept();
    else if (rejected_.reject()) events_.push(t, "rejected actuator_cmd (non-finite or out-of-range rotor speeds)");
  }

  // One observer tick on the measurement at plant time t: the estimate.
  const Vector6& step(double t, const RigidState& measured) {
    if (feed_.tick(dob_, interval_, measured, t) && !running_) {
      events_.notice(t, "plant clock running: observer active");
      running_ = true;
    }
    return dob_.estimate();
  }

  const RunLimitedReporter& rejected_commands() const { return rejected_; }
  EventOutbox& events() { return events_; }

 private:
  DisturbanceObserver dob_;
  ObserverFeed feed_;
  StepInterval interval_{1e-3, kMaxStepPeriods};
  bool running_ = false;
  RunLimitedReporter rejected_;
  EventOutbox events_;
};

}  // namespace quad::observer
