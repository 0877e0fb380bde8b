// The vehicle's command-loss failsafe (README.md "Failsafe"), what a flight
// controller does on losing its commander: it flies the vehicle itself, on the
// vehicle's own state, never on the last (noisy, possibly bad) command.
//   normal     valid commands arrive;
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

#include "../attitude/mixer.hpp"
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
  void configure(const FailsafeParams& p, const VehicleParams& v) {
    p_ = p;
    v_ = v;
    mixer_.configure(v);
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
    if (before == FailsafeMode::kNormal && mode_ != FailsafeMode::kNormal) {
      ++entries_;
      hold_position_ = s.position;
      hold_yaw_ = s.attitude[2];
      vz_integral_ = 0.0;
    }
    if (changed) *changed = mode_ != before;
    return mode_;
  }
  // The rotor speeds [rad/s] for this tick's mode, held for dt_s; `commanded`
  // is the last valid actuator command's.
  Vector4 rotor_command(FailsafeMode mode, const Vector4& commanded, const RigidState& s, double dt_s) {
    switch (mode) {
      case FailsafeMode::kNormal: return commanded;
      case FailsafeMode::kHold: return fly(s, 0.0, true, dt_s);
      case FailsafeMode::kDescent: return fly(s, -descent_speed(s.position.z()), false, dt_s);
      case FailsafeMode::kMotorsOff: return Vector4::Zero();
    }
    return Vector4::Zero();
  }
  // Bounded descent speed [m/s] at height z [m] (ground at z = 0).
  double descent_speed(double z_m) const { return z_m > p_.land_height_m ? p_.descent_rate_m_s : p_.land_rate_m_s; }

  FailsafeMode mode() const { return mode_; }
  unsigned long entries() const { return entries_; }
  const Vector3& hold_position() const { return hold_position_; }

 private:
  // Level flight over hold_position_: horizontal PD on position (critically
  // damped at position_wn), tilt limited; vertical velocity loop to vz_target
  // (altitude hold adds a P term on z) with an integral for steady
  // disturbances (critically damped PI); attitude PD (zeta 0.8) to the tilt,
  // yaw held; the wrench mixed as the attitude controller mixes it.
  Vector4 fly(const RigidState& s, double vz_target, bool hold_altitude, double dt_s) {
    const double wn = p_.position_wn_rad_s;
    const Vector3 e = hold_position_ - s.position;
    const double ax = wn * wn * e.x() - 2.0 * wn * s.velocity.x();
    const double ay = wn * wn * e.y() - 2.0 * wn * s.velocity.y();
    double vz_cmd = vz_target;
    if (hold_altitude) vz_cmd += 0.5 * p_.vertical_gain_1_s * e.z();
    const double kv = p_.vertical_gain_1_s, vz_err = vz_cmd - s.velocity.z();
    vz_integral_ = std::clamp(vz_integral_ + vz_err * dt_s, -2.0 / kv, 2.0 / kv);  // at most 0.5 g
    const double az = v_.g + kv * vz_err + 0.25 * kv * kv * vz_integral_;
    const double uz = std::max(az, 0.3 * v_.g);
    const double tilt_max = p_.tilt_max_deg * 3.14159265358979323846 / 180.0;
    const double psi = s.attitude[2], cpsi = std::cos(psi), spsi = std::sin(psi);
    // eq. (5) of the paper, as the position controller inverts it
    const double theta_d = std::clamp(std::atan((ax * cpsi + ay * spsi) / uz), -tilt_max, tilt_max);
    const double phi_d =
        std::clamp(std::atan(std::cos(theta_d) * (ax * spsi - ay * cpsi) / uz), -tilt_max, tilt_max);
    const double awn = p_.attitude_wn_rad_s, kzeta = 2.0 * 0.8 * awn;
    const Vector3 att_err(phi_d - s.attitude[0], theta_d - s.attitude[1], wrap_angle(hold_yaw_ - s.attitude[2]));
    const Vector3 acc = awn * awn * att_err - kzeta * s.euler_rates;
    const double tilt_cos = std::max(0.5, std::cos(s.attitude[0]) * std::cos(s.attitude[1]));
    Wrench u;
    // Upside down or far over, thrust only makes it worse: right it first.
    const bool far_over = std::cos(s.attitude[0]) * std::cos(s.attitude[1]) < 0.5;
    u[0] = far_over ? 0.3 * v_.mass_kg * v_.g : v_.mass_kg * uz / tilt_cos;
    u[1] = v_.jx * acc[0];
    u[2] = v_.jy * acc[1];
    u[3] = 0.5 * v_.jz * acc[2];  // yaw has the least authority: damp it gently
    return mixer_.mix(u).rotor_speed;
  }
  static double wrap_angle(double a) { return std::remainder(a, 2.0 * 3.14159265358979323846); }

  FailsafeParams p_;
  VehicleParams v_;
  attitude::Mixer mixer_;
  FailsafeMode mode_ = FailsafeMode::kNormal;
  double last_cmd_s_ = 0.0;
  bool armed_ = false;  // only after the first command (before it the vehicle waits on the ground)
  unsigned long entries_ = 0;
  Vector3 hold_position_ = Vector3::Zero();
  double hold_yaw_ = 0.0;
  double vz_integral_ = 0.0;  // [m]: integral of the vertical velocity error
};

}  // namespace quad::plant
