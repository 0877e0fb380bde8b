#include "plant.hpp"

#include <cmath>

namespace quad::plant {

void Plant::configure(const Profile& p) {
  vehicle_params_ = p.vehicle;
  vehicle_.configure(p.vehicle, p.rates.plant_substeps);
  RigidState start;  // on the ground where the vehicle stands (a fleet's: its start point)
  start.position = {p.vehicle.start_m[0], p.vehicle.start_m[1], 0.0};
  vehicle_.reset(start);
  configure_environment(p, &env_);
  failsafe_.configure(p.failsafe, p.vehicle, p.limits.mixer_raise_ceiling_g);
  last_valid_.setZero();
  flying_ = last_rejected_ = false;
  rejected_ = rejected_bursts_ = 0;
}

CommandResult Plant::command(double t_s, double dt_s, bool arrived, const Vector4& rotor_speed_rad_s) {
  CommandResult r;
  if (arrived) {
    r.fault = check(rotor_speed_rad_s);
    if (r.fault == CommandFault::kNone) {
      r.accepted = true;
      last_valid_ = rotor_speed_rad_s;
    } else {
      ++rejected_;
      if (!last_rejected_) ++rejected_bursts_;
    }
    last_rejected_ = r.fault != CommandFault::kNone;
  }
  flying_ = flying_ || r.accepted;
  if (!flying_) return r;  // at rest on the ground until the first valid command
  r.mode = failsafe_.update(t_s, r.accepted, vehicle_.on_ground(), vehicle_.state(), &r.mode_changed);
  vehicle_.set_rotor_command(failsafe_.rotor_command(r.mode, last_valid_, vehicle_.state(), dt_s));
  return r;
}

EnvironmentSample Plant::environment(double t_s) {
  EnvironmentSample e;
  e.disturbance = env_.disturbance.next(t_s);
  e.drag = env_.drag.at(t_s);
  e.lumped = vehicle_.lumped_disturbance(e.disturbance, e.drag);
  return e;
}

void Plant::advance(const EnvironmentSample& env, double dt_s) {
  vehicle_.step(dt_s, env.disturbance, env.drag);
}

}  // namespace quad::plant
