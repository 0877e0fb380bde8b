// The built-in page's channel "bridge/live" (JSON, docs/live-view.md): the
// flight's newest state, reference and setpoints, rotor speeds, failsafe,
// the active laws and every component's health, in one small message. Pure:
// fed decoded samples, asked for its JSON.
#pragma once
#include <array>
#include <cstdint>
#include <map>
#include <string>

#include "quad.h"

namespace quad::bridge {

struct BridgeFigures {  // quad-bridge's own, shown on the page
  int clients = 0;
  uint64_t sent = 0, dropped = 0;
  double cpu_percent = 0.0;  // of one core, over the last second
};

class LiveView {
 public:
  void on(const ::quad::TrueState& s);
  void on(const ::quad::Reference& r);
  void on(const ::quad::AttitudeSetpoint& s);
  void on(const ::quad::Health& h);
  void on(const ::quad::ControlStatus& s);
  bool has_state() const { return has_state_; }
  std::string json(const BridgeFigures& bridge) const;
  static const char* schema();  // its JSON Schema (the channel's advertisement)

 private:
  struct Component {
    double rate_hz = 0.0;
    uint64_t deadline_misses = 0, software_misses = 0, overruns = 0;
    std::map<std::string, double> latency_p99_us;  // per input topic
  };
  struct Law { std::string law, form, instance; bool ready = false; };
  bool has_state_ = false;
  double sim_time_ = 0.0;
  std::array<double, 3> position_{}, velocity_{}, attitude_{}, reference_{}, setpoint_{};
  std::array<double, 4> rotor_speed_{};
  int failsafe_ = 0;
  uint64_t failsafe_events_ = 0;
  std::map<std::string, Component> components_;  // "component/instance"
  std::map<std::string, Law> laws_;              // "attitude" | "position": the owner's (strongest ready) status
  std::map<std::string, uint32_t> law_strength_;
};

}  // namespace quad::bridge
