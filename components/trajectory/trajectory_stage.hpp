// The trajectory's stage, one for quad-trajectory and quadsim: the scenario's
// reference sampled on the plant's clock (the sim time of the newest
// measurement), and nothing before that clock is known: a restarted
// trajectory would otherwise publish the mission's t = 0 (the ground, 5 m
// below a hover) until discovery delivered measured_state. A fleet's vehicle
// flies the scenario shifted by its place in the formation, and during the
// take-off moves (minimum jerk) from where it stood to that place. Pure.
#pragma once
#include <algorithm>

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
    held_ = false;
    held_s_ = 0.0;
  }
  // The reference at plant time t: the mission's at its own clock (plant time
  // less the time held), or the hold point.
  const ReferenceData& step(double t) {
    if (held_) {
      out_ = hold_;
    } else {
      out_ = mission(t - held_s_);
    }
    out_.sim_time = t;
    return out_;
  }

  // The separation failsafe's hold (docs/fleet.md#separation-failsafe): from
  // plant time t the reference rests at the mission's position and yaw then;
  // resume(t) continues the mission from that point, its clock shifted by the
  // time held. Each returns false when the stage is already in that mode.
  bool hold(double t) {
    if (held_) return false;
    const ReferenceData at = mission(t - held_s_);
    hold_ = ReferenceData{};
    hold_.position = at.position;
    hold_.yaw = at.yaw;
    held_since_s_ = t;
    held_ = true;
    return true;
  }
  bool resume(double t) {
    if (!held_) return false;
    held_s_ += std::max(0.0, t - held_since_s_);
    held_ = false;
    return true;
  }
  bool held() const { return held_; }

 private:
  Trajectory traj_;
  ReferenceData out_;
  Vector3 offset_ = Vector3::Zero();    // [m]
  Vector3 to_start_ = Vector3::Zero();  // start minus place [m]
  double assemble_s_ = 5.0;
  bool held_ = false;
  ReferenceData hold_;
  double held_since_s_ = 0.0, held_s_ = 0.0;  // [s] plant time at the hold, total time held

  ReferenceData mission(double tau) const {
    ReferenceData r = traj_.sample(tau);
    r.position += offset_;
    if (tau < assemble_s_ && !to_start_.isZero()) {
      double s = 1, ds = 0, dds = 0;
      min_jerk(tau / assemble_s_, assemble_s_, &s, &ds, &dds);
      r.position += (1.0 - s) * to_start_;
      r.velocity -= ds * to_start_;
      r.acceleration -= dds * to_start_;
    }
    return r;
  }
};

}  // namespace quad::trajectory
