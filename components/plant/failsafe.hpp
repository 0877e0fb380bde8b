// The plant's actuator-command failsafe (documented in README.md):
//   normal   commands arrive;
//   hold     no command for cmd_timeout_ms: keep the last command's collective
//            thrust for hold_ms, on equal rotor speeds (its torques are one
//            noisy tick's: held for 200 ms they would tip the vehicle over);
//   descent  then a level-thrust controlled descent at descent_rate_m_s
//            (equal rotor speeds; thrust = m (g + 2 (v_target - v_z)) / cos(phi) cos(theta));
//   off      motors off once on the ground.
// A fresh command at any point returns to normal. Pure core: time is passed in.
#pragma once
#include <cmath>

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
  void configure(const FailsafeParams& p, const VehicleParams& v) { p_ = p; v_ = v; }
  // now_s: plant time; fresh: a new actuator command arrived this tick.
  // Returns the mode for this tick; `changed` tells whether it just changed.
  FailsafeMode update(double now_s, bool fresh, bool on_ground, bool* changed) {
    const FailsafeMode before = mode_;
    if (fresh) {
      last_cmd_s_ = now_s;
      armed_ = true;
      mode_ = FailsafeMode::kNormal;
    } else if (armed_) {
      const double silent_ms = (now_s - last_cmd_s_) * 1e3;
      if (silent_ms > p_.cmd_timeout_ms + p_.hold_ms) mode_ = on_ground ? FailsafeMode::kMotorsOff : FailsafeMode::kDescent;
      else if (silent_ms > p_.cmd_timeout_ms) mode_ = FailsafeMode::kHold;
    }
    if (mode_ != before && mode_ != FailsafeMode::kNormal && before == FailsafeMode::kNormal) ++entries_;
    if (changed) *changed = mode_ != before;
    return mode_;
  }
  // The rotor command for this tick's mode (from update(), with its
  // `changed`): false when the motors keep the one they have (hold, after its
  // first tick). `commanded` is the last actuator command's rotor speeds.
  bool rotor_command(FailsafeMode mode, bool changed, const Vector4& commanded, const Vector4& rotor_speed,
                     const RigidState& s, Vector4* out) const {
    switch (mode) {
      case FailsafeMode::kNormal: *out = commanded; return true;
      case FailsafeMode::kHold: if (!changed) return false; *out = hold_command(rotor_speed); return true;
      case FailsafeMode::kDescent: *out = descent_command(s); return true;
      case FailsafeMode::kMotorsOff: *out = Vector4::Zero(); return true;
    }
    return false;
  }
  // Rotor speeds for the hold mode: the same total thrust, no torques.
  static Vector4 hold_command(const Vector4& last_rotor_speeds) {
    return Vector4::Constant(std::sqrt(last_rotor_speeds.squaredNorm() / 4.0));
  }
  // Rotor speeds for the descent mode.
  Vector4 descent_command(const RigidState& s) const {
    const double tilt = std::max(0.5, std::cos(s.attitude[0]) * std::cos(s.attitude[1]));
    const double thrust = v_.mass_kg * (v_.g + 2.0 * (-p_.descent_rate_m_s - s.velocity.z())) / tilt;
    const double w = std::sqrt(std::max(0.0, thrust) / (4.0 * v_.b_thrust));
    return Vector4::Constant(std::min(w, v_.rotor_max_rad_s));
  }
  FailsafeMode mode() const { return mode_; }
  unsigned long entries() const { return entries_; }

 private:
  FailsafeParams p_;
  VehicleParams v_;
  FailsafeMode mode_ = FailsafeMode::kNormal;
  double last_cmd_s_ = 0.0;
  bool armed_ = false;  // only after the first command (before it the vehicle waits on the ground)
  unsigned long entries_ = 0;
};

}  // namespace quad::plant
