// The vehicle's command-loss failsafe (docs/fault-tolerance.md#failsafe), what a flight
// controller does on losing its commander: it flies the vehicle itself, on the
// vehicle's own state, never on the last (noisy, possibly bad) command.
//   normal     valid commands arrive; a silence beyond bridge_after_ms (a
//              stalled or late commander) is bridged: the last command's
//              collective, the rates damped on the vehicle's own state;
//   hold       no valid command for cmd_timeout_ms: level the airframe
//              (attitude + rate damping to zero tilt), hold the altitude and
//              the horizontal position where the fault happened, for hold_ms;
//   descent    then descend at descent_rate_m_s (land_rate_m_s below
//              land_height_m), still level and over the same spot;
//   motors_off once on the ground.
// A fresh valid command at any point returns to normal. Pure core: time and
// state are passed in; no allocation.
#pragma once
#include <algorithm>
#include <cmath>

#include "../common/mixer.hpp"
#include "../common/descent_guidance.hpp"
#include "../common/dynamics.hpp"
#include "../common/params.hpp"

namespace quad::plant {

enum class FailsafeMode : unsigned char { kNormal = 0, kHold = 1, kDescent = 2, kMotorsOff = 3 };

inline const char* to_string(FailsafeMode m) {
  switch (m) {
    case FailsafeMode::kNormal: return "normal";
    case FailsafeMode::kHold: return "hold";
    case FailsafeMode::kDescent: return "descent";
    case FailsafeMode::kMotorsOff: return "motors_off";
  }
  return "?";
}

class Failsafe {
 public:
  void configure(const FailsafeParams& p, const VehicleParams& v, double mixer_raise_ceiling_g) {
    p_ = p;
    v_ = v;
    mixer_.configure(v, mixer_raise_ceiling_g);
    guidance_.configure(p, v);
  }
  // now_s: plant time; fresh: a new valid actuator command arrived this tick;
  // s: the vehicle's state (the fault's position is latched on entry).
  // Returns the mode for this tick; `changed` tells whether it just changed.
  FailsafeMode update(double now_s, bool fresh, bool on_ground, const RigidState& s, bool* changed) {
    const FailsafeMode before = mode_;
    if (fresh) {
      last_cmd_s_ = now_s;
      armed_ = true;
      mode_ = FailsafeMode::kNormal;
    } else if (armed_) {
      const double silent_ms = (now_s - last_cmd_s_) * 1e3;
      if (mode_ == FailsafeMode::kMotorsOff) {
        // stays off until a command
      } else if (silent_ms > p_.cmd_timeout_ms + p_.hold_ms) {
        // Motors off only once it has come down (on_ground is also true at rest before a take-off).
        mode_ = on_ground && mode_ == FailsafeMode::kDescent ? FailsafeMode::kMotorsOff : FailsafeMode::kDescent;
      } else if (silent_ms > p_.cmd_timeout_ms) {
        mode_ = FailsafeMode::kHold;
      }
    }
    const bool was_bridging = bridging_;
    bridging_ = !fresh && armed_ && mode_ == FailsafeMode::kNormal && p_.bridge_after_ms > 0.0 &&
                (now_s - last_cmd_s_) * 1e3 > p_.bridge_after_ms;
    if (bridging_ && !was_bridging) ++bridges_;
    if (before == FailsafeMode::kNormal && mode_ != FailsafeMode::kNormal) {
      ++entries_;
      guidance_.start(s);
    }
    if (changed) *changed = mode_ != before;
    return mode_;
  }
  // The rotor speeds [rad/s] for this tick's mode, held for dt_s; `commanded`
  // is the last valid actuator command's.
  Vector4 rotor_command(FailsafeMode mode, const Vector4& commanded, const RigidState& s, double dt_s) {
    switch (mode) {
      case FailsafeMode::kNormal: return bridging_ ? bridge(commanded, s) : commanded;
      case FailsafeMode::kHold: return fly(s, true, dt_s);
      case FailsafeMode::kDescent: return fly(s, false, dt_s);
      case FailsafeMode::kMotorsOff: return Vector4::Zero();
    }
    return Vector4::Zero();
  }
  double descent_speed(double z_m) const { return guidance_.descent_speed(z_m); }

  FailsafeMode mode() const { return mode_; }
  unsigned long entries() const { return entries_; }
  bool bridging() const { return bridging_; }
  unsigned long bridges() const { return bridges_; }  // silences bridged (one that went on to the failsafe too)
  const Vector3& hold_position() const { return guidance_.hold_position(); }

 private:
  // The guidance's level attitude and thrust, flown by an attitude PD (zeta
  // 0.8) on the vehicle's own state; the wrench mixed as the attitude
  // controller mixes it.
  Vector4 fly(const RigidState& s, bool hold_altitude, double dt_s) {
    const DescentSetpoint sp = guidance_.step(s, hold_altitude, dt_s);
    const double awn = p_.attitude_wn_rad_s;
    const Vector3 att_err(sp.phi_d - s.attitude[0], sp.theta_d - s.attitude[1], wrap_angle(sp.psi_d - s.attitude[2]));
    // Upside down or far over, thrust only makes it worse: right it first.
    const bool far_over = std::cos(s.attitude[0]) * std::cos(s.attitude[1]) < 0.5;
    return mix(far_over ? 0.3 * v_.mass_kg * v_.g : sp.thrust_u1, awn * awn * att_err - damping_1_s() * s.euler_rates);
  }
  // The PD's rate damping [1/s] (zeta 0.8), the hold's and the bridge's.
  double damping_1_s() const { return 2.0 * 0.8 * p_.attitude_wn_rad_s; }
  // Collective u1 [N] and angular accelerations [rad/s^2] as rotor speeds.
  Vector4 mix(double u1, const Vector3& angular_accel) const {
    Wrench u;
    u[0] = u1;
    u[1] = v_.jx * angular_accel[0];
    u[2] = v_.jy * angular_accel[1];
    u[3] = 0.5 * v_.jz * angular_accel[2];  // yaw has the least authority: damp it gently
    return mixer_.mix(u).rotor_speed;
  }
  // The bridge over a short silence: the commander's collective (its altitude
  // intent), and rate damping where its torque was; the attitude barely moves
  // in a few ms, so the commander finds the vehicle where it left it. A held
  // torque was one sample of a sliding-mode law near its limits: held 20-40 ms
  // again and again (a VM's stalls), it drove the vehicle into a 0.1-0.2 rad
  // oscillation (docs/fault-tolerance.md#failsafe, and the reproduction in "Not done yet").
  Vector4 bridge(const Vector4& commanded, const RigidState& s) const {
    return mix(wrench_from_rotor_speeds(v_, commanded)[0], -damping_1_s() * s.euler_rates);
  }
  static double wrap_angle(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

  FailsafeParams p_;
  VehicleParams v_;
  attitude::Mixer mixer_;
  FailsafeMode mode_ = FailsafeMode::kNormal;
  double last_cmd_s_ = 0.0;
  bool armed_ = false;  // only after the first command (before it the vehicle waits on the ground)
  unsigned long entries_ = 0;
  bool bridging_ = false;
  unsigned long bridges_ = 0;
  DescentGuidance guidance_;
};

}  // namespace quad::plant
