// Position laws behind one interface and the position controller core:
// law -> virtual controls (eq. 4) -> attitude reference (eq. 5, ERRATA #7)
// -> tilt limit -> 2nd-order command filter (ERRATA #8) -> U1 (eq. 24).
// Pure core.
#pragma once
#include <array>
#include <memory>
#include <string>

#include "../common/dynamics.hpp"
#include "../common/law_table.hpp"
#include "../common/math_util.hpp"
#include "../common/params.hpp"
#include "../common/sliding_mode.hpp"

namespace quad::position {

struct PositionInput {
  RigidState measured;
  ReferenceData reference;
  Vector3 disturbance_hat = Vector3::Zero();  // Delta-hat x, y, z [m/s^2]
  double sim_time = 0.0;                      // now [s]
};

// A law returns the virtual controls nu_x, nu_y and U_z [m/s^2] (U_z includes g).
class PositionLaw {
 public:
  virtual ~PositionLaw() = default;
  virtual const char* name() const = 0;
  virtual void configure(const LawParams& params, LawForm form, bool use_observer) = 0;
  virtual void reset() = 0;
  virtual Vector3 step(const PositionInput& in, double dt_s) = 0;
};

class SmcPositionLaw final : public PositionLaw {
 public:
  explicit SmcPositionLaw(bool supertwisting) : supertwisting_(supertwisting) {}
  const char* name() const override { return supertwisting_ ? "stntsmc" : "ntsmc"; }
  void configure(const LawParams& params, LawForm form, bool use_observer) override;
  void reset() override;
  Vector3 step(const PositionInput& in, double dt_s) override;

 private:
  bool supertwisting_;
  bool use_observer_ = true;
  VehicleParams vehicle_;
  SlidingModeAxis axes_[3];
  LowPass velocity_filter_[3];
};

class PidPositionLaw final : public PositionLaw {
 public:
  const char* name() const override { return "pid"; }
  void configure(const LawParams& params, LawForm form, bool use_observer) override;
  void reset() override;
  Vector3 step(const PositionInput& in, double dt_s) override;

 private:
  PidGains g_;
  double gravity_ = 9.81;
  Vector3 integral_ = Vector3::Zero();
  Vector3 prev_error_ = Vector3::Zero();
  bool has_prev_ = false;
  LowPass velocity_filter_[3];
  LowPass derivative_filter_[3];
};

// The position loop's controller table (kLawNames order).
const LawTable<PositionLaw>& position_law_table();
std::unique_ptr<PositionLaw> make_position_law(const std::string& name);  // nullptr if unknown

struct PositionOutput {
  Vector3 attitude = Vector3::Zero();      // filtered phi_d, theta_d, psi_d [rad]
  Vector3 rate = Vector3::Zero();          // [rad/s]
  Vector3 acceleration = Vector3::Zero();  // [rad/s^2]
  double thrust_u1 = 0.0;                  // [N]
  Vector3 virtual_accel = Vector3::Zero(); // nu_x, nu_y, U_z [m/s^2]
  bool input_fault = false;
  bool measurement_stale = false;  // held: no measurement newer than the last step's
};

// Reference governor (RecoveryParams): pure, one step per controller step.
class ReferenceGovernor {
 public:
  void configure(const RecoveryParams& params) { params_ = params; reset(); }
  void reset() { tracking_ = governing_ = false; }
  // The reference the laws should track now: `reference` itself, or, during a
  // recovery, the governed point (position, velocity, acceleration replaced).
  ReferenceData step(const ReferenceData& reference, const RigidState& measured, double dt_s);
  bool governing() const { return governing_; }
  // The last step held the point on its leash: the vehicle is not following.
  bool leashed() const { return leashed_; }
  uint64_t recoveries() const { return recoveries_; }

 private:
  RecoveryParams params_;
  bool tracking_ = false;   // the error has been small once (take-off is not a recovery)
  bool governing_ = false, leashed_ = false;
  Vector3 position_ = Vector3::Zero(), velocity_ = Vector3::Zero();
  uint64_t recoveries_ = 0;
};

// What the position controller is configured with.
struct PositionControllerParams {
  LoopLaws laws;
  LimitParams limits;
  RecoveryParams recovery;
};

class PositionController {
 public:
  // Its parameters in a profile; its laws' alone (gains changed in flight).
  static PositionControllerParams params_of(const Profile& p);
  static LawParams law_params_of(const Profile& p);
  void configure(const PositionControllerParams& params);
  void configure(const Profile& p) { configure(params_of(p)); }
  bool request(const std::string& law, const std::string& form, std::string* reason);
  // New law parameters (gains the caller validated), at the next step, bumpless.
  void set_law_params(const LawParams& params) { laws_.set_params(params); }
  void reset(const RigidState& now);
  PositionOutput step(const PositionInput& in, double dt_s);

  const char* active_law() const { return laws_.active_law(); }
  LawForm form() const { return laws_.form(); }
  const LawParams& law_params() const { return laws_.params(); }
  const ReferenceGovernor& governor() const { return governor_; }

 private:
  ReferenceGovernor governor_;
  LawSwitch<PositionLaw> laws_{position_law_table(), "position"};
  PositionControllerParams params_;
  CommandFilter2 filter_[2];  // phi_d, theta_d
  Vector3 last_virtual_ = Vector3::Zero();
  Vector3 bumpless_offset_ = Vector3::Zero();
  PositionOutput last_good_;
  bool started_ = false;
  double last_step_sim_time_ = -1.0;  // sim time of the measurement last stepped on [s]
};

}  // namespace quad::position
