// The trajectory's stage, one for quad-trajectory and quadsim: the scenario's
// reference sampled on the plant's clock (the sim time of the newest
// measurement), and nothing before that clock is known: a restarted
// trajectory would otherwise publish the mission's t = 0 (the ground, 5 m
// below a hover) until discovery delivered measured_state. A fleet's vehicle
// flies the scenario shifted by its place in the formation, and during the
// take-off moves (minimum jerk) from where it stood to that place. Pure.
#pragma once
#include "../common/params.hpp"
#include "trajectory.hpp"

namespace quad::trajectory {

class TrajectoryStage {
 public:
  // Throws std::invalid_argument (unknown scenario, bad waypoints).
  void configure(const Profile& p) {
    traj_.configure(p.scenario);
    offset_ = {p.vehicle.offset_m[0], p.vehicle.offset_m[1], 0.0};
    to_start_ = Vector3(p.vehicle.start_m[0], p.vehicle.start_m[1], 0.0) - offset_;
    assemble_s_ = p.scenario.takeoff_time_s;
  }
  // The reference at plant time t.
  const ReferenceData& step(double t) {
    out_ = traj_.sample(t);
    out_.position += offset_;
    if (t < assemble_s_ && !to_start_.isZero()) {
      double s = 1, ds = 0, dds = 0;
      min_jerk(t / assemble_s_, assemble_s_, &s, &ds, &dds);
      out_.position += (1.0 - s) * to_start_;
      out_.velocity -= ds * to_start_;
      out_.acceleration -= dds * to_start_;
    }
    return out_;
  }

 private:
  Trajectory traj_;
  ReferenceData out_;
  Vector3 offset_ = Vector3::Zero();    // [m]
  Vector3 to_start_ = Vector3::Zero();  // start minus place [m]
  double assemble_s_ = 5.0;
};

}  // namespace quad::trajectory
