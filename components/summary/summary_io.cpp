#include "summary_io.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "../common/config.hpp"

namespace quad::summary {

void write_summary_fields(JsonWriter& j, const RunMeta& meta, const MetricsSummary& m) {
  static const char* axes[] = {"x", "y", "z"};
  static const char* angles[] = {"phi", "theta", "psi"};
  static const char* channels[] = {"x", "y", "z", "phi", "theta", "psi"};
  static const char* inputs[] = {"u1", "uphi", "utheta", "upsi"};
  j.value("scenario", meta.scenario).value("controller", meta.controller).value("mode", meta.mode);
  j.value("form", meta.form).value("observer", meta.observer).value("noise", meta.noise).value("seed", meta.seed);
  j.value("duration_s", meta.duration_s);
  j.begin_array("window_s").value(nullptr, m.window_s[0]).value(nullptr, m.window_s[1]).end_array();
  j.begin_object("tracking");
  j.begin_object("rmse_m");
  for (int i = 0; i < 3; ++i) j.value(axes[i], m.rmse_m[i]);
  j.end_object().begin_object("max_m");
  for (int i = 0; i < 3; ++i) j.value(axes[i], m.max_m[i]);
  j.end_object().begin_object("rmse_rad");
  for (int i = 0; i < 3; ++i) j.value(angles[i], m.rmse_rad[i]);
  j.end_object().end_object();
  j.begin_object("observer").begin_object("rmse");
  for (int i = 0; i < 6; ++i) j.value(channels[i], m.observer_rmse[i]);
  j.end_object().end_object();
  j.begin_object("effort").begin_object("tv_per_s");
  for (int i = 0; i < 4; ++i) j.value(inputs[i], m.tv_per_s[i]);
  j.end_object().value("saturation_fraction", m.saturation_fraction).end_object();
  j.value("verdict", m.verdict);
}

void make_directories(const std::string& path) {
  std::error_code ec;
  std::filesystem::create_directories(path, ec);
  if (ec) throw std::runtime_error("cannot create directory '" + path + "': " + ec.message());
}

std::string with_member(const std::string& object, const std::string& key, const std::string& value_json) {
  const size_t close = object.find_last_not_of(" \n\r\t");
  const size_t v0 = value_json.find_first_not_of(" \n\r\t");
  if (close == std::string::npos || close == 0 || object[close] != '}' || v0 == std::string::npos) return object;
  const size_t v1 = value_json.find_last_not_of(" \n\r\t");
  const size_t last = object.find_last_not_of(" \n\r\t", close - 1);
  const bool empty = object[last] == '{';
  return object.substr(0, last + 1) + (empty ? "\n" : ",\n") + "  \"" + key + "\": " +
         value_json.substr(v0, v1 - v0 + 1) + "\n" + object.substr(close);
}

std::string with_deployment(const std::string& summary, const std::string& run_dir) {
  std::ifstream dep{run_dir + "/deployment.json"};
  if (!dep) return summary;
  std::stringstream text;
  text << dep.rdbuf();
  return with_member(summary, "deployment", text.str());
}

void write_fleet(JsonWriter& j, const std::vector<FleetVehicle>& vehicles, const fleet::FleetSummary& s) {
  j.begin_object("fleet").value("vehicles", static_cast<long>(vehicles.size()));
  j.value("min_separation_m", s.min_separation_m);  // infinite (one vehicle): null
  if (!s.closest_first.empty())
    j.begin_object("closest").value("first", s.closest_first).value("second", s.closest_second).value("t_s", s.min_separation_t_s).end_object();
  j.value("formation_error_m", s.formation_error_m).value("formation_error_max_m", s.formation_error_max_m);
  if (s.time_to_assemble_s >= 0) j.value("time_to_assemble_s", s.time_to_assemble_s);
  else j.null_value("time_to_assemble_s");
  j.value("samples", s.samples);
  j.begin_array("separation_events");
  for (const fleet::SeparationEvent& e : s.events)
    j.begin_object().value("t_s", e.t_s).value("first", e.first).value("second", e.second).value("distance_m", e.distance_m).end_object();
  j.end_array();
  j.begin_array("held");
  for (const std::string& name : s.held) j.value(nullptr, name);
  j.end_array();
  j.begin_array("places");
  for (const FleetVehicle& v : vehicles) {
    j.begin_object().value("name", v.name);
    j.begin_array("offset_m").value(nullptr, v.offset_m[0]).value(nullptr, v.offset_m[1]).end_array();
    j.begin_array("start_m").value(nullptr, v.start_m[0]).value(nullptr, v.start_m[1]).end_array();
    j.end_object();
  }
  j.end_array().end_object();
}

std::string fleet_summary_json(const Profile& fp, const std::string& deployment, const std::string& verdict,
                               const fleet::FleetSummary& s, const std::vector<MetricsSummary>& vehicles) {
  JsonWriter j;
  j.begin_object().value("scenario", fp.scenario.name).value("controller", fp.controller.attitude)
      .value("deployment", deployment).value("verdict", verdict);
  write_fleet(j, fp.fleet.vehicles, s);
  j.begin_array("vehicles");
  for (size_t i = 0; i < vehicles.size() && i < fp.fleet.vehicles.size(); ++i) {
    const std::string& name = fp.fleet.vehicles[i].name;
    j.begin_object().value("name", name).value("seed", fp.seed + i).value("verdict", vehicles[i].verdict);
    j.begin_array("rmse_m");
    for (double v : vehicles[i].rmse_m) j.value(nullptr, v);
    j.end_array().value("summary", "vehicles/" + name + "/summary.json").end_object();
  }
  j.end_array().end_object();
  return j.str() + "\n";
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::trunc);
  if (!out) throw std::runtime_error("cannot write '" + path + "': " + std::strerror(errno));
  out << text;
  out.flush();
  if (!out) throw std::runtime_error("write failed for '" + path + "': " + std::strerror(errno));
}

void write_estimator(JsonWriter& j, const estimator::EstimatorSummary& e) {
  if (e.kind == "none") return;
  const auto& c = e.counters;
  j.begin_object("estimator").value("kind", e.kind);
  j.begin_object("rmse").value("position_m", e.rmse_position_m).value("velocity_mps", e.rmse_velocity_mps)
      .value("attitude_rad", e.rmse_attitude_rad);
  if (e.nees_samples > 0) j.value("gyro_bias_radps", e.rmse_gyro_bias_radps);  // the IMU's true bias: quadsim only
  j.end_object();
  // NEES needs the truth at the filter's horizon and the full covariance: quadsim has both.
  if (e.nees_samples > 0) j.value("nees_mean", e.nees_mean).value("nees_dof", 15).value("nees_samples", e.nees_samples);
  j.value("samples", e.samples);
  j.begin_object("mocap").value("fused", c.mocap_fused).value("gated", c.mocap_gated).value("forced", c.mocap_forced)
      .value("too_old", c.mocap_too_old).value("rejected", c.mocap_nonfinite).end_object();
  j.value("imu_rejected", c.imu_rejected).value("resets", c.resets);
  j.end_object();
}

std::map<std::string, std::string> run_metadata(const Profile& p, const std::string& mode) {
  return {{"scenario", p.scenario.name}, {"controller", p.controller.attitude}, {"form", p.controller.form},
          {"mode", mode}, {"profile", profile_to_yaml(p)}};
}

}  // namespace quad::summary
