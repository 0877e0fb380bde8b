// The plant's stage, one for quad-plant and quadsim: the plant (airframe,
// environment, command check, failsafe) plus what a tick reports: one event
// per run of rejected commands, each change of the failsafe's mode in flight,
// each change of the command's owner (failover, promotion). Pure: time is
// passed in; the node says what the machine did (a stall), quadsim nothing.
#pragma once
#include <cstring>

#include "../common/event_outbox.hpp"
#include "../common/silence_cause.hpp"
#include "plant.hpp"

namespace quad::plant {

class PlantStage {
 public:
  void configure(const Profile& p) {
    plant_.configure(p);
    dt_ = 1.0 / p.rates.plant_hz;
  }

  // The command that arrived this tick came from `instance` at arrival_ns
  // (the node's clock): a new owner is reported with the silence before it.
  void note_owner(double t, const char* instance, int64_t arrival_ns) {
    if (std::strncmp(owner_, instance, sizeof owner_ - 1) != 0) {
      if (owner_[0] != '\0')
        events_.push(t, "owner %s -> %s after %.1f ms", owner_, instance, (arrival_ns - owner_last_ns_) * 1e-6);
      std::snprintf(owner_, sizeof owner_, "%s", instance);
    }
    owner_last_ns_ = arrival_ns;
  }

  // This tick's command at plant time t (arrived: a new one came): applied,
  // or the failsafe's rotor speeds; `cause` says when the machine explains a
  // hold (the commands' silence).
  CommandResult command(double t, bool arrived, const Vector4& rotor_speed_rad_s, const char* from = "",
                        const SilenceCause* cause = nullptr) {
    const bool was_flying = plant_.flying();
    const CommandResult r = plant_.command(t, dt_, arrived, rotor_speed_rad_s);
    if (plant_.rejected_bursts() != bursts_reported_) {  // the first of a run of rejected commands
      bursts_reported_ = plant_.rejected_bursts();
      events_.push(t, "rejected actuator_cmd from '%s': %s (rotor speeds)", from, to_string(r.fault));
    }
    if (!was_flying && plant_.flying()) events_.notice(t, "first actuator command from '%s': flight starts", from);
    if (plant_.flying() && r.mode_changed) {
      double stall_ms = 0.0;
      if (r.mode == FailsafeMode::kHold && cause && cause->machine_stall_ms(&stall_ms))
        events_.push(t, "failsafe hold (machine stall %.0f ms)", stall_ms);
      else
        events_.push(t, "failsafe %s", to_string(r.mode));
    }
    return r;
  }

  EnvironmentSample environment(double t) { return plant_.environment(t); }
  void advance(const EnvironmentSample& env) { plant_.advance(env, dt_); }
  TruthSample truth(const EnvironmentSample& env) const { return plant_.truth(env); }
  const Plant& plant() const { return plant_; }
  double dt() const { return dt_; }
  EventOutbox& events() { return events_; }

 private:
  Plant plant_;
  double dt_ = 1e-3;
  char owner_[64] = {};
  int64_t owner_last_ns_ = 0;
  unsigned long bursts_reported_ = 0;
  EventOutbox events_;
};

}  // namespace quad::plant
