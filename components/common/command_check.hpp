// The one check of an actuator command's rotor speeds, for every component
// that takes one in (the plant applies it, the observer uses it): a
// non-finite or out-of-range command is rejected and counts as missing.
#pragma once
#include "dynamics.hpp"
#include "params.hpp"

namespace quad {

// Why a command was rejected (none: accepted).
enum class CommandFault : unsigned char { kNone = 0, kNonFinite = 1, kOutOfRange = 2 };

inline const char* to_string(CommandFault f) {
  switch (f) {
    case CommandFault::kNone: return "none";
    case CommandFault::kNonFinite: return "non-finite";
    case CommandFault::kOutOfRange: return "out of range";
  }
  return "?";
}

// Finite and inside [rotor_min, rotor_max] with a 1 % margin for rounding.
inline CommandFault check_rotor_speeds(const VehicleParams& v, const Vector4& w_rad_s) {
  if (!w_rad_s.allFinite()) return CommandFault::kNonFinite;
  const double margin = 0.01 * v.rotor_max_rad_s;
  if ((w_rad_s.array() < v.rotor_min_rad_s - margin).any() || (w_rad_s.array() > v.rotor_max_rad_s + margin).any())
    return CommandFault::kOutOfRange;
  return CommandFault::kNone;
}

}  // namespace quad
