// Reference trajectories (docs/paper.md): hover, square (paper
// scenario 1), figure8 (eq. 25, ERRATA #16) after a quintic take-off, and
// waypoint files with minimum-jerk legs. Pure core: sample(t) has no I/O.
#pragma once
#include <string>
#include <vector>

#include "../common/params.hpp"
#include "../common/dynamics.hpp"

namespace quad::trajectory {

// Minimum-jerk profile s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1]
// (clamped) of a move lasting T [s], with its first and second time derivatives.
void min_jerk(double tau, double T, double* s, double* ds, double* dds);

// A minimum-jerk (quintic, zero end velocity/acceleration) move.
struct Leg {
  double t0, t1;      // [s]
  Vector3 from, to;   // [m]
  double yaw0 = 0.0, yaw1 = 0.0;  // [rad]
};

class Trajectory {
 public:
  // Throws std::invalid_argument with a clear message (unknown scenario, no
  // waypoints). Waypoints (read by the loader): the vehicle is at each at its
  // time, minimum-jerk legs between consecutive ones, from rest at the origin.
  void configure(const ScenarioParams& scenario);
  ReferenceData sample(double t_s) const;
  const std::string& name() const { return name_; }


 private:
  std::string name_;
  std::vector<Leg> legs_;  // built once in configure()
  bool figure8_ = false;
  double figure8_start_s_ = 10.0;
  double height_ = 5.0;
};

}  // namespace quad::trajectory
