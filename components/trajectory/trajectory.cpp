#include "trajectory.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace quad::trajectory {

namespace {
// Minimum-jerk profile s(tau), tau in [0,1]: 10 tau^3 - 15 tau^4 + 6 tau^5.
void min_jerk(double tau, double T, double* s, double* ds, double* dds) {
  tau = std::clamp(tau, 0.0, 1.0);
  const double t2 = tau * tau, t3 = t2 * tau;
  *s = 10 * t3 - 15 * t3 * tau + 6 * t3 * t2;
  *ds = (30 * t2 - 60 * t3 + 30 * t3 * tau) / T;
  *dds = (60 * tau - 180 * t2 + 120 * t3) / (T * T);
}
}  // namespace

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
    legs_ = load_waypoints(sc.waypoint_file);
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

std::vector<Leg> Trajectory::load_waypoints(const std::string& file) {
  struct Point { double t; Vector3 p; double yaw; };
  std::vector<Point> pts;
  const bool yaml = file.size() > 5 && (file.substr(file.size() - 5) == ".yaml" || file.substr(file.size() - 4) == ".yml");
  auto bad = [&](const std::string& why) { throw std::invalid_argument("waypoint file '" + file + "': " + why); };
  if (yaml) {
    YAML::Node root;
    try {
      root = YAML::LoadFile(file);
    } catch (const YAML::Exception& e) {
      bad(std::string("cannot read: ") + e.what());
    }
    if (!root["waypoints"] || !root["waypoints"].IsSequence()) bad("expected a 'waypoints' list");
    for (const auto& n : root["waypoints"]) {
      try {
        pts.push_back({n["t"].as<double>(), {n["x"].as<double>(), n["y"].as<double>(), n["z"].as<double>()},
                       n["yaw"] ? n["yaw"].as<double>() : 0.0});
      } catch (const YAML::Exception&) {
        bad("each waypoint needs numbers t, x, y, z (yaw optional)");
      }
    }
  } else {
    std::ifstream in(file);
    if (!in) bad("cannot open");
    std::string line;
    int lineno = 0;
    while (std::getline(in, line)) {
      ++lineno;
      if (line.empty() || line[0] == '#') continue;
      std::stringstream ss(line);
      std::string cell;
      std::vector<double> v;
      bool numeric = true;
      while (std::getline(ss, cell, ',')) {
        try {
          size_t pos = 0;
          v.push_back(std::stod(cell, &pos));
        } catch (const std::logic_error&) {
          numeric = false;
        }
      }
      if (!numeric && lineno == 1) continue;  // header
      if (!numeric || v.size() < 4 || v.size() > 5) bad("line " + std::to_string(lineno) + ": expected t,x,y,z[,yaw]");
      pts.push_back({v[0], {v[1], v[2], v[3]}, v.size() == 5 ? v[4] : 0.0});
    }
  }
  if (pts.empty()) bad("no waypoints");
  for (const auto& p : pts)
    if (!std::isfinite(p.t) || !p.p.allFinite() || !std::isfinite(p.yaw)) bad("non-finite value");
  std::vector<Leg> legs;
  Point prev{0.0, Vector3::Zero(), 0.0};  // start at rest at the origin
  for (const auto& p : pts) {
    if (p.t < prev.t) bad("times must not decrease");
    legs.push_back({prev.t, p.t, prev.p, p.p, prev.yaw, p.yaw});
    prev = p;
  }
  return legs;
}

}  // namespace quad::trajectory
