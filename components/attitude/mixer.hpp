// Plus-frame control allocation (ARCHITECTURE.md section 8). Under saturation
// roll/pitch keep priority over thrust, thrust over yaw. Returns the rotor
// speeds and the wrench they actually achieve (what the observer must use).
#pragma once
#include "../common/dynamics.hpp"
#include "../common/params.hpp"

namespace quad::attitude {

struct MixerResult {
  Vector4 rotor_speed = Vector4::Zero();  // [rad/s]
  Wrench achieved = Wrench::Zero();       // U1 [N], U_phi, U_theta, U_psi [N m]
  bool saturated = false;
};

class Mixer {
 public:
  void configure(const VehicleParams& params) { params_ = params; }
  MixerResult mix(const Wrench& desired) const;

 private:
  VehicleParams params_;
};

}  // namespace quad::attitude
