// Safe-descent guidance, the one place both degradations fly from (docs/fault-tolerance.md#failsafe): the plant's command-loss failsafe (on the vehicle's own state)
// and the attitude controller on a stale setpoint (on its measured state).
// Holds the horizontal position latched at start() (PD, critically damped at
// failsafe.position_wn_rad_s, tilt limited to failsafe.tilt_max_deg), and a
// vertical speed: 0 plus a P term on the latched altitude (hold), or a bounded
// descent (descent_rate_m_s, land_rate_m_s below land_height_m), with a PI on
// vertical speed for steady disturbances. Output: the level attitude and the
// thrust that do it, eq. (5) inverted as the position controller inverts it.
// Pure core: explicit dt, no allocation.
#pragma once
#include <algorithm>
#include <cmath>

#include "dynamics.hpp"
#include "params.hpp"

namespace quad {

struct DescentSetpoint {
  double phi_d = 0.0, theta_d = 0.0, psi_d = 0.0;  // [rad]
  double thrust_u1 = 0.0;                          // [N]
};

class DescentGuidance {
 public:
  void configure(const FailsafeParams& p, const VehicleParams& v) { p_ = p; v_ = v; }
  // Latch where the fault happened: this is the spot it holds and lands on.
  void start(const RigidState& s) {
    hold_position_ = s.position;
    hold_yaw_ = s.attitude[2];
    vz_integral_ = 0.0;
  }
  // hold_altitude: keep the latched altitude; else descend at descent_speed().
  DescentSetpoint step(const RigidState& s, bool hold_altitude, double dt_s) {
    const double wn = p_.position_wn_rad_s;
    const Vector3 e = hold_position_ - s.position;
    const double ax = wn * wn * e.x() - 2.0 * wn * s.velocity.x();
    const double ay = wn * wn * e.y() - 2.0 * wn * s.velocity.y();
    const double vz_cmd = hold_altitude ? 0.5 * p_.vertical_gain_1_s * e.z() : -descent_speed(s.position.z());
    const double kv = p_.vertical_gain_1_s, vz_err = vz_cmd - s.velocity.z();
    vz_integral_ = std::clamp(vz_integral_ + vz_err * dt_s, -2.0 / kv, 2.0 / kv);  // at most 0.5 g
    const double uz = std::max(v_.g + kv * vz_err + 0.25 * kv * kv * vz_integral_, 0.3 * v_.g);
    const double tilt_max = p_.tilt_max_deg * kDeg;
    const double cpsi = std::cos(hold_yaw_), spsi = std::sin(hold_yaw_);
    DescentSetpoint out;
    out.theta_d = std::clamp(std::atan((ax * cpsi + ay * spsi) / uz), -tilt_max, tilt_max);
    out.phi_d = std::clamp(std::atan(std::cos(out.theta_d) * (ax * spsi - ay * cpsi) / uz), -tilt_max, tilt_max);
    out.psi_d = hold_yaw_;
    const double tilt_cos = std::max(0.5, std::cos(s.attitude[0]) * std::cos(s.attitude[1]));
    out.thrust_u1 = v_.mass_kg * uz / tilt_cos;
    return out;
  }
  // Bounded descent speed [m/s] at height z [m] (ground at z = 0).
  double descent_speed(double z_m) const { return z_m > p_.land_height_m ? p_.descent_rate_m_s : p_.land_rate_m_s; }
  const Vector3& hold_position() const { return hold_position_; }

 private:
  static constexpr double kDeg = 3.14159265358979323846 / 180.0;
  FailsafeParams p_;
  VehicleParams v_;
  Vector3 hold_position_ = Vector3::Zero();
  double hold_yaw_ = 0.0;
  double vz_integral_ = 0.0;  // [m]: integral of the vertical speed error
};

}  // namespace quad
