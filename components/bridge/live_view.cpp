#include "live_view.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

namespace quad::bridge {

using nlohmann::json;

namespace {
template <size_t N, typename A> std::array<double, N> copy(const A& a) {
  std::array<double, N> out{};
  for (size_t i = 0; i < N; ++i) out[i] = a[i];
  return out;
}
json finite(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
template <size_t N> json finite(const std::array<double, N>& a) {
  json out = json::array();
  for (double v : a) out.push_back(finite(v));
  return out;
}
}  // namespace

void LiveView::on(const ::quad::TrueState& s) {
  has_state_ = true;
  sim_time_ = s.hdr().sim_time();
  position_ = copy<3>(s.position());
  velocity_ = copy<3>(s.velocity());
  attitude_ = copy<3>(s.attitude());
  rotor_speed_ = copy<4>(s.rotor_speed());
  failsafe_ = s.failsafe();
  failsafe_events_ = s.failsafe_events();
}
void LiveView::on(const ::quad::Reference& r) { reference_ = copy<3>(r.position()); }
void LiveView::on(const ::quad::AttitudeSetpoint& s) { setpoint_ = copy<3>(s.attitude()); }

void LiveView::on(const ::quad::Health& h) {
  Component& c = components_[h.component_name().to_string() + "/" + h.instance().to_string()];
  c.rate_hz = h.rate_hz();
  c.deadline_misses = h.deadline_missed_gap();
  c.software_misses = h.deadline_missed_gap() - std::min(h.deadline_missed_gap(), h.deadline_missed_gap_machine());
  c.overruns = h.overruns();
  for (const auto& l : h.latency()) c.latency_p99_us[l.name().to_string()] = l.p99_us();
}

void LiveView::on(const ::quad::ControlStatus& s) {
  const std::string loop = s.controller().to_string();
  // The owner speaks for the loop: the strongest ready instance (a standby reports too).
  const std::string instance = s.instance().to_string();
  auto it = laws_.find(loop);
  const bool replace = it == laws_.end() || it->second.instance == instance ||
                       (s.ready() && (!it->second.ready || s.ownership_strength() > law_strength_[loop]));
  if (!replace) return;
  laws_[loop] = {s.active_law().to_string(), s.form().to_string(), instance, s.ready()};
  law_strength_[loop] = s.ownership_strength();
}

std::string LiveView::json(const BridgeFigures& bridge) const {
  nlohmann::json j = {{"sim_time", sim_time_},
                      {"position", finite(position_)},
                      {"velocity", finite(velocity_)},
                      {"reference", finite(reference_)},
                      {"attitude", finite(attitude_)},
                      {"attitude_setpoint", finite(setpoint_)},
                      {"rotor_speed", finite(rotor_speed_)},
                      {"failsafe", failsafe_},
                      {"failsafe_events", failsafe_events_}};
  nlohmann::json laws = nlohmann::json::object();
  for (const auto& [loop, l] : laws_) laws[loop] = {{"law", l.law}, {"form", l.form}, {"instance", l.instance}, {"ready", l.ready}};
  j["laws"] = laws;
  nlohmann::json comps = nlohmann::json::array();
  for (const auto& [name, c] : components_) {
    nlohmann::json lat = nlohmann::json::object();
    for (const auto& [topic, p99] : c.latency_p99_us) lat[topic] = finite(p99);
    comps.push_back({{"name", name}, {"rate_hz", finite(c.rate_hz)}, {"deadline_misses", c.deadline_misses},
                     {"software_misses", c.software_misses}, {"overruns", c.overruns}, {"latency_p99_us", lat}});
  }
  j["components"] = comps;
  j["bridge"] = {{"clients", bridge.clients}, {"sent", bridge.sent}, {"dropped", bridge.dropped}, {"cpu_percent", finite(bridge.cpu_percent)}};
  return j.dump();
}

const char* LiveView::schema() {
  return R"({"type":"object","title":"bridge/live","properties":{
"sim_time":{"type":"number","description":"plant time [s]"},
"position":{"type":"array","items":{"type":"number"},"description":"x, y, z [m]"},
"velocity":{"type":"array","items":{"type":"number"},"description":"[m/s]"},
"reference":{"type":"array","items":{"type":"number"},"description":"reference position [m]"},
"attitude":{"type":"array","items":{"type":"number"},"description":"phi, theta, psi [rad]"},
"attitude_setpoint":{"type":"array","items":{"type":"number"},"description":"phi_d, theta_d, psi_d [rad]"},
"rotor_speed":{"type":"array","items":{"type":"number"},"description":"actual w1..w4 [rad/s]"},
"failsafe":{"type":"integer","description":"0 normal, 1 holding, 2 descent, 3 motors off"},
"failsafe_events":{"type":"integer"},
"laws":{"type":"object","description":"per loop: law, form, instance, ready"},
"components":{"type":"array","description":"per component: rate_hz, deadline_misses, software_misses, overruns, latency_p99_us per input"},
"bridge":{"type":"object","description":"clients, sent, dropped, cpu_percent"}}})";
}

}  // namespace quad::bridge
