// The plant core: airframe + motors (VehicleModel), the scenario's
// environment (disturbance, random drag) and the command-loss failsafe, as one
// thing that quad-plant and quadsim both run, so both fly the same vehicle.
// A command enters through command(): a non-finite or out-of-range one is
// rejected and counted, and counts as missing (it never refreshes the
// failsafe's timeout). Pure core: time is passed in; no allocation.
#pragma once
#include "../common/command_check.hpp"
#include "../common/params.hpp"
#include "disturbance.hpp"
#include "failsafe.hpp"
#include "vehicle_model.hpp"

namespace quad::plant {

using quad::CommandFault;

// What one tick's command() did.
struct CommandResult {
  CommandFault fault = CommandFault::kNone;  // of the command offered this tick (none if none)
  bool accepted = false;                     // a valid command was applied this tick
  FailsafeMode mode = FailsafeMode::kNormal;
  bool mode_changed = false;
};

// The environment at one time: what true_state publishes besides the state.
struct EnvironmentSample {
  Vector6 disturbance = Vector6::Zero();  // Delta [m/s^2, rad/s^2]
  Vector6 drag = Vector6::Zero();         // true K
  Vector6 lumped = Vector6::Zero();       // what an observer with Table 1's K sees
};

// Everything true_state carries at one tick: quad-plant publishes it and
// quadsim records it, both through msgs/convert.hpp.
struct TruthSample {
  RigidState state;
  Vector3 acceleration = Vector3::Zero();  // world [m/s^2]
  Vector4 rotor_speed = Vector4::Zero();   // actual [rad/s]
  EnvironmentSample environment;
  FailsafeMode failsafe = FailsafeMode::kNormal;
  unsigned long failsafe_entries = 0;
};

class Plant {
 public:
  void configure(const Profile& profile);
  // Place the vehicle in a state (tests; a flight starts at rest at the origin).
  void reset(const RigidState& state) { vehicle_.reset(state); }
  // The rotor-speed check (common/command_check.hpp).
  CommandFault check(const Vector4& rotor_speed_rad_s) const { return check_rotor_speeds(vehicle_params_, rotor_speed_rad_s); }
  // This tick's command at plant time t_s, held for the tick dt_s: `arrived`
  // when a new command came (rotor speeds [rad/s]). Applies it, or the
  // failsafe's rotor speeds.
  CommandResult command(double t_s, double dt_s, bool arrived, const Vector4& rotor_speed_rad_s);
  // The environment at t_s for the current state.
  EnvironmentSample environment(double t_s);
  // Integrate eq. (1) over dt_s in `env`, the environment(t_s) of the step's start.
  void advance(const EnvironmentSample& env, double dt_s);
  // The vehicle now, with the environment `env` it flies in.
  TruthSample truth(const EnvironmentSample& env) const {
    return {vehicle_.state(), vehicle_.acceleration(), vehicle_.rotor_speed(), env, failsafe_.mode(), failsafe_.entries()};
  }

  bool flying() const { return flying_; }  // since the first valid command
  const VehicleModel& vehicle() const { return vehicle_; }
  const Failsafe& failsafe() const { return failsafe_; }
  unsigned long rejected() const { return rejected_; }
  unsigned long rejected_bursts() const { return rejected_bursts_; }  // runs of consecutive rejections

 private:
  VehicleParams vehicle_params_;
  VehicleModel vehicle_;
  Environment env_;
  Failsafe failsafe_;
  Vector4 last_valid_ = Vector4::Zero();
  bool flying_ = false;
  bool last_rejected_ = false;
  unsigned long rejected_ = 0, rejected_bursts_ = 0;
};

}  // namespace quad::plant
