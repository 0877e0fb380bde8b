#include "attitude_laws.hpp"

#include <cmath>


namespace quad::attitude {

// ---- sliding-mode laws, eq. (17) and (24) ---------------------------------

void SmcAttitudeLaw::configure(const LawParams& p, LawForm form, bool use_observer) {
  vehicle_ = p.vehicle;
  drag_nominal_ = nominal_drag(p.vehicle);
  form_ = form;
  use_observer_ = use_observer;
  for (int i = 0; i < 3; ++i) {
    axes_[i].configure(p.smc, form, supertwisting_, p.practical, p.practical.eps_edot_attitude, p.practical.eps_sigma_attitude);
    rate_filter_[i].configure(form == LawForm::kPractical ? p.practical.gyro_lpf_hz : 0.0);
  }
  reset();
}

void SmcAttitudeLaw::reset() {
  for (auto& a : axes_) a.reset();
  for (auto& f : rate_filter_) f.clear();
}

Vector3 SmcAttitudeLaw::step(const AttitudeInput& in, double dt_s) {
  Vector3 rates;
  for (int i = 0; i < 3; ++i) rates[i] = rate_filter_[i].step(in.measured.euler_rates[i], dt_s);
  // A(chi) with Table 1's drag (ERRATA #1, #2, #4): rotational rows of eq. (3).
  const Vector6 drift = drift_terms(vehicle_, drag_nominal_, in.measured.velocity, rates, in.sigma_bar);
  const double inertia[3] = {vehicle_.jx, vehicle_.jy, vehicle_.jz};
  Vector3 torque;
  for (int i = 0; i < 3; ++i) {
    double e = in.measured.attitude[i] - in.setpoint.attitude[i];  // eq. (7)
    if (i == 2) e = wrap_pi(e);
    const double e_dot = rates[i] - in.setpoint.rate[i];
    const double dist = use_observer_ ? in.disturbance_hat[i] : 0.0;
    const double accel = in.setpoint.acceleration[i] - drift[3 + i] - dist + axes_[i].step(e, e_dot, dt_s);
    torque[i] = inertia[i] * accel;  // 1/B = J
  }
  return torque;
}

// ---- PID cascade ----------------------------------------------------------

void PidAttitudeLaw::configure(const LawParams& p, LawForm, bool) {
  g_ = p.pid;
  vehicle_ = p.vehicle;
  for (int i = 0; i < 3; ++i) {
    rate_filter_[i].configure(p.practical.gyro_lpf_hz);
    derivative_filter_[i].configure(30.0);
  }
  reset();
}

void PidAttitudeLaw::reset() {
  integral_.setZero();
  has_prev_ = false;
  for (auto& f : rate_filter_) f.clear();
  for (auto& f : derivative_filter_) f.clear();
}

Vector3 PidAttitudeLaw::step(const AttitudeInput& in, double dt_s) {
  const double inertia[3] = {vehicle_.jx, vehicle_.jy, vehicle_.jz};
  Vector3 torque;
  for (int i = 0; i < 3; ++i) {
    const double rate = rate_filter_[i].step(in.measured.euler_rates[i], dt_s);
    double att_error = in.setpoint.attitude[i] - in.measured.attitude[i];
    if (i == 2) att_error = wrap_pi(att_error);
    const double rate_sp = g_.att_p[i] * att_error + in.setpoint.rate[i];
    const double rate_error = rate_sp - rate;
    integral_[i] = clamp_abs(integral_[i] + g_.rate_i[i] * rate_error * dt_s, g_.integrator_limit);
    const double deriv = has_prev_ && dt_s > 0 ? (rate_error - prev_rate_error_[i]) / dt_s : 0.0;
    prev_rate_error_[i] = rate_error;
    const double d_term = g_.rate_d[i] * derivative_filter_[i].step(deriv, dt_s);
    torque[i] = inertia[i] * (g_.rate_p[i] * rate_error + integral_[i] + d_term + in.setpoint.acceleration[i]);
  }
  has_prev_ = true;
  return torque;
}

// ---- registry ---------------------------------------------------------------

const LawTable<AttitudeLaw>& attitude_law_table() {
  static const LawTable<AttitudeLaw> table{{
      {"stntsmc", "supertwisting NTSMC, eq. (24)",
       []() -> std::unique_ptr<AttitudeLaw> { return std::make_unique<SmcAttitudeLaw>(true); }},
      {"ntsmc", "nonsingular terminal SMC, eq. (17)",
       []() -> std::unique_ptr<AttitudeLaw> { return std::make_unique<SmcAttitudeLaw>(false); }},
      {"pid", "PX4-style P on attitude, PID on rate",
       []() -> std::unique_ptr<AttitudeLaw> { return std::make_unique<PidAttitudeLaw>(); }},
  }};
  return table;
}

std::unique_ptr<AttitudeLaw> make_attitude_law(const std::string& name) {
  for (const auto& e : attitude_law_table())
    if (name == e.name) return e.make();
  return nullptr;
}

// ---- controller -------------------------------------------------------------

LawParams AttitudeController::law_params_of(const Profile& p) { return {p.vehicle, p.gains.attitude, p.gains.pid, p.gains.practical}; }

AttitudeControllerParams AttitudeController::params_of(const Profile& p) {
  return {{law_params_of(p), p.controller.attitude, law_form(p.controller.form), p.controller.observer}, p.limits,
          p.failsafe, 1.0 / p.rates.position_hz};
}

void AttitudeController::configure(const AttitudeControllerParams& params) {
  params_ = params;
  laws_.configure(params.laws);
  guidance_.configure(params.failsafe, params.laws.params.vehicle);
  mixer_.configure(params.laws.params.vehicle, params.limits.mixer_raise_ceiling_g);
  reset();
}

bool AttitudeController::request(const std::string& law, const std::string& form, std::string* reason) {
  return laws_.request(law, form, reason);
}

void AttitudeController::reset() {
  laws_.reset_all();
  bumpless_offset_.setZero();
  last_torque_.setZero();
  started_ = false;
}

const char* to_string(SetpointUse u) {
  switch (u) {
    case SetpointUse::kSetpoint: return "setpoint";
    case SetpointUse::kLevel: return "level descent";
    case SetpointUse::kLanded: return "landed";
  }
  return "?";
}

bool AttitudeController::setpoint_valid(const AttitudeSetpointData& sp) const {
  if (!sp.attitude.allFinite() || !sp.rate.allFinite() || !sp.acceleration.allFinite() || !std::isfinite(sp.thrust_u1) ||
      !std::isfinite(sp.sim_time))
    return false;
  const double tilt_max = (params_.limits.tilt_max_deg + 1.0) * kDegToRad;
  const VehicleParams& v = laws_.params().vehicle;
  const double u1_max = 4.0 * v.b_thrust * v.rotor_max_rad_s * v.rotor_max_rad_s;
  return std::abs(sp.attitude[0]) <= tilt_max && std::abs(sp.attitude[1]) <= tilt_max && sp.thrust_u1 >= 0.0 &&
         sp.thrust_u1 <= 1.01 * u1_max;
}

AttitudeOutput AttitudeController::step(const AttitudeInput& in_raw, double dt_s) {
  AttitudeInput in = in_raw;
  // Setpoint guard: an invalid setpoint counts as missing; with no valid one
  // for failsafe.setpoint_timeout_ms (the position controller died, stalled or
  // went mad) fly level at a bounded descent rate on the measured state, and
  // idle the motors once down. A fresh valid setpoint resumes normal flight.
  const bool rejected = !setpoint_valid(in.setpoint);
  if (!rejected && (!has_valid_setpoint_ || in.setpoint.sim_time >= valid_setpoint_.sim_time)) {
    if (!has_valid_setpoint_ || in.setpoint.sim_time > valid_setpoint_.sim_time) setpoint_arrived_s_ = in.sim_time;
    valid_setpoint_ = in.setpoint;
    has_valid_setpoint_ = true;
  }
  const FailsafeParams& fs = params_.failsafe;
  const bool fresh = has_valid_setpoint_ && (in.sim_time - valid_setpoint_.sim_time) * 1e3 <= fs.setpoint_timeout_ms;
  if (fresh) {
    use_ = SetpointUse::kSetpoint;
    in.setpoint = valid_setpoint_;
  } else {
    if (use_ == SetpointUse::kSetpoint) guidance_.start(in.measured);
    const RigidState& m = in.measured;
    // Down (measured on the ground and still for 0.5 s: idling any earlier
    // drops it the last centimetres), or landed already: idle; else hold the
    // spot and descend, level.
    const bool on_ground = m.position.z() < 0.01 && std::abs(m.velocity.z()) < 0.05;
    if (!on_ground || use_ == SetpointUse::kSetpoint) ground_since_s_ = in.sim_time;
    if (use_ == SetpointUse::kLanded || (on_ground && in.sim_time - ground_since_s_ >= 0.5)) use_ = SetpointUse::kLanded;
    else use_ = SetpointUse::kLevel;
    const DescentSetpoint d = guidance_.step(m, false, dt_s);
    in.setpoint = AttitudeSetpointData{};
    in.setpoint.attitude = {d.phi_d, d.theta_d, d.psi_d};
    in.setpoint.thrust_u1 = use_ == SetpointUse::kLanded ? 0.0 : d.thrust_u1;
    in.setpoint.sim_time = in.sim_time;
  }
  // The setpoint arrives at the position rate: extrapolate it to now with its
  // own derivatives (no finite differences, ERRATA #8), over at most one
  // position period. An older setpoint is late (a stall, a link's delay), and
  // extrapolating its noisy acceleration further only amplifies the noise:
  // with up to 20 ms of it, a 5 ms one-way link delay turned figure8 into a
  // limit cycle (quadsim --link-delay-ms; docs/hosts-and-links.md#the-link-in-quadsim).
  const double max_age_s = params_.setpoint_period_s;
  const double age = std::clamp(in.sim_time - in.setpoint.sim_time, 0.0, max_age_s);
  in.setpoint.attitude += in.setpoint.rate * age + 0.5 * in.setpoint.acceleration * age * age;
  in.setpoint.rate += in.setpoint.acceleration * age;
  // No newer setpoint for 1.5 position periods (the position loop stalled or
  // its samples are lost; a constant link delay is not this): the setpoint is
  // held, and a held setpoint does not move. Chasing its last rate and
  // acceleration for 20-40 ms pulled the attitude off by tens of mrad per
  // stall, and stalls 60 ms apart made that a 0.2 rad oscillation.
  const bool held = use_ == SetpointUse::kSetpoint && in.sim_time - setpoint_arrived_s_ > 1.5 * max_age_s;
  if (held) {
    in.setpoint.rate.setZero();
    in.setpoint.acceleration.setZero();
  }

  // The hand-over offset decays from the tick after the swap on.
  const double tau = laws_.params().practical.bumpless_tau_s;
  bumpless_offset_ = tau > 0.0 ? Vector3(bumpless_offset_ * std::exp(-dt_s / tau)) : Vector3::Zero();
  // A swap at the start of the tick (Crazyflie, ros2_control), seeded so the
  // torque does not step.
  if (laws_.apply_pending() && started_) {
    const Vector3 fresh = laws_.active().step(in, dt_s);
    laws_.active().reset();
    bumpless_offset_ = last_torque_ - fresh;
  }
  Vector3 torque = laws_.active().step(in, dt_s) + bumpless_offset_;

  AttitudeOutput out;
  out.desired << in.setpoint.thrust_u1, torque;
  if (!out.desired.allFinite()) {  // a NaN never reaches the plant
    out.input_fault = true;
    out.desired = last_good_;
    laws_.active().reset();
  } else {
    last_good_ = out.desired;
    last_torque_ = torque;
  }
  started_ = true;
  out.mix = mixer_.mix(out.desired);
  out.setpoint_rejected = rejected;
  out.setpoint_held = held;
  out.setpoint_use = use_;
  return out;
}

}  // namespace quad::attitude
