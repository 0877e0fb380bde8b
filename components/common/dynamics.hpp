// The paper's model, eq. (1) in the state-space form of eq. (3), with ERRATA
// #1-#4 (drag acts on the rate, opposes motion; y row from eq. (1)).
// One place owns these terms: the plant integrates them with the true drag
// and disturbance, the observer and the laws use them with Table 1's K.
#pragma once
#include <Eigen/Core>
#include <cmath>

#include "params.hpp"

namespace quad {

using Vector3 = Eigen::Vector3d;
using Vector4 = Eigen::Vector4d;
using Vector6 = Eigen::Matrix<double, 6, 1>;  // [x, y, z, phi, theta, psi]

// Rigid-body state: chi of eq. (2), grouped.
struct RigidState {
  Vector3 position = Vector3::Zero();     // [m]
  Vector3 velocity = Vector3::Zero();     // [m/s]
  Vector3 attitude = Vector3::Zero();     // phi, theta, psi [rad]
  Vector3 euler_rates = Vector3::Zero();  // [rad/s]
};

// Trajectory reference (the `reference` topic).
struct ReferenceData {
  Vector3 position = Vector3::Zero();      // [m]
  Vector3 velocity = Vector3::Zero();      // [m/s]
  Vector3 acceleration = Vector3::Zero();  // [m/s^2]
  double yaw = 0.0, yaw_rate = 0.0, yaw_acceleration = 0.0;  // [rad], [rad/s], [rad/s^2]
  double sim_time = 0.0;  // time the sample refers to [s]
};

// Wrench: U1 [N], U_phi, U_theta, U_psi [N m].
using Wrench = Vector4;

// Drag coefficients [Kx, Ky, Kz, KPhi, KTheta, KPsi].
inline Vector6 nominal_drag(const VehicleParams& v) {
  Vector6 k;
  k << v.k_trans[0], v.k_trans[1], v.k_trans[2], v.k_rot[0], v.k_rot[1], v.k_rot[2];
  return k;
}

// A_h(chi) of eq. (2)/(3): everything except the input and Delta.
// sigma_bar = w1 - w2 + w3 - w4 [rad/s] (gyroscopic term).
inline Vector6 drift_terms(const VehicleParams& v, const Vector6& drag, const Vector3& vel,
                           const Vector3& rates, double sigma_bar) {
  const double p = rates[0], q = rates[1], r = rates[2];
  // Reciprocals once: four divisions instead of eleven (on the plant's hot path).
  const double im = 1.0 / v.mass_kg, ijx = 1.0 / v.jx, ijy = 1.0 / v.jy, ijz = 1.0 / v.jz;
  Vector6 a;
  a[0] = -drag[0] * im * vel[0];
  a[1] = -drag[1] * im * vel[1];
  a[2] = -v.g - drag[2] * im * vel[2];
  a[3] = (q * r * (v.jy - v.jz) - v.jr * q * sigma_bar - drag[3] * p * std::abs(p)) * ijx;
  a[4] = (p * r * (v.jz - v.jx) + v.jr * p * sigma_bar - drag[4] * q * std::abs(q)) * ijy;
  a[5] = (p * q * (v.jx - v.jy) - drag[5] * r * std::abs(r)) * ijz;
  return a;
}

// Sines and cosines of phi, theta, psi: computed once where several terms
// of one attitude need them (the same libm calls, so the same bits).
struct EulerTrig {
  double sphi, cphi, sth, cth, spsi, cpsi;
  explicit EulerTrig(const Vector3& att)
      : sphi(std::sin(att[0])), cphi(std::cos(att[0])), sth(std::sin(att[1])), cth(std::cos(att[1])),
        spsi(std::sin(att[2])), cpsi(std::cos(att[2])) {}
  // The trig of att + delta from this one's (att's), by the angle-sum
  // identities: for the RK4 stages, whose attitudes differ from the step's by
  // a fraction of a degree. Agrees with EulerTrig(att + delta) to a few ulp.
  EulerTrig shifted(const Vector3& delta) const {
    EulerTrig t = *this;
    rotate(delta[0], &t.sphi, &t.cphi);
    rotate(delta[1], &t.sth, &t.cth);
    rotate(delta[2], &t.spsi, &t.cpsi);
    return t;
  }

 private:
  // (s, c) of a becomes that of a + d. For |d| <= 0.01 rad the series of sin d
  // and cos d to d^7 and d^8 leave under 1e-21; a larger d (a tumbling
  // vehicle) takes libm's.
  static void rotate(double d, double* s, double* c) {
    double sd, cd;
    if (std::abs(d) <= 0.01) {
      const double d2 = d * d;
      sd = d * (1.0 - d2 * (1.0 / 6) * (1.0 - d2 * (1.0 / 20) * (1.0 - d2 * (1.0 / 42))));
      cd = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12) * (1.0 - d2 * (1.0 / 30) * (1.0 - d2 * (1.0 / 56))));
    } else {
      sd = std::sin(d);
      cd = std::cos(d);
    }
    const double s0 = *s, c0 = *c;
    *s = s0 * cd + c0 * sd;
    *c = c0 * cd - s0 * sd;
  }
};

// B_h(chi) U_h of eq. (3): accelerations produced by the wrench.
inline Vector6 input_accelerations(const VehicleParams& v, const EulerTrig& a, const Wrench& u) {
  const double thrust_acc = u[0] / v.mass_kg;
  Vector6 b;
  b[0] = thrust_acc * (a.cphi * a.sth * a.cpsi + a.sphi * a.spsi);
  b[1] = thrust_acc * (a.cphi * a.sth * a.spsi - a.sphi * a.cpsi);  // ERRATA #3
  b[2] = thrust_acc * (a.cphi * a.cth);
  b[3] = u[1] / v.jx;
  b[4] = u[2] / v.jy;
  b[5] = u[3] / v.jz;
  return b;
}

inline Vector6 input_accelerations(const VehicleParams& v, const Vector3& att, const Wrench& u) {
  return input_accelerations(v, EulerTrig(att), u);
}

// Plus-frame wrench from rotor speeds w1..w4 [rad/s] (docs/paper.md):
// U1 = b sum w^2, U_phi = l b (w2^2 - w4^2), U_theta = l b (w3^2 - w1^2),
// U_psi = d (-w1^2 + w2^2 - w3^2 + w4^2); rotors 1 and 3 spin about +z.
inline Wrench wrench_from_rotor_speeds(const VehicleParams& v, const Vector4& w) {
  const Vector4 w2 = w.cwiseProduct(w);
  return {v.b_thrust * w2.sum(), v.arm_m * v.b_thrust * (w2[1] - w2[3]),
          v.arm_m * v.b_thrust * (w2[2] - w2[0]), v.d_drag * (-w2[0] + w2[1] - w2[2] + w2[3])};
}

inline double sigma_bar_of(const Vector4& w) { return w[0] - w[1] + w[2] - w[3]; }

// Body rates p, q, r from Euler angles and their derivatives (ZYX).
inline Vector3 body_rates_from_euler(const EulerTrig& a, const Vector3& euler_rates) {
  return {euler_rates[0] - a.sth * euler_rates[2],
          a.cphi * euler_rates[1] + a.sphi * a.cth * euler_rates[2],
          -a.sphi * euler_rates[1] + a.cphi * a.cth * euler_rates[2]};
}

inline Vector3 body_rates_from_euler(const Vector3& att, const Vector3& euler_rates) {
  return body_rates_from_euler(EulerTrig(att), euler_rates);
}

inline Vector3 euler_rates_from_body(const Vector3& att, const Vector3& body) {
  const double sphi = std::sin(att[0]), cphi = std::cos(att[0]);
  const double cth = std::cos(att[1]), tth = std::tan(att[1]);
  return {body[0] + sphi * tth * body[1] + cphi * tth * body[2], cphi * body[1] - sphi * body[2],
          (sphi * body[1] + cphi * body[2]) / cth};
}

// World-from-body rotation (ZYX Euler).
inline Eigen::Matrix3d rotation_world_from_body(const EulerTrig& a) {
  Eigen::Matrix3d r;
  r << a.cpsi * a.cth, a.cpsi * a.sth * a.sphi - a.spsi * a.cphi, a.cpsi * a.sth * a.cphi + a.spsi * a.sphi,
      a.spsi * a.cth, a.spsi * a.sth * a.sphi + a.cpsi * a.cphi, a.spsi * a.sth * a.cphi - a.cpsi * a.sphi,
      -a.sth, a.cth * a.sphi, a.cth * a.cphi;
  return r;
}

inline Eigen::Matrix3d rotation_world_from_body(const Vector3& att) { return rotation_world_from_body(EulerTrig(att)); }

inline double wrap_pi(double a) {
  a = std::fmod(a + M_PI, 2.0 * M_PI);
  if (a < 0) a += 2.0 * M_PI;
  return a - M_PI;
}

}  // namespace quad
