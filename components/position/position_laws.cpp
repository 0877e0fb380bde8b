#include "position_laws.hpp"

#include <cmath>


namespace quad::position {

// ---- sliding-mode laws, eq. (18) and (24) ---------------------------------

void SmcPositionLaw::configure(const LawParams& p, LawForm form, bool use_observer) {
  vehicle_ = p.vehicle;
  use_observer_ = use_observer;
  for (int i = 0; i < 3; ++i) {
    axes_[i].configure(p.smc, form, supertwisting_, p.practical, p.practical.eps_edot_position, p.practical.eps_sigma_position);
    velocity_filter_[i].configure(form == LawForm::kPractical ? p.practical.vel_lpf_hz : 0.0);
  }
  reset();
}

void SmcPositionLaw::reset() {
  for (auto& a : axes_) a.reset();
  for (auto& f : velocity_filter_) f.clear();
}

Vector3 SmcPositionLaw::step(const PositionInput& in, double dt_s) {
  Vector3 out;
  for (int i = 0; i < 3; ++i) {
    const double vel = velocity_filter_[i].step(in.measured.velocity[i], dt_s);
    const double e = in.measured.position[i] - in.reference.position[i];  // eq. (7)
    const double e_dot = vel - in.reference.velocity[i];
    const double dist = use_observer_ ? in.disturbance_hat[i] : 0.0;
    const double k = i == 0 ? vehicle_.k_trans[0] : i == 1 ? vehicle_.k_trans[1] : vehicle_.k_trans[2];
    // -a_h chi = +K/m * velocity; the z row adds g (ERRATA #7: U_z includes g).
    out[i] = in.reference.acceleration[i] + k / vehicle_.mass_kg * vel - dist + axes_[i].step(e, e_dot, dt_s) +
             (i == 2 ? vehicle_.g : 0.0);
  }
  return out;
}

// ---- PID cascade (P position -> PID velocity) -------------------------------

void PidPositionLaw::configure(const LawParams& p, LawForm, bool) {
  g_ = p.pid;
  gravity_ = p.vehicle.g;
  for (int i = 0; i < 3; ++i) {
    velocity_filter_[i].configure(p.practical.vel_lpf_hz);
    derivative_filter_[i].configure(10.0);
  }
  reset();
}

void PidPositionLaw::reset() {
  integral_.setZero();
  has_prev_ = false;
  for (auto& f : velocity_filter_) f.clear();
  for (auto& f : derivative_filter_) f.clear();
}

Vector3 PidPositionLaw::step(const PositionInput& in, double dt_s) {
  Vector3 out;
  for (int i = 0; i < 3; ++i) {
    const double vel = velocity_filter_[i].step(in.measured.velocity[i], dt_s);
    const double vel_sp = g_.pos_p[i] * (in.reference.position[i] - in.measured.position[i]) + in.reference.velocity[i];
    const double error = vel_sp - vel;
    integral_[i] = clamp_abs(integral_[i] + g_.vel_i[i] * error * dt_s, g_.integrator_limit);
    const double deriv = has_prev_ && dt_s > 0 ? (error - prev_error_[i]) / dt_s : 0.0;
    prev_error_[i] = error;
    out[i] = g_.vel_p[i] * error + integral_[i] + g_.vel_d[i] * derivative_filter_[i].step(deriv, dt_s) +
             in.reference.acceleration[i] + (i == 2 ? gravity_ : 0.0);
  }
  has_prev_ = true;
  return out;
}

const LawTable<PositionLaw>& position_law_table() {
  static const LawTable<PositionLaw> table{{
      {"stntsmc", "supertwisting NTSMC, eq. (24)",
       []() -> std::unique_ptr<PositionLaw> { return std::make_unique<SmcPositionLaw>(true); }},
      {"ntsmc", "nonsingular terminal SMC, eq. (18)",
       []() -> std::unique_ptr<PositionLaw> { return std::make_unique<SmcPositionLaw>(false); }},
      {"pid", "PID on position with velocity damping",
       []() -> std::unique_ptr<PositionLaw> { return std::make_unique<PidPositionLaw>(); }},
  }};
  return table;
}

std::unique_ptr<PositionLaw> make_position_law(const std::string& name) {
  for (const auto& e : position_law_table())
    if (name == e.name) return e.make();
  return nullptr;
}

// ---- controller ---------------------------------------------------------------

LawParams PositionController::law_params_of(const Profile& p) { return {p.vehicle, p.gains.position, p.gains.pid, p.gains.practical}; }

PositionControllerParams PositionController::params_of(const Profile& p) {
  return {{law_params_of(p), p.controller.position, law_form(p.controller.form), p.controller.observer}, p.limits, p.recovery};
}

void PositionController::configure(const PositionControllerParams& params) {
  params_ = params;
  laws_.configure(params.laws);
  governor_.configure(params.recovery);
  const auto& l = params.limits;
  for (auto& f : filter_) f.configure(l.cmd_filter_wn, l.cmd_filter_zeta, l.cmd_filter_rate_max, l.cmd_filter_acc_max);
  reset(RigidState{});
}

bool PositionController::request(const std::string& law, const std::string& form, std::string* reason) {
  return laws_.request(law, form, reason);
}

ReferenceData ReferenceGovernor::step(const ReferenceData& reference, const RigidState& measured, double dt_s) {
  leashed_ = false;
  if (params_.error_m <= 0.0) return reference;
  const double error = (reference.position - measured.position).norm();
  if (!governing_) {
    if (error < 0.5 * params_.error_m) tracking_ = true;
    if (!tracking_ || error <= params_.error_m) return reference;
    governing_ = true;  // start from where the vehicle is, moving as it moves
    ++recoveries_;
    position_ = measured.position;
    velocity_ = measured.velocity;
  }
  // Close on the reference: its own velocity plus an approach speed that
  // tapers near it (no velocity step at the hand-back).
  const Vector3 gap = reference.position - position_;
  const double distance = gap.norm();
  const double closing = std::min(params_.closing_speed_m_s, params_.closing_gain_1_s * distance);
  const Vector3 wanted = reference.velocity + (distance > 1e-9 ? Vector3(gap / distance * closing) : Vector3::Zero());
  Vector3 accel = (wanted - velocity_) / std::max(dt_s, 1e-6);
  if (accel.norm() > params_.accel_m_s2) accel *= params_.accel_m_s2 / accel.norm();
  velocity_ += accel * dt_s;
  position_ += velocity_ * dt_s;
  // The leash: while the vehicle does not follow (the plant's failsafe, a
  // stalled controller) the point waits for it instead of running ahead.
  const Vector3 lead = position_ - measured.position;
  if (lead.norm() > params_.leash_m) {
    position_ = measured.position + lead * (params_.leash_m / lead.norm());
    velocity_ = measured.velocity;
    accel.setZero();
    leashed_ = true;
  }
  if ((reference.position - position_).norm() < 0.05 && (reference.velocity - velocity_).norm() < 0.1) {
    governing_ = false;  // caught up: the reference itself from here on
    return reference;
  }
  ReferenceData governed = reference;
  governed.position = position_;
  governed.velocity = velocity_;
  governed.acceleration = accel;
  return governed;
}

void PositionController::reset(const RigidState& now) {
  governor_.reset();
  laws_.reset_all();
  filter_[0].reset(now.attitude[0]);
  filter_[1].reset(now.attitude[1]);
  bumpless_offset_.setZero();
  started_ = false;
  last_step_sim_time_ = -1.0;
}

PositionOutput PositionController::step(const PositionInput& in_raw, double dt_s) {
  // A measurement no newer than the one last stepped on (the link cut, the
  // sensors silent) holds the output: stepping the same error again wound the
  // supertwisting integral up (a 1 s cut of the netns link: 27 deg of tilt at
  // the restore). The setpoint then ages, and the attitude controller's
  // setpoint timeout takes over (docs/hosts-and-links.md#two-hosts-in-network-namespaces).
  if (started_ && in_raw.sim_time <= last_step_sim_time_) {
    PositionOutput held = last_good_;
    held.measurement_stale = true;
    return held;
  }
  last_step_sim_time_ = in_raw.sim_time;
  // The reference arrives at the trajectory rate: extrapolate it to now with
  // its own derivatives, or the held sample makes the error a sawtooth.
  PositionInput in = in_raw;
  const double age = std::clamp(in.sim_time - in.reference.sim_time, 0.0, 0.05);
  in.reference.position += in.reference.velocity * age + 0.5 * in.reference.acceleration * age * age;
  in.reference.velocity += in.reference.acceleration * age;
  in.reference.yaw += in.reference.yaw_rate * age;
  in.reference = governor_.step(in.reference, in.measured, dt_s);
  // While the vehicle does not follow (an outage) the law integrates nothing:
  // what it would wind up must not come out as the first command after it.
  if (governor_.leashed()) laws_.active().reset();
  const double tau = laws_.params().practical.bumpless_tau_s;
  bumpless_offset_ = tau > 0.0 ? Vector3(bumpless_offset_ * std::exp(-dt_s / tau)) : Vector3::Zero();
  if (laws_.apply_pending() && started_) {  // a swap, seeded so nu does not step
    const Vector3 fresh = laws_.active().step(in, dt_s);
    laws_.active().reset();
    bumpless_offset_ = last_virtual_ - fresh;
  }
  const Vector3 nu = laws_.active().step(in, dt_s) + bumpless_offset_;

  PositionOutput out;
  if (!nu.allFinite() || !in.measured.attitude.allFinite()) {  // never pass a NaN on
    out = last_good_;
    out.input_fault = true;
    laws_.active().reset();
    return out;
  }
  last_virtual_ = nu;
  started_ = true;
  const VehicleParams& v = laws_.params().vehicle;
  // ERRATA #7: U_z is the z bracket, floored so eq. (5) stays defined.
  const double uz = std::max(nu[2], params_.limits.uz_floor_g * v.g);
  const double psi_d = in.reference.yaw;
  const double cpsi = std::cos(psi_d), spsi = std::sin(psi_d);
  const double tilt_max = params_.limits.tilt_max_deg * kDegToRad;
  // eq. (5)
  const double theta_d = clamp_abs(std::atan((nu[0] * cpsi + nu[1] * spsi) / uz), tilt_max);
  const double phi_d = clamp_abs(std::atan(std::cos(theta_d) * (nu[0] * spsi - nu[1] * cpsi) / uz), tilt_max);
  filter_[0].step(phi_d, dt_s);
  filter_[1].step(theta_d, dt_s);
  out.attitude = {filter_[0].value(), filter_[1].value(), psi_d};
  out.rate = {filter_[0].rate(), filter_[1].rate(), in.reference.yaw_rate};
  out.acceleration = {filter_[0].acceleration(), filter_[1].acceleration(), in.reference.yaw_acceleration};
  // eq. (24): U1 = m U_z / (cos(phi) cos(theta)) with the measured angles.
  const double tilt_cos = std::max(0.2, std::cos(in.measured.attitude[0]) * std::cos(in.measured.attitude[1]));
  const double u1_max = 4.0 * v.b_thrust * v.rotor_max_rad_s * v.rotor_max_rad_s;
  out.thrust_u1 = std::clamp(v.mass_kg * uz / tilt_cos, 0.0, u1_max);
  out.virtual_accel = {nu[0], nu[1], uz};
  last_good_ = out;
  return out;
}

}  // namespace quad::position
