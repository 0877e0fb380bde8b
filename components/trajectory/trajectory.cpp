#include "trajectory.hpp"

#include <cmath>
#include <stdexcept>

namespace quad::trajectory {

void min_jerk(double tau, double T, double* s, double* ds, double* dds) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  *s = 10 * t3 - 15 * t3 * tau + 6 * t3 * t2;
  *ds = (30 * t2 - 60 * t3 + 30 * t3 * tau) / T;
  *dds = (60 * tau - 180 * t2 + 120 * t3) / (T * T);
}

void Trajectory::configure(const ScenarioParams& sc) {
  name_ = sc.name;
  legs_.clear();
  figure8_ = false;
  height_ = sc.takeoff_height_m;
  const Vector3 ground(0, 0, 0), hover(0, 0, sc.takeoff_height_m);
  if (sc.name != "waypoints") legs_.push_back({0.0, sc.takeoff_time_s, ground, hover});
  if (sc.name == "hover") {
  } else if (sc.name == "square") {  // legs at 10, 20, 30, 40 s: 6 s move + 4 s hold
    const double h = sc.takeoff_height_m;
    const Vector3 corners[5] = {{0, 0, h}, {2, 0, h}, {2, 2, h}, {0, 2, h}, {0, 0, h}};
    for (int i = 0; i < 4; ++i) legs_.push_back({10.0 + 10.0 * i, 16.0 + 10.0 * i, corners[i], corners[i + 1]});
  } else if (sc.name == "figure8") {
    figure8_ = true;
  } else if (sc.name == "waypoints") {
    if (sc.waypoints.empty()) throw std::invalid_argument("scenario waypoints: no waypoints (scenario.waypoint_file)");
    Leg from{0.0, 0.0, Vector3::Zero(), Vector3::Zero()};  // start at rest at the origin
    for (const Waypoint& w : sc.waypoints) {
      const Vector3 p(w.position[0], w.position[1], w.position[2]);
      legs_.push_back({from.t1, w.t_s, from.to, p, from.yaw1, w.yaw_rad});
      from = legs_.back();
    }
  } else {
    throw std::invalid_argument("unknown scenario '" + sc.name + "' (hover, square, figure8, waypoints)");
  }
}

ReferenceData Trajectory::sample(double t) const {
  ReferenceData r;
  r.sim_time = t;
  if (figure8_ && t >= figure8_start_s_) {  // eq. (25), t in [10, 50] (ERRATA #16)
    const double u = t - figure8_start_s_;
    r.position = {2.0 * (1.0 - std::cos(0.2 * u)), 2.0 * std::sin(0.4 * u), height_};
    r.velocity = {0.4 * std::sin(0.2 * u), 0.8 * std::cos(0.4 * u), 0.0};
    r.acceleration = {0.08 * std::cos(0.2 * u), -0.32 * std::sin(0.4 * u), 0.0};
    return r;
  }
  if (legs_.empty()) return r;
  // The active leg, or the end of the last one before t (hold).
  const Leg* leg = &legs_.front();
  for (const Leg& l : legs_) {
    if (t >= l.t0) leg = &l;
    else break;
  }
  if (t < legs_.front().t0) {
    r.position = legs_.front().from;
    r.yaw = legs_.front().yaw0;
    return r;
  }
  const double T = leg->t1 - leg->t0;
  double s = 1, ds = 0, dds = 0;
  if (T > 0 && t < leg->t1) min_jerk((t - leg->t0) / T, T, &s, &ds, &dds);
  const Vector3 d = leg->to - leg->from;
  r.position = leg->from + s * d;
  r.velocity = ds * d;
  r.acceleration = dds * d;
  const double dyaw = leg->yaw1 - leg->yaw0;
  r.yaw = leg->yaw0 + s * dyaw;
  r.yaw_rate = ds * dyaw;
  r.yaw_acceleration = dds * dyaw;
  return r;
}

}  // namespace quad::trajectory
