// The trajectory's stage, one for quad-trajectory and quadsim: the scenario's
// reference sampled on the plant's clock (the sim time of the newest
// measurement), and nothing before that clock is known: a restarted
// trajectory would otherwise publish the mission's t = 0 (the ground, 5 m
// below a hover) until discovery delivered measured_state. Pure.
#pragma once
#include "../common/params.hpp"
#include "trajectory.hpp"

namespace quad::trajectory {

class TrajectoryStage {
 public:
  // Throws std::invalid_argument (unknown scenario, bad waypoints).
  void configure(const Profile& p) { traj_.configure(p.scenario); }
  // The reference at plant time t.
  const ReferenceData& step(double t) {
    out_ = traj_.sample(t);
    return out_;
  }

 private:
  Trajectory traj_;
  ReferenceData out_;
};

}  // namespace quad::trajectory
