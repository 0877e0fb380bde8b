#include "mixer.hpp"

#include <algorithm>
#include <cmath>


namespace quad::attitude {

MixerResult Mixer::mix(const Wrench& desired) const {
  const VehicleParams& v = params_;
  const double w2_min = v.rotor_min_rad_s * v.rotor_min_rad_s;
  const double w2_max = v.rotor_max_rad_s * v.rotor_max_rad_s;
  const double span = w2_max - w2_min;
  MixerResult out;
  // In squared-speed units: T = U1/b, R = U_phi/(l b), P = U_theta/(l b), Y = U_psi/d.
  double thrust = desired[0] / v.b_thrust;
  double roll = desired[1] / (v.arm_m * v.b_thrust);
  double pitch = desired[2] / (v.arm_m * v.b_thrust);
  double yaw = desired[3] / v.d_drag;
  if (!std::isfinite(thrust) || !std::isfinite(roll) || !std::isfinite(pitch) || !std::isfinite(yaw)) {
    thrust = roll = pitch = yaw = 0.0;  // never pass a NaN on; the caller checks `saturated`
    out.saturated = true;
  }
  // 1. roll/pitch first: each pair (2,4) and (1,3) must fit in the speed span.
  const double roll_c = std::clamp(roll, -span, span), pitch_c = std::clamp(pitch, -span, span);
  out.saturated |= roll_c != roll || pitch_c != pitch;
  // 2. the collective that keeping them would need (every motor >= w2_min) must
  // not exceed both the request and the raise ceiling: scale roll/pitch down.
  const double common_cap = std::max(thrust / 4.0, raise_ceiling_n_ / (4.0 * v.b_thrust));
  const double needed_below = std::max(std::abs(roll_c), std::abs(pitch_c)) / 2;  // max_i(-diff_i)
  double scale = 1.0;
  if (w2_min + needed_below > common_cap && needed_below > 0.0) {
    scale = std::clamp((common_cap - w2_min) / needed_below, 0.0, 1.0);
    out.saturated = true;
  }
  const double diff[4] = {-scale * pitch_c / 2, scale * roll_c / 2, scale * pitch_c / 2, -scale * roll_c / 2};
  // 3. thrust: the common part must keep every motor inside [w2_min, w2_max].
  double lo = -1e300, hi = 1e300;
  for (double d : diff) {
    lo = std::max(lo, w2_min - d);
    hi = std::min(hi, w2_max - d);
  }
  const double common = std::clamp(thrust / 4.0, lo, hi);
  out.saturated |= common != thrust / 4.0;
  // 4. yaw with what is left: motor i gets s_i * Y/4, s = (-, +, -, +).
  const double s[4] = {-1, 1, -1, 1};
  double ylo = -1e300, yhi = 1e300;
  for (int i = 0; i < 4; ++i) {
    const double base = common + diff[i];
    const double a = 4.0 * (w2_min - base) * s[i], b = 4.0 * (w2_max - base) * s[i];
    ylo = std::max(ylo, std::min(a, b));
    yhi = std::min(yhi, std::max(a, b));
  }
  const double yaw_c = std::clamp(yaw, ylo, yhi);
  out.saturated |= yaw_c != yaw;
  for (int i = 0; i < 4; ++i) {
    const double w2 = std::clamp(common + diff[i] + s[i] * yaw_c / 4.0, w2_min, w2_max);
    out.rotor_speed[i] = std::sqrt(w2);
  }
  out.achieved = wrench_from_rotor_speeds(v, out.rotor_speed);
  return out;
}

}  // namespace quad::attitude
