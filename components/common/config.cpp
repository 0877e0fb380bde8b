#include "config.hpp"

#include "cpu_list.hpp"
#include "law_table.hpp"
#include "time_windows.hpp"
#include "topic_table.hpp"

#include <fstream>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <set>
#include <sstream>

namespace quad {
namespace {

// One declared key: how to set it from YAML and how to print it.
struct KeyBinding {
  std::string unit;
  std::string range;
  std::function<void(Profile&, const YAML::Node&, const std::string& key)> set;
  std::function<void(const Profile&, YAML::Emitter&)> emit;
  // Numeric keys only: the value itself, checked as set() checks it (no text round-trip).
  std::function<void(Profile&, double, const std::string& key)> set_number = nullptr;
};

using Registry = std::map<std::string, KeyBinding>;

[[noreturn]] void fail(const std::string& key, const std::string& why) {
  throw ConfigError("config key '" + key + "': " + why);
}

// What is wrong with waypoints (a file's or a profile's), nullptr when nothing.
const char* waypoints_fault(const std::vector<Waypoint>& points) {
  double previous_t = 0.0;  // the flight starts at rest at t = 0
  for (const Waypoint& w : points) {
    if (!std::isfinite(w.t_s) || !std::isfinite(w.yaw_rad) || !std::isfinite(w.position[0]) ||
        !std::isfinite(w.position[1]) || !std::isfinite(w.position[2]))
      return "non-finite value";
    if (w.t_s < previous_t) return "times must not decrease (from 0)";
    previous_t = w.t_s;
  }
  return nullptr;
}

double as_double(const YAML::Node& n, const std::string& key) {
  if (!n.IsScalar()) fail(key, "expected a number");
  try {
    const std::string s = n.as<std::string>();
    size_t pos = 0;
    const double v = std::stod(s, &pos);
    if (pos != s.size()) fail(key, "expected a number, got '" + s + "'");
    if (!std::isfinite(v)) fail(key, "value must be finite, got '" + s + "'");
    return v;
  } catch (const std::logic_error&) {
    fail(key, "expected a number, got '" + n.as<std::string>() + "'");
  }
}

void add_double(Registry& r, const std::string& key, std::function<double&(Profile&)> ref,
                double lo, double hi, const std::string& unit) {
  std::ostringstream range;
  range << "[" << lo << ", " << hi << "]";
  auto set_number = [ref, lo, hi, range = range.str()](Profile& p, double v, const std::string& k) {
    if (!std::isfinite(v)) fail(k, "value must be finite");
    if (v < lo || v > hi) {
      std::ostringstream m;
      m << "value " << v << " out of range " << range;
      fail(k, m.str());
    }
    ref(p) = v;
  };
  r[key] = KeyBinding{
      unit, range.str(),
      [set_number](Profile& p, const YAML::Node& n, const std::string& k) { set_number(p, as_double(n, k), k); },
      [ref](const Profile& p, YAML::Emitter& e) { e << ref(const_cast<Profile&>(p)); }, set_number};
}

void add_int(Registry& r, const std::string& key, std::function<int&(Profile&)> ref, int lo,
             int hi, const std::string& unit) {
  std::ostringstream range;
  range << "[" << lo << ", " << hi << "]";
  auto set_number = [ref, lo, hi, range = range.str()](Profile& p, double v, const std::string& k) {
    if (!std::isfinite(v)) fail(k, "value must be finite");
    if (v != std::floor(v)) fail(k, "expected an integer");
    if (v < lo || v > hi) fail(k, "value out of range " + range);
    ref(p) = static_cast<int>(v);
  };
  r[key] = KeyBinding{unit, range.str(),
                      [set_number](Profile& p, const YAML::Node& n, const std::string& k) { set_number(p, as_double(n, k), k); },
                      [ref](const Profile& p, YAML::Emitter& e) {
                        e << ref(const_cast<Profile&>(p));
                      },
                      set_number};
}

void add_bool(Registry& r, const std::string& key, std::function<bool&(Profile&)> ref) {
  r[key] = KeyBinding{"", "true|false|on|off",
                      [ref](Profile& p, const YAML::Node& n, const std::string& k) {
                        if (!n.IsScalar()) fail(k, "expected true/false");
                        const std::string s = n.as<std::string>();
                        if (s == "true" || s == "on" || s == "yes" || s == "1") ref(p) = true;
                        else if (s == "false" || s == "off" || s == "no" || s == "0") ref(p) = false;
                        else fail(k, "expected true/false (or on/off), got '" + s + "'");
                      },
                      [ref](const Profile& p, YAML::Emitter& e) {
                        e << ref(const_cast<Profile&>(p));
                      }};
}

void add_string(Registry& r, const std::string& key, std::function<std::string&(Profile&)> ref,
                std::vector<std::string> choices) {
  std::string range;
  for (const auto& c : choices) range += (range.empty() ? "" : "|") + c;
  r[key] = KeyBinding{"", range.empty() ? "text" : range,
                      [ref, choices, range](Profile& p, const YAML::Node& n, const std::string& k) {
                        if (!n.IsScalar()) fail(k, "expected a string");
                        const std::string s = n.as<std::string>();
                        if (!choices.empty() &&
                            std::find(choices.begin(), choices.end(), s) == choices.end())
                          fail(k, "unknown value '" + s + "', expected one of " + range);
                        ref(p) = s;
                      },
                      [ref](const Profile& p, YAML::Emitter& e) {
                        e << ref(const_cast<Profile&>(p));
                      }};
}

template <size_t N>
void add_array(Registry& r, const std::string& key,
               std::function<std::array<double, N>&(Profile&)> ref, double lo, double hi,
               const std::string& unit) {
  std::ostringstream range;
  range << N << " values in [" << lo << ", " << hi << "]";
  r[key] = KeyBinding{
      unit, range.str(),
      [ref, lo, hi, range = range.str()](Profile& p, const YAML::Node& n, const std::string& k) {
        std::array<double, N> out{};
        if (n.IsScalar()) {  // one value for every element
          out.fill(as_double(n, k));
        } else if (n.IsSequence() && n.size() == N) {
          for (size_t i = 0; i < N; ++i) out[i] = as_double(n[i], k);
        } else {
          fail(k, "expected " + std::to_string(N) + " numbers");
        }
        for (double v : out)
          if (v < lo || v > hi) fail(k, "value out of range " + range);
        ref(p) = out;
      },
      [ref](const Profile& p, YAML::Emitter& e) {
        e << YAML::Flow << YAML::BeginSeq;
        for (double v : ref(const_cast<Profile&>(p))) e << v;
        e << YAML::EndSeq;
      }};
}

void add_smc(Registry& r, const std::string& prefix, std::function<SmcGains&(Profile&)> g) {
  add_double(r, prefix + ".kappa", [g](Profile& p) -> double& { return g(p).kappa; }, 1e-6, 1e3, "-");
  add_double(r, prefix + ".gamma", [g](Profile& p) -> double& { return g(p).gamma; }, 1.0001, 1.9999, "-");
  add_double(r, prefix + ".tau1", [g](Profile& p) -> double& { return g(p).tau1; }, 0, 1e6, "1/s^2");
  add_double(r, prefix + ".tau2", [g](Profile& p) -> double& { return g(p).tau2; }, 0, 1e4, "acc");
  add_double(r, prefix + ".beta1", [g](Profile& p) -> double& { return g(p).beta1; }, 0, 1e4, "-");
  add_double(r, prefix + ".beta2", [g](Profile& p) -> double& { return g(p).beta2; }, 0, 1e4, "-");
}

// Vehicle (Table 1).
void add_vehicle_keys(Registry& r) {
  using P = Profile;
  // vehicle (Table 1)
  add_double(r, "vehicle.mass_kg", [](P& p) -> double& { return p.vehicle.mass_kg; }, 0.01, 100, "kg");
  add_double(r, "vehicle.jx", [](P& p) -> double& { return p.vehicle.jx; }, 1e-6, 10, "kg m^2");
  add_double(r, "vehicle.jy", [](P& p) -> double& { return p.vehicle.jy; }, 1e-6, 10, "kg m^2");
  add_double(r, "vehicle.jz", [](P& p) -> double& { return p.vehicle.jz; }, 1e-6, 10, "kg m^2");
  add_double(r, "vehicle.arm_m", [](P& p) -> double& { return p.vehicle.arm_m; }, 0.01, 5, "m");
  add_double(r, "vehicle.g", [](P& p) -> double& { return p.vehicle.g; }, 0, 30, "m/s^2");
  add_array<3>(r, "vehicle.k_trans", [](P& p) -> std::array<double, 3>& { return p.vehicle.k_trans; }, 0, 10, "N s/m");
  add_array<3>(r, "vehicle.k_rot", [](P& p) -> std::array<double, 3>& { return p.vehicle.k_rot; }, 0, 1, "N m s^2");
  add_double(r, "vehicle.b_thrust", [](P& p) -> double& { return p.vehicle.b_thrust; }, 1e-9, 1, "N s^2");
  add_double(r, "vehicle.d_drag", [](P& p) -> double& { return p.vehicle.d_drag; }, 1e-10, 1, "N m s^2");
  add_double(r, "vehicle.jr", [](P& p) -> double& { return p.vehicle.jr; }, 0, 1, "kg m^2");
  add_double(r, "vehicle.rotor_min_rad_s", [](P& p) -> double& { return p.vehicle.rotor_min_rad_s; }, 0, 1e4, "rad/s");
  add_double(r, "vehicle.rotor_max_rad_s", [](P& p) -> double& { return p.vehicle.rotor_max_rad_s; }, 1, 1e4, "rad/s");
  add_string(r, "vehicle.name", [](P& p) -> std::string& { return p.vehicle.name; }, {});
  add_string(r, "vehicle.deployment", [](P& p) -> std::string& { return p.vehicle.deployment; }, {"components", "process"});
  add_array<2>(r, "vehicle.offset_m", [](P& p) -> std::array<double, 2>& { return p.vehicle.offset_m; }, -1e4, 1e4, "m");
  add_array<2>(r, "vehicle.start_m", [](P& p) -> std::array<double, 2>& { return p.vehicle.start_m; }, -1e4, 1e4, "m");
  add_double(r, "vehicle.motor_tau_s", [](P& p) -> double& { return p.vehicle.motor_tau_s; }, 0, 1, "s");
}

// A fleet's vehicles and bounds (docs/fleet.md).
void add_fleet_keys(Registry& r) {
  using P = Profile;
  r["fleet.vehicles"] = KeyBinding{
      "m", "list of {name: NAME, offset_m: [x, y], start_m: [x, y], deployment: components|process} (start_m: default offset_m; deployment: default vehicle.deployment; empty: one vehicle)",
      [](P& p, const YAML::Node& n, const std::string& k) {
        if (!n.IsSequence()) fail(k, "expected a list of {name: NAME, offset_m: [x, y]}");
        std::vector<FleetVehicle> vehicles;
        for (const auto& e : n) {
          if (!e.IsMap() || !e["name"] || !e["name"].IsScalar()) fail(k, "each vehicle is {name: NAME, offset_m: [x, y]}");
          FleetVehicle v;
          v.name = e["name"].as<std::string>();
          auto xy = [&](const char* field, std::array<double, 2>* out) {
            const YAML::Node f = e[field];
            if (!f.IsSequence() || f.size() != 2) fail(k, "vehicle '" + v.name + "': " + field + " is [x, y]");
            *out = {as_double(f[0], k), as_double(f[1], k)};
            if (std::abs((*out)[0]) > 1e4 || std::abs((*out)[1]) > 1e4) fail(k, "vehicle '" + v.name + "': " + field + " out of range [-10000, 10000] m");
          };
          if (e["offset_m"]) xy("offset_m", &v.offset_m);
          v.start_m = v.offset_m;
          if (e["start_m"]) xy("start_m", &v.start_m);
          if (e["deployment"]) {
            v.deployment = e["deployment"].IsScalar() ? e["deployment"].as<std::string>() : std::string("?");
            if (v.deployment != "components" && v.deployment != "process")
              fail(k, "vehicle '" + v.name + "': deployment is components or process, not '" + v.deployment + "'");
          }
          for (const auto& field : e) {
            const std::string name = field.first.as<std::string>();
            if (name != "name" && name != "offset_m" && name != "start_m" && name != "deployment")
              fail(k, "vehicle '" + v.name + "': unknown field '" + name + "' (name, offset_m, start_m, deployment)");
          }
          vehicles.push_back(v);
        }
        p.fleet.vehicles = vehicles;
      },
      [](const P& p, YAML::Emitter& e) {
        e << YAML::BeginSeq;
        for (const FleetVehicle& v : p.fleet.vehicles) {
          e << YAML::Flow << YAML::BeginMap << YAML::Key << "name" << YAML::Value << v.name << YAML::Key << "offset_m"
            << YAML::Value << YAML::Flow << YAML::BeginSeq << v.offset_m[0] << v.offset_m[1] << YAML::EndSeq << YAML::Key
            << "start_m" << YAML::Value << YAML::Flow << YAML::BeginSeq << v.start_m[0] << v.start_m[1] << YAML::EndSeq;
          if (!v.deployment.empty()) e << YAML::Key << "deployment" << YAML::Value << v.deployment;
          e << YAML::EndMap;
        }
        e << YAML::EndSeq;
      }};
  add_double(r, "fleet.spacing_m", [](P& p) -> double& { return p.fleet.spacing_m; }, 0.1, 1000, "m");
  add_double(r, "fleet.min_separation_m", [](P& p) -> double& { return p.fleet.min_separation_m; }, 0, 1000, "m");
  add_double(r, "fleet.assemble_tolerance_m", [](P& p) -> double& { return p.fleet.assemble_tolerance_m; }, 1e-3, 100, "m");
  add_string(r, "fleet.separation_action", [](P& p) -> std::string& { return p.fleet.separation_action; }, {"hold", "report"});
  add_double(r, "fleet.monitor_hz", [](P& p) -> double& { return p.fleet.monitor_hz; }, 1, 1000, "Hz");
}

// Gains (Table 2, ERRATA #15).
void add_gain_keys(Registry& r) {
  using P = Profile;
  // gains (Table 2, ERRATA #15)
  add_smc(r, "gains.position", [](P& p) -> SmcGains& { return p.gains.position; });
  add_smc(r, "gains.attitude", [](P& p) -> SmcGains& { return p.gains.attitude; });
  add_double(r, "gains.practical.eps_edot_attitude", [](P& p) -> double& { return p.gains.practical.eps_edot_attitude; }, 1e-9, 100, "rad/s");
  add_double(r, "gains.practical.eps_edot_position", [](P& p) -> double& { return p.gains.practical.eps_edot_position; }, 1e-9, 100, "m/s");
  add_double(r, "gains.practical.eps_sigma_attitude", [](P& p) -> double& { return p.gains.practical.eps_sigma_attitude; }, 1e-9, 10, "rad");
  add_double(r, "gains.practical.eps_sigma_position", [](P& p) -> double& { return p.gains.practical.eps_sigma_position; }, 1e-9, 10, "m");
  add_double(r, "gains.practical.gyro_lpf_hz", [](P& p) -> double& { return p.gains.practical.gyro_lpf_hz; }, 0, 1e4, "Hz");
  add_double(r, "gains.practical.vel_lpf_hz", [](P& p) -> double& { return p.gains.practical.vel_lpf_hz; }, 0, 1e4, "Hz");
  add_double(r, "gains.practical.st_integral_limit", [](P& p) -> double& { return p.gains.practical.st_integral_limit; }, 0, 1e4, "acc");
  add_double(r, "gains.practical.bumpless_tau_s", [](P& p) -> double& { return p.gains.practical.bumpless_tau_s; }, 0, 100, "s");
  using A3 = std::array<double, 3>;
  add_array<3>(r, "gains.pid.pos_p", [](P& p) -> A3& { return p.gains.pid.pos_p; }, 0, 1e3, "1/s");
  add_array<3>(r, "gains.pid.vel_p", [](P& p) -> A3& { return p.gains.pid.vel_p; }, 0, 1e3, "1/s");
  add_array<3>(r, "gains.pid.vel_i", [](P& p) -> A3& { return p.gains.pid.vel_i; }, 0, 1e3, "1/s^2");
  add_array<3>(r, "gains.pid.vel_d", [](P& p) -> A3& { return p.gains.pid.vel_d; }, 0, 1e3, "-");
  add_array<3>(r, "gains.pid.att_p", [](P& p) -> A3& { return p.gains.pid.att_p; }, 0, 1e3, "1/s");
  add_array<3>(r, "gains.pid.rate_p", [](P& p) -> A3& { return p.gains.pid.rate_p; }, 0, 1e4, "1/s");
  add_array<3>(r, "gains.pid.rate_i", [](P& p) -> A3& { return p.gains.pid.rate_i; }, 0, 1e4, "1/s^2");
  add_array<3>(r, "gains.pid.rate_d", [](P& p) -> A3& { return p.gains.pid.rate_d; }, 0, 1e3, "-");
  add_double(r, "gains.pid.integrator_limit", [](P& p) -> double& { return p.gains.pid.integrator_limit; }, 0, 1e3, "acc");
}

// Observer, limits, loop rates, sensors.
void add_loop_keys(Registry& r) {
  using P = Profile;
  // observer (eq. 6)
  add_array<6>(r, "observer.gain_l", [](P& p) -> Vec6& { return p.observer.gain_l; }, 1e-3, 1e4, "1/s");
  add_double(r, "observer.output_lpf_hz", [](P& p) -> double& { return p.observer.output_lpf_hz; }, 0, 1e4, "Hz");
  // limits
  add_double(r, "limits.tilt_max_deg", [](P& p) -> double& { return p.limits.tilt_max_deg; }, 1, 80, "deg");
  add_double(r, "limits.uz_floor_g", [](P& p) -> double& { return p.limits.uz_floor_g; }, 0.01, 1, "g");
  add_double(r, "limits.mixer_raise_ceiling_g", [](P& p) -> double& { return p.limits.mixer_raise_ceiling_g; }, 0, 1.5, "g");
  add_double(r, "limits.cmd_filter_wn", [](P& p) -> double& { return p.limits.cmd_filter_wn; }, 1, 1e4, "rad/s");
  add_double(r, "limits.cmd_filter_zeta", [](P& p) -> double& { return p.limits.cmd_filter_zeta; }, 0.1, 5, "-");
  add_double(r, "limits.cmd_filter_rate_max", [](P& p) -> double& { return p.limits.cmd_filter_rate_max; }, 0.01, 1e4, "rad/s");
  add_double(r, "limits.cmd_filter_acc_max", [](P& p) -> double& { return p.limits.cmd_filter_acc_max; }, 0.01, 1e6, "rad/s^2");
  // rates
  add_double(r, "rates.plant_hz", [](P& p) -> double& { return p.rates.plant_hz; }, 10, 10000, "Hz");
  add_int(r, "rates.plant_substeps", [](P& p) -> int& { return p.rates.plant_substeps; }, 1, 100, "-");
  add_double(r, "rates.sensors_hz", [](P& p) -> double& { return p.rates.sensors_hz; }, 1, 10000, "Hz");
  add_double(r, "rates.observer_hz", [](P& p) -> double& { return p.rates.observer_hz; }, 1, 10000, "Hz");
  add_double(r, "rates.attitude_hz", [](P& p) -> double& { return p.rates.attitude_hz; }, 1, 10000, "Hz");
  add_double(r, "rates.position_hz", [](P& p) -> double& { return p.rates.position_hz; }, 1, 10000, "Hz");
  add_double(r, "rates.trajectory_hz", [](P& p) -> double& { return p.rates.trajectory_hz; }, 1, 10000, "Hz");
  add_double(r, "rates.health_hz", [](P& p) -> double& { return p.rates.health_hz; }, 0.1, 100, "Hz");
  add_double(r, "rates.diag_hz", [](P& p) -> double& { return p.rates.diag_hz; }, 1, 10000, "Hz");
  // sensors
  add_bool(r, "sensors.noise", [](P& p) -> bool& { return p.sensors.noise; });
  add_double(r, "sensors.position_std_m", [](P& p) -> double& { return p.sensors.position_std_m; }, 0, 10, "m");
  add_double(r, "sensors.velocity_std_m_s", [](P& p) -> double& { return p.sensors.velocity_std_m_s; }, 0, 10, "m/s");
  add_double(r, "sensors.attitude_std_rad", [](P& p) -> double& { return p.sensors.attitude_std_rad; }, 0, 1, "rad");
  add_double(r, "sensors.rate_std_rad_s", [](P& p) -> double& { return p.sensors.rate_std_rad_s; }, 0, 10, "rad/s");
  add_double(r, "sensors.accel_std_m_s2", [](P& p) -> double& { return p.sensors.accel_std_m_s2; }, 0, 100, "m/s^2");
  add_double(r, "sensors.gyro_bias_walk", [](P& p) -> double& { return p.sensors.gyro_bias_walk; }, 0, 1, "rad/s/sqrt(s)");
  add_double(r, "sensors.accel_bias_walk", [](P& p) -> double& { return p.sensors.accel_bias_walk; }, 0, 10, "m/s^2/sqrt(s)");
}

// Scenario and controller choice.
void add_flight_keys(Registry& r) {
  using P = Profile;
  // scenario
  add_string(r, "scenario.name", [](P& p) -> std::string& { return p.scenario.name; }, {"hover", "square", "figure8", "waypoints"});
  add_string(r, "scenario.extra_disturbance", [](P& p) -> std::string& { return p.scenario.extra_disturbance; }, {});
  add_string(r, "scenario.waypoint_file", [](P& p) -> std::string& { return p.scenario.waypoint_file; }, {});
  r["scenario.waypoints"] = KeyBinding{
      "s, m, rad", "list of [t, x, y, z] or [t, x, y, z, yaw] (read from scenario.waypoint_file when set)",
      [](P& p, const YAML::Node& n, const std::string& k) {
        if (!n.IsSequence()) fail(k, "expected a list of [t, x, y, z(, yaw)]");
        std::vector<Waypoint> w;
        for (const auto& e : n) {
          if (!e.IsSequence() || e.size() < 4 || e.size() > 5) fail(k, "each waypoint is [t, x, y, z] or [t, x, y, z, yaw]");
          w.push_back({as_double(e[0], k), {as_double(e[1], k), as_double(e[2], k), as_double(e[3], k)},
                       e.size() == 5 ? as_double(e[4], k) : 0.0});
        }
        p.scenario.waypoints = w;
      },
      [](const P& p, YAML::Emitter& e) {
        e << YAML::Flow << YAML::BeginSeq;
        for (const Waypoint& w : p.scenario.waypoints)
          e << YAML::Flow << YAML::BeginSeq << w.t_s << w.position[0] << w.position[1] << w.position[2] << w.yaw_rad << YAML::EndSeq;
        e << YAML::EndSeq;
      }};
  add_double(r, "scenario.duration_s", [](P& p) -> double& { return p.scenario.duration_s; }, 0.1, 86400, "s");
  add_array<2>(r, "scenario.window_s", [](P& p) -> std::array<double, 2>& { return p.scenario.window_s; }, 0, 86400, "s");
  add_bool(r, "scenario.disturbance", [](P& p) -> bool& { return p.scenario.disturbance; });
  add_string(r, "scenario.random_drag", [](P& p) -> std::string& { return p.scenario.random_drag; }, {"auto", "on", "off"});
  add_double(r, "scenario.drag_redraw_s", [](P& p) -> double& { return p.scenario.drag_redraw_s; }, 0.001, 1e4, "s");
  add_double(r, "scenario.kmax_trans", [](P& p) -> double& { return p.scenario.kmax_trans; }, 0, 100, "N s/m");
  add_double(r, "scenario.kmax_rot", [](P& p) -> double& { return p.scenario.kmax_rot; }, 0, 1, "N m s^2");
  add_double(r, "scenario.takeoff_height_m", [](P& p) -> double& { return p.scenario.takeoff_height_m; }, 0, 1000, "m");
  add_double(r, "scenario.takeoff_time_s", [](P& p) -> double& { return p.scenario.takeoff_time_s; }, 0.1, 1000, "s");
  // controller
  const std::vector<std::string> laws(kLawNames.begin(), kLawNames.end());
  add_string(r, "controller.attitude", [](P& p) -> std::string& { return p.controller.attitude; }, laws);
  add_string(r, "controller.position", [](P& p) -> std::string& { return p.controller.position; }, laws);
  add_string(r, "controller.form", [](P& p) -> std::string& { return p.controller.form; }, {"paper", "practical"});
  add_bool(r, "controller.observer", [](P& p) -> bool& { return p.controller.observer; });
  add_double(r, "controller.latency_ms", [](P& p) -> double& { return p.controller.latency_ms; }, 0, 1000, "ms");
  // the vehicle-ground link (quadsim; docs/hosts-and-links.md#the-link-in-quadsim)
  add_double(r, "link.delay_ms", [](P& p) -> double& { return p.link.delay_ms; }, 0, 1000, "ms");
  add_double(r, "link.jitter_ms", [](P& p) -> double& { return p.link.jitter_ms; }, 0, 1000, "ms");
  add_double(r, "link.loss_percent", [](P& p) -> double& { return p.link.loss_percent; }, 0, 100, "%");
}

// Failsafe and the reference governor.
void add_failsafe_keys(Registry& r) {
  using P = Profile;
  // failsafe
  add_double(r, "failsafe.cmd_timeout_ms", [](P& p) -> double& { return p.failsafe.cmd_timeout_ms; }, 1, 1e5, "ms");
  add_double(r, "failsafe.bridge_after_ms", [](P& p) -> double& { return p.failsafe.bridge_after_ms; }, 0, 1e5, "ms");
  add_double(r, "failsafe.hold_ms", [](P& p) -> double& { return p.failsafe.hold_ms; }, 0, 1e5, "ms");
  add_double(r, "failsafe.descent_rate_m_s", [](P& p) -> double& { return p.failsafe.descent_rate_m_s; }, 0.01, 10, "m/s");
  add_double(r, "failsafe.land_rate_m_s", [](P& p) -> double& { return p.failsafe.land_rate_m_s; }, 0.01, 10, "m/s");
  add_double(r, "failsafe.land_height_m", [](P& p) -> double& { return p.failsafe.land_height_m; }, 0, 100, "m");
  add_double(r, "failsafe.tilt_max_deg", [](P& p) -> double& { return p.failsafe.tilt_max_deg; }, 1, 45, "deg");
  add_double(r, "failsafe.attitude_wn_rad_s", [](P& p) -> double& { return p.failsafe.attitude_wn_rad_s; }, 1, 100, "rad/s");
  add_double(r, "failsafe.position_wn_rad_s", [](P& p) -> double& { return p.failsafe.position_wn_rad_s; }, 0, 10, "rad/s");
  add_double(r, "failsafe.setpoint_timeout_ms", [](P& p) -> double& { return p.failsafe.setpoint_timeout_ms; }, 1, 1e5, "ms");
  // position controller's reference governor after an outage (docs/fault-tolerance.md#failsafe)
  add_double(r, "recovery.error_m", [](P& p) -> double& { return p.recovery.error_m; }, 0, 1e3, "m");
  add_double(r, "recovery.leash_m", [](P& p) -> double& { return p.recovery.leash_m; }, 0.01, 100, "m");
  add_double(r, "recovery.closing_speed_m_s", [](P& p) -> double& { return p.recovery.closing_speed_m_s; }, 0.01, 100, "m/s");
  add_double(r, "recovery.closing_gain_1_s", [](P& p) -> double& { return p.recovery.closing_gain_1_s; }, 0.01, 100, "1/s");
  add_double(r, "recovery.accel_m_s2", [](P& p) -> double& { return p.recovery.accel_m_s2; }, 0.01, 100, "m/s^2");
  add_double(r, "failsafe.vertical_gain_1_s", [](P& p) -> double& { return p.failsafe.vertical_gain_1_s; }, 0.1, 20, "1/s");
}

// Runtime: DDS, real-time set-up, CPUs, ownership, security, seed.
void add_runtime_keys(Registry& r) {
  using P = Profile;
  // runtime
  add_int(r, "runtime.domain_id", [](P& p) -> int& { return p.runtime.domain_id; }, 0, 232, "-");
  add_string(r, "runtime.qos_file", [](P& p) -> std::string& { return p.runtime.qos_file; }, {});
  add_string(r, "runtime.participant_profile", [](P& p) -> std::string& { return p.runtime.participant_profile; }, {});
  add_bool(r, "runtime.realtime", [](P& p) -> bool& { return p.runtime.realtime; });
  add_bool(r, "runtime.decimate", [](P& p) -> bool& { return p.runtime.decimate; });
  add_bool(r, "runtime.lockstep", [](P& p) -> bool& { return p.runtime.lockstep; });
  add_int(r, "runtime.trajectory_phase_ticks", [](P& p) -> int& { return p.runtime.trajectory_phase_ticks; }, 0, 1000, "ticks");
  add_int(r, "runtime.position_phase_ticks", [](P& p) -> int& { return p.runtime.position_phase_ticks; }, 0, 1000, "ticks");
  add_int(r, "runtime.position_spin_us", [](P& p) -> int& { return p.runtime.position_spin_us; }, 0, 500, "us");
  add_int(r, "runtime.trajectory_spin_us", [](P& p) -> int& { return p.runtime.trajectory_spin_us; }, 0, 500, "us");
  add_int(r, "runtime.position_input_wake_us", [](P& p) -> int& { return p.runtime.position_input_wake_us; }, 0, 1000, "us");
  add_int(r, "runtime.trajectory_input_wake_us", [](P& p) -> int& { return p.runtime.trajectory_input_wake_us; }, 0, 1000, "us");
  add_int(r, "runtime.release_margin_us", [](P& p) -> int& { return p.runtime.release_margin_us; }, 10, 1000, "us");
  add_double(r, "runtime.recorder_batch_ms", [](P& p) -> double& { return p.runtime.recorder_batch_ms; }, 0, 50, "ms");
  add_int(r, "runtime.rt_priority", [](P& p) -> int& { return p.runtime.rt_priority; }, 1, 99, "-");
  add_int(r, "runtime.dds_priority", [](P& p) -> int& { return p.runtime.dds_priority; }, 0, 99, "-");
  add_int(r, "runtime.housekeeping_priority", [](P& p) -> int& { return p.runtime.housekeeping_priority; }, 0, 99, "-");
  add_int(r, "runtime.starved_after_releases", [](P& p) -> int& { return p.runtime.starved_after_releases; }, 0, 1000, "releases");
  add_int(r, "runtime.starved_recover_releases", [](P& p) -> int& { return p.runtime.starved_recover_releases; }, 1, 100000, "releases");
  add_int(r, "runtime.softirq_priority", [](P& p) -> int& { return p.runtime.softirq_priority; }, 0, 99, "-");
  add_int(r, "runtime.wake_latency_us", [](P& p) -> int& { return p.runtime.wake_latency_us; }, -1, 100000, "us");
  add_int(r, "runtime.thread_stack_kib", [](P& p) -> int& { return p.runtime.thread_stack_kib; }, 0, 65536, "KiB");
  add_string(r, "runtime.trigger", [](P& p) -> std::string& { return p.runtime.trigger; }, {"timer", "input", "phased"});
  add_int(r, "runtime.chain_phase_us", [](P& p) -> int& { return p.runtime.chain_phase_us; }, 0, 999, "us");
  add_int(r, "runtime.sensors_release_us", [](P& p) -> int& { return p.runtime.sensors_release_us; }, 0, 999, "us");
  add_int(r, "runtime.observer_release_us", [](P& p) -> int& { return p.runtime.observer_release_us; }, 0, 999, "us");
  add_int(r, "runtime.attitude_release_us", [](P& p) -> int& { return p.runtime.attitude_release_us; }, 0, 999, "us");
  add_int(r, "runtime.probe_release_us", [](P& p) -> int& { return p.runtime.probe_release_us; }, -1, 999, "us");
  add_int(r, "runtime.recorder_release_us", [](P& p) -> int& { return p.runtime.recorder_release_us; }, -1, 4999, "us");
  r["runtime.cpus"] = KeyBinding{"-", "none | last | CPU list (0,2-3)",
                                 [](P& p, const YAML::Node& n, const std::string& k) {
                                   if (!n.IsScalar()) fail(k, "expected a CPU list");
                                   const std::string s = n.as<std::string>();
                                   CpuSpec spec;
                                   std::string why;
                                   if (!parse_cpu_spec(s, &spec, &why)) fail(k, why);
                                   p.runtime.cpus = s;
                                 },
                                 [](const P& p, YAML::Emitter& e) { e << p.runtime.cpus; }};
  add_string(r, "runtime.instance", [](P& p) -> std::string& { return p.runtime.instance; }, {});
  add_int(r, "runtime.ownership_strength", [](P& p) -> int& { return p.runtime.ownership_strength; }, 0, 1000000, "-");
  add_bool(r, "runtime.standby_pair", [](P& p) -> bool& { return p.runtime.standby_pair; });
  add_int(r, "runtime.rejoin_dds_priority", [](P& p) -> int& { return p.runtime.rejoin_dds_priority; }, 0, 99, "-");
  add_int(r, "runtime.standby_grace_ms", [](P& p) -> int& { return p.runtime.standby_grace_ms; }, 0, 60000, "ms");
  add_bool(r, "runtime.security.enabled", [](P& p) -> bool& { return p.runtime.security_enabled; });
  add_string(r, "runtime.security.dir", [](P& p) -> std::string& { return p.runtime.security_dir; }, {});
  add_string(r, "runtime.security.identity", [](P& p) -> std::string& { return p.runtime.security_identity; }, {});
  add_string(r, "runtime.security.log_dir", [](P& p) -> std::string& { return p.runtime.security_log_dir; }, {});
  r["seed"] = KeyBinding{"-", "[0, 2^32)",
                         [](P& p, const YAML::Node& n, const std::string& k) {
                           const double v = as_double(n, k);
                           if (v < 0 || v >= 4294967296.0 || v != std::floor(v))
                             fail(k, "expected a non-negative integer");
                           p.seed = static_cast<unsigned long>(v);
                         },
                         [](const P& p, YAML::Emitter& e) { e << p.seed; }};
}

// Placement per component (docs/realtime.md#scheduling).
void add_placement_keys(Registry& r) {
  using P = Profile;
  // placement.<component>: where that component's process runs (docs/realtime.md#scheduling);
  // placement.standby: where instances started with --standby run (empty: their component's).
  for (const char* c : {"plant", "sensors", "estimator", "observer", "attitude", "position", "trajectory", "recorder", "standby"}) {
    const std::string comp = c;
    r["placement." + comp] = KeyBinding{"-", "none | last | CPU list (0,2-3); empty: runtime.cpus",
                                        [comp](P& p, const YAML::Node& n, const std::string& k) {
                                          if (!n.IsScalar() && !n.IsNull()) fail(k, "expected a CPU list");
                                          const std::string s = n.IsNull() ? std::string() : n.as<std::string>();
                                          CpuSpec spec;
                                          std::string why;
                                          if (!s.empty() && !parse_cpu_spec(s, &spec, &why)) fail(k, why);
                                          p.runtime.placement[comp] = s;
                                        },
                                        [comp](const P& p, YAML::Emitter& e) {
                                          const auto it = p.runtime.placement.find(comp);
                                          e << (it == p.runtime.placement.end() ? std::string() : it->second);
                                        }};
  }
}

// Supervisor (docs/fault-tolerance.md#supervisor).
void add_supervisor_keys(Registry& r) {
  using P = Profile;
  for (const auto& entry : SupervisorParams{}.policy) {  // every supervised component has a default policy
    const std::string comp = entry.first;
    add_string(r, "supervisor.policy." + comp, [comp](P& p) -> std::string& { return p.supervisor.policy[comp]; },
               {"always", "on-failure", "never"});
  }
  add_int(r, "supervisor.backoff_ms", [](P& p) -> int& { return p.supervisor.backoff_ms; }, 0, 600000, "ms");
  add_int(r, "supervisor.backoff_max_ms", [](P& p) -> int& { return p.supervisor.backoff_max_ms; }, 0, 600000, "ms");
  add_double(r, "supervisor.stable_s", [](P& p) -> double& { return p.supervisor.stable_s; }, 0, 86400, "s");
  add_int(r, "supervisor.restart_limit", [](P& p) -> int& { return p.supervisor.restart_limit; }, 0, 1000000, "-");
  add_double(r, "supervisor.restart_window_s", [](P& p) -> double& { return p.supervisor.restart_window_s; }, 0.001, 86400, "s");
  add_string(r, "supervisor.rejoin", [](P& p) -> std::string& { return p.supervisor.rejoin; }, {"standby", "active"});
}

// The estimator and its motion-capture sensor (docs/estimation.md).
void add_estimator_keys(Registry& r) {
  using P = Profile;
  using E = EstimatorParams;
  const auto d = [&r](const char* key, double E::*m, double lo, double hi, const char* unit) {
    add_double(r, std::string("estimator.") + key, [m](P& p) -> double& { return p.estimator.*m; }, lo, hi, unit);
  };
  add_string(r, "estimator.kind", [](P& p) -> std::string& { return p.estimator.kind; }, {"none", "ekf"});
  d("mocap_hz", &E::mocap_hz, 1, 1000, "Hz");
  d("mocap_latency_ms", &E::mocap_latency_ms, 0, 100, "ms");
  d("mocap_position_std_m", &E::mocap_position_std_m, 1e-6, 10, "m");
  d("mocap_yaw_std_rad", &E::mocap_yaw_std_rad, 1e-6, 1, "rad");
  d("mocap_loss_pct", &E::mocap_loss_pct, 0, 100, "%");
  add_string(r, "estimator.mocap_dropouts", [](P& p) -> std::string& { return p.estimator.mocap_dropouts; }, {});
  d("horizon_ms", &E::horizon_ms, 0, 100, "ms");
  d("gyro_std_rad_s", &E::gyro_std_rad_s, 1e-6, 10, "rad/s");
  d("accel_std_m_s2", &E::accel_std_m_s2, 1e-6, 100, "m/s^2");
  d("gyro_bias_walk", &E::gyro_bias_walk, 1e-9, 1, "rad/s/sqrt(s)");
  d("accel_bias_walk", &E::accel_bias_walk, 1e-9, 10, "m/s^2/sqrt(s)");
  d("init_position_std_m", &E::init_position_std_m, 1e-6, 100, "m");
  d("init_velocity_std_m_s", &E::init_velocity_std_m_s, 1e-6, 100, "m/s");
  d("init_tilt_std_rad", &E::init_tilt_std_rad, 1e-6, 1.5, "rad");
  d("init_yaw_std_rad", &E::init_yaw_std_rad, 1e-6, 3.2, "rad");
  d("init_gyro_bias_std_rad_s", &E::init_gyro_bias_std_rad_s, 1e-9, 1, "rad/s");
  d("init_accel_bias_std_m_s2", &E::init_accel_bias_std_m_s2, 1e-9, 10, "m/s^2");
  d("gate_nis", &E::gate_nis, 1, 1e9, "-");
  add_int(r, "estimator.gate_limit", [](P& p) -> int& { return p.estimator.gate_limit; }, 0, 1000000, "samples");
  d("ready_tilt_std_rad", &E::ready_tilt_std_rad, 1e-6, 1.5, "rad");
  d("ready_velocity_std_m_s", &E::ready_velocity_std_m_s, 1e-6, 100, "m/s");
}

// Hosts of the netns deployment (docs/hosts-and-links.md#two-hosts-in-network-namespaces).
void add_deployment_keys(Registry& r) {
  using P = Profile;
  for (const char* c : {"plant", "sensors", "estimator", "observer", "attitude", "position", "trajectory", "recorder", "probe", "bridge"}) {
    const std::string comp = c;
    add_string(r, "hosts." + comp, [comp](P& p) -> std::string& { return p.deployment.host[comp]; }, {"vehicle", "ground"});
  }
}

const Registry& registry() {
  static const Registry reg = [] {
    Registry r;
    add_vehicle_keys(r);
    add_fleet_keys(r);
    add_gain_keys(r);
    add_loop_keys(r);
    add_flight_keys(r);
    add_failsafe_keys(r);
    add_runtime_keys(r);
    add_placement_keys(r);
    add_supervisor_keys(r);
    add_deployment_keys(r);
    add_estimator_keys(r);
    return r;
  }();
  return reg;
}

// A section that a scalar names as a whole: `estimator: ekf` (docs/estimation.md) is `estimator.kind: ekf`.
std::string scalar_alias(const std::string& key) { return key == "estimator" ? "estimator.kind" : key; }

void apply_node(Profile& p, const YAML::Node& node, const std::string& prefix_in) {
  const Registry& reg = registry();
  const std::string prefix = node.IsScalar() ? scalar_alias(prefix_in) : prefix_in;
  if (!prefix.empty()) {
    auto it = reg.find(prefix);
    if (it != reg.end()) {
      it->second.set(p, node, prefix);
      return;
    }
  }
  if (!node.IsMap()) {
    if (prefix.empty()) throw ConfigError("profile: the top level must be a mapping of sections");
    fail(prefix, "unknown key");
  }
  for (const auto& kv : node) {
    const std::string key = kv.first.as<std::string>();
    apply_node(p, kv.second, prefix.empty() ? key : prefix + "." + key);
  }
}

}  // namespace

void set_key(Profile& profile, const std::string& key_in, const std::string& value_text) {
  const Registry& reg = registry();
  const std::string key = scalar_alias(key_in);
  auto it = reg.find(key);
  if (it == reg.end()) fail(key, "unknown key (see --help-keys)");
  YAML::Node node;
  try {
    node = YAML::Load(value_text);
  } catch (const YAML::Exception& e) {
    fail(key, std::string("cannot parse value: ") + e.what());
  }
  if (!node.IsDefined() || node.IsNull()) fail(key, "missing value");
  it->second.set(profile, node, key);
}

void set_number(Profile& profile, const std::string& key, double value) {
  const Registry& reg = registry();
  auto it = reg.find(key);
  if (it == reg.end()) fail(key, "unknown key (see --help-keys)");
  if (!it->second.set_number) fail(key, "not a numeric key");
  it->second.set_number(profile, value, key);
}

bool set_gain_key(Profile& profile, const std::string& prefix, const std::string& key, double value, std::string* reason) {
  if (!std::isfinite(value)) {
    if (reason) *reason = "gain '" + key + "' must be finite";
    return false;
  }
  Profile candidate = profile;
  try {
    set_number(candidate, key.find('.') == std::string::npos ? prefix + key : key, value);
  } catch (const ConfigError& e) {
    if (reason) *reason = e.what();
    return false;
  }
  profile = candidate;
  return true;
}

void apply_override(Profile& profile, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("override '" + assignment + "': expected key=value");
  set_key(profile, assignment.substr(0, eq), assignment.substr(eq + 1));
}

void validate(const Profile& p) {
  auto divides = [&](double hz, const char* key) {
    const double ratio = p.rates.plant_hz / hz;
    if (hz > p.rates.plant_hz || std::abs(ratio - std::round(ratio)) > 1e-9)
      fail(key, "rate must divide rates.plant_hz evenly");
  };
  divides(p.rates.sensors_hz, "rates.sensors_hz");
  divides(p.rates.observer_hz, "rates.observer_hz");
  divides(p.rates.attitude_hz, "rates.attitude_hz");
  divides(p.rates.position_hz, "rates.position_hz");
  divides(p.rates.trajectory_hz, "rates.trajectory_hz");
  if (p.scenario.window_s[0] >= p.scenario.window_s[1])
    fail("scenario.window_s", "start must be before end");
  if (p.vehicle.rotor_min_rad_s >= p.vehicle.rotor_max_rad_s)
    fail("vehicle.rotor_min_rad_s", "must be below vehicle.rotor_max_rad_s");
  if (p.scenario.name == "waypoints" && p.scenario.waypoints.empty())
    fail("scenario.waypoint_file", "required when scenario.name is waypoints (or scenario.waypoints)");
  if (const char* fault = waypoints_fault(p.scenario.waypoints)) fail("scenario.waypoints", fault);
  const double hover_thrust = p.vehicle.mass_kg * p.vehicle.g;
  const double max_thrust = 4 * p.vehicle.b_thrust * p.vehicle.rotor_max_rad_s * p.vehicle.rotor_max_rad_s;
  if (max_thrust <= hover_thrust)
    fail("vehicle.rotor_max_rad_s", "the rotors cannot lift the vehicle (max thrust <= m g)");
  if (p.failsafe.bridge_after_ms > 0.0) {
    // The bridge is for missing commands, not for the gap between two on time.
    if (p.failsafe.bridge_after_ms < 1.5e3 / p.rates.attitude_hz)
      fail("failsafe.bridge_after_ms", "must be at least 1.5 attitude periods (or 0: off)");
    if (p.failsafe.bridge_after_ms >= p.failsafe.cmd_timeout_ms)
      fail("failsafe.bridge_after_ms", "must be below failsafe.cmd_timeout_ms (or 0: off)");
  }
  if (!p.vehicle.name.empty())
    if (const char* fault = topics::vehicle_name_fault(p.vehicle.name)) fail("vehicle.name", "'" + p.vehicle.name + "' " + fault);
  for (size_t i = 0; i < p.fleet.vehicles.size(); ++i) {
    const FleetVehicle& a = p.fleet.vehicles[i];
    if (const char* fault = topics::vehicle_name_fault(a.name)) fail("fleet.vehicles", "name '" + a.name + "' " + fault);
    for (size_t j = 0; j < i; ++j) {
      const FleetVehicle& b = p.fleet.vehicles[j];
      if (a.name == b.name) fail("fleet.vehicles", "two vehicles are called '" + a.name + "'");
      auto apart = [&](const std::array<double, 2>& pa, const std::array<double, 2>& pb, const char* what) {
        const double d = std::hypot(pa[0] - pb[0], pa[1] - pb[1]);
        if (d >= p.fleet.min_separation_m) return;
        std::ostringstream m;
        m << "'" << b.name << "' and '" << a.name << "' " << what << " " << d << " m apart, closer than fleet.min_separation_m ("
          << p.fleet.min_separation_m << " m)";
        fail("fleet.vehicles", m.str());
      };
      apart(a.start_m, b.start_m, "start");
      apart(a.offset_m, b.offset_m, "have formation places");
    }
  }
  try {
    parse_time_windows(p.estimator.mocap_dropouts);
  } catch (const std::invalid_argument& e) {
    fail("estimator.mocap_dropouts", e.what());
  }
  if (p.estimator.kind == "ekf") {
    // The filter's IMU buffer holds the horizon (estimator/ekf.hpp).
    if (p.estimator.horizon_ms * 1e-3 * p.rates.sensors_hz > 100.0)
      fail("estimator.horizon_ms", "holds more than 100 IMU samples at rates.sensors_hz");
    if (p.estimator.mocap_latency_ms > p.estimator.horizon_ms)
      fail("estimator.mocap_latency_ms", "must not exceed estimator.horizon_ms (later samples could never be fused)");
  }
}

Profile load_profile(const std::string& file, const std::vector<std::string>& overrides) {
  Profile p;
  if (!file.empty()) {
    YAML::Node root;
    try {
      root = YAML::LoadFile(file);
    } catch (const YAML::BadFile&) {
      throw ConfigError("profile '" + file + "': cannot open file");
    } catch (const YAML::Exception& e) {
      throw ConfigError("profile '" + file + "': malformed YAML: " + e.what());
    }
    try {
      if (!root.IsNull()) apply_node(p, root, "");
    } catch (const ConfigError& e) {
      throw ConfigError("profile '" + file + "': " + e.what());
    } catch (const YAML::Exception& e) {
      throw ConfigError("profile '" + file + "': " + e.what());
    }
  }
  for (const auto& o : overrides) apply_override(p, o);
  if (!p.scenario.waypoint_file.empty()) p.scenario.waypoints = read_waypoint_file(p.scenario.waypoint_file);
  validate(p);
  return p;
}

std::vector<Waypoint> read_waypoint_file(const std::string& file) {
  std::vector<Waypoint> pts;
  const bool yaml = file.size() > 5 && (file.substr(file.size() - 5) == ".yaml" || file.substr(file.size() - 4) == ".yml");
  auto bad = [&](const std::string& why) { throw ConfigError("waypoint file '" + file + "': " + why); };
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
          v.push_back(std::stod(cell));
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
  if (const char* fault = waypoints_fault(pts)) bad(fault);
  return pts;
}

Profile load_profile_text(const std::string& text, const std::string& origin) {
  Profile p;
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root.IsNull()) apply_node(p, root, "");
  } catch (const ConfigError& e) {
    throw ConfigError(origin + ": " + e.what());
  } catch (const YAML::Exception& e) {
    throw ConfigError(origin + ": malformed YAML: " + e.what());
  }
  validate(p);
  return p;
}

std::string profile_to_yaml(const Profile& p) {
  // Nested output from the dotted keys (they are sorted, so sections group).
  YAML::Emitter e;
  e << YAML::BeginMap;
  std::vector<std::string> open;
  for (const auto& [key, binding] : registry()) {
    std::vector<std::string> parts;
    std::stringstream ss(key);
    std::string part;
    while (std::getline(ss, part, '.')) parts.push_back(part);
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) ++common;
    while (open.size() > common) { e << YAML::EndMap; open.pop_back(); }
    for (size_t i = common; i + 1 < parts.size(); ++i) {
      e << YAML::Key << parts[i] << YAML::Value << YAML::BeginMap;
      open.push_back(parts[i]);
    }
    e << YAML::Key << parts.back() << YAML::Value;
    binding.emit(p, e);
  }
  while (!open.empty()) { e << YAML::EndMap; open.pop_back(); }
  e << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

std::string describe_keys() {
  std::ostringstream out;
  for (const auto& [key, b] : registry())
    out << "  " << key << "  " << b.range << (b.unit.empty() || b.unit == "-" ? "" : "  [" + b.unit + "]") << "\n";
  return out.str();
}

}  // namespace quad
