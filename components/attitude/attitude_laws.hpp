// Attitude laws behind one interface, and the attitude controller core that
// owns a table of them (Crazyflie-style), swaps between ticks with a bumpless
// hand-over (ros2_control-style) and ends in the mixer. Pure core.
#pragma once
#include <array>
#include <memory>
#include <string>

#include "../common/dynamics.hpp"
#include "../common/law_table.hpp"
#include "../common/params.hpp"
#include "../common/sliding_mode.hpp"
#include "../common/descent_guidance.hpp"
#include "../common/mixer.hpp"

namespace quad::attitude {

struct AttitudeSetpointData {
  Vector3 attitude = Vector3::Zero();      // phi_d, theta_d, psi_d [rad]
  Vector3 rate = Vector3::Zero();          // [rad/s]
  Vector3 acceleration = Vector3::Zero();  // [rad/s^2]
  double thrust_u1 = 0.0;                  // [N]
  double sim_time = 0.0;                   // [s] time the setpoint refers to
};

struct AttitudeInput {
  RigidState measured;                  // attitude and Euler rates are used
  AttitudeSetpointData setpoint;
  Vector3 disturbance_hat = Vector3::Zero();  // Delta-hat phi, theta, psi [rad/s^2]
  double sigma_bar = 0.0;               // of the last command [rad/s]
  double sim_time = 0.0;                // now [s]
};

// One law: torques U_phi, U_theta, U_psi [N m] from the input.
class AttitudeLaw {
 public:
  virtual ~AttitudeLaw() = default;
  virtual const char* name() const = 0;
  virtual void configure(const LawParams& params, LawForm form, bool use_observer) = 0;
  virtual void reset() = 0;
  virtual Vector3 step(const AttitudeInput& in, double dt_s) = 0;
};

// ntsmc (eq. 17) or stntsmc (eq. 24) depending on `supertwisting`.
class SmcAttitudeLaw final : public AttitudeLaw {
 public:
  explicit SmcAttitudeLaw(bool supertwisting) : supertwisting_(supertwisting) {}
  const char* name() const override { return supertwisting_ ? "stntsmc" : "ntsmc"; }
  void configure(const LawParams& params, LawForm form, bool use_observer) override;
  void reset() override;
  Vector3 step(const AttitudeInput& in, double dt_s) override;

 private:
  bool supertwisting_;
  bool use_observer_ = true;
  LawForm form_ = LawForm::kPractical;
  VehicleParams vehicle_;
  Vector6 drag_nominal_ = Vector6::Zero();
  SlidingModeAxis axes_[3];
  LowPass rate_filter_[3];
};

// PX4-style: P on attitude -> PID on rate; ignores Delta-hat.
class PidAttitudeLaw final : public AttitudeLaw {
 public:
  const char* name() const override { return "pid"; }
  void configure(const LawParams& params, LawForm form, bool use_observer) override;
  void reset() override;
  Vector3 step(const AttitudeInput& in, double dt_s) override;

 private:
  PidGains g_;
  VehicleParams vehicle_;
  Vector3 integral_ = Vector3::Zero();
  Vector3 prev_rate_error_ = Vector3::Zero();
  bool has_prev_ = false;
  LowPass rate_filter_[3];
  LowPass derivative_filter_[3];
};

// The attitude loop's controller table (kLawNames order).
const LawTable<AttitudeLaw>& attitude_law_table();
std::unique_ptr<AttitudeLaw> make_attitude_law(const std::string& name);  // nullptr if unknown

// What the controller flew this tick (its own degradation, docs/fault-tolerance.md#failsafe).
enum class SetpointUse : unsigned char {
  kSetpoint = 0,  // the position controller's setpoint
  kLevel = 1,     // no valid setpoint within failsafe.setpoint_timeout_ms: level, bounded descent
  kLanded = 2,    // level descent reached the ground: motors idle
};
const char* to_string(SetpointUse u);

struct AttitudeOutput {
  MixerResult mix;
  Wrench desired = Wrench::Zero();
  bool input_fault = false;   // a non-finite value was replaced by the last good command
  bool setpoint_rejected = false;  // this tick's setpoint was invalid (counted as missing)
  bool setpoint_held = false;      // no newer setpoint for 1.5 position periods: flown at rest
  SetpointUse setpoint_use = SetpointUse::kSetpoint;
};

// What the attitude controller is configured with.
struct AttitudeControllerParams {
  LoopLaws laws;
  LimitParams limits;
  FailsafeParams failsafe;          // its own degradation: level hold, bounded descent
  double setpoint_period_s = 5e-3;  // the position loop's period (a setpoint older is held)
};

class AttitudeController {
 public:
  // Its parameters in a profile; its laws' alone (gains changed in flight).
  static AttitudeControllerParams params_of(const Profile& p);
  static LawParams law_params_of(const Profile& p);
  // Builds every law once (no allocation later); selects params.laws.initial.
  void configure(const AttitudeControllerParams& params);
  void configure(const Profile& p) { configure(params_of(p)); }
  // Switches law/form at the next step, seeded from the current command (bumpless).
  // Returns false with a reason for an unknown law or form.
  bool request(const std::string& law, const std::string& form, std::string* reason);
  // New law parameters (gains the caller validated), at the next step, bumpless.
  void set_law_params(const LawParams& params) { laws_.set_params(params); }
  void reset();
  AttitudeOutput step(const AttitudeInput& in, double dt_s);
  // A setpoint the controller may fly: finite, tilt within limits.tilt_max_deg
  // (+1 deg), thrust within [0, the rotors' maximum].
  bool setpoint_valid(const AttitudeSetpointData& sp) const;

  const char* active_law() const { return laws_.active_law(); }
  LawForm form() const { return laws_.form(); }
  const LawParams& law_params() const { return laws_.params(); }

 private:
  LawSwitch<AttitudeLaw> laws_{attitude_law_table(), "attitude"};
  AttitudeControllerParams params_;
  Mixer mixer_;
  Vector3 last_torque_ = Vector3::Zero();
  Vector3 bumpless_offset_ = Vector3::Zero();
  Wrench last_good_ = Wrench::Zero();
  bool started_ = false;
  // Setpoint guard: the newest valid setpoint and the level setpoint's yaw.
  AttitudeSetpointData valid_setpoint_;
  bool has_valid_setpoint_ = false;
  double setpoint_arrived_s_ = 0.0;  // measurement time at which the newest valid setpoint came [s]
  SetpointUse use_ = SetpointUse::kSetpoint;
  double ground_since_s_ = 0.0;  // measured on the ground since [s]
  DescentGuidance guidance_;  // the level descent over the spot where the setpoint was lost
};

}  // namespace quad::attitude
