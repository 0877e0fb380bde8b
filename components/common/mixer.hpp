// Plus-frame control allocation (docs/paper.md): the vehicle's, so both the
// attitude controller and the plant's failsafe mix through it. Under saturation
// roll/pitch keep priority over thrust, thrust over yaw, with one bound: to
// keep roll/pitch the collective may be raised above the request only up to
// raise_ceiling_g of the weight (docs/fault-tolerance.md#mixer); beyond it roll/pitch are
// scaled down instead. Without the bound a torque-saturated vehicle asking for
// little thrust got mid-range thrust (9.3 N against 7.3 N weight) and climbed
// away. Returns the rotor speeds and the wrench they actually achieve (what
// the observer must use).
#pragma once
#include "dynamics.hpp"
#include "params.hpp"

namespace quad::attitude {

struct MixerResult {
  Vector4 rotor_speed = Vector4::Zero();  // [rad/s]
  Wrench achieved = Wrench::Zero();       // U1 [N], U_phi, U_theta, U_psi [N m]
  bool saturated = false;
};

class Mixer {
 public:
  // raise_ceiling_g: collective ceiling for the roll/pitch priority, as a
  // fraction of the weight m g (limits.mixer_raise_ceiling_g).
  void configure(const VehicleParams& params, double raise_ceiling_g) {
    params_ = params;
    raise_ceiling_n_ = raise_ceiling_g * params.mass_kg * params.g;
  }
  MixerResult mix(const Wrench& desired) const;

 private:
  VehicleParams params_;
  double raise_ceiling_n_ = 0.0;  // [N]
};

}  // namespace quad::attitude
