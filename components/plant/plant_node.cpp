// quad-plant: motors + airframe in real time. The plant is the clock: it
// integrates eq. (1) at rates.plant_hz and stamps sim_time. The flight starts
// with the first actuator command; before it the vehicle rests on the ground.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "plant.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

// Tracks whose commands the plant applies (the reader's owner, docs/fault-tolerance.md#hot-standby) and reports every change of owner as an event.
class OwnerLog {
 public:
  void on_command(Node& node, double sim_time, const char* instance, int64_t arrival_ns) {
    if (owner_ != instance) {  // failover or promotion: a new owner's commands
      if (!owner_.empty()) {
        char text[96];
        std::snprintf(text, sizeof text, "owner %s -> %s after %.1f ms", owner_.c_str(), instance, (arrival_ns - last_ns_) * 1e-6);
        node.events().push(sim_time, text);
      }
      owner_ = instance;
    }
    last_ns_ = arrival_ns;
  }

 private:
  std::string owner_;
  int64_t last_ns_ = 0;  // arrival of the owner's last command
};

// The failsafe's new mode as an event. A hold the machine explains says so:
// the probe saw the machine stalled for all of the command silence but the
// command topic's deadline (cmd_deadline_ns), so that without the stall the
// silence would not even have been a deadline miss (docs/timing.md#attribution).
void report_mode(Node& node, double sim_time, plant::FailsafeMode mode, int64_t last_arrival_ns, int64_t cmd_deadline_ns) {
  char text[96];
  const int64_t now_ns = monotonic_ns();
  const int64_t silence_ns = now_ns - last_arrival_ns;
  if (mode == plant::FailsafeMode::kHold && last_arrival_ns > 0 &&
      process_stall_log().machine_caused(last_arrival_ns, now_ns, silence_ns - cmd_deadline_ns))
    std::snprintf(text, sizeof text, "failsafe hold (machine stall %.0f ms)",
                  process_stall_log().stalled_ns(last_arrival_ns, now_ns) * 1e-6);
  else
    std::snprintf(text, sizeof text, "failsafe %s", plant::to_string(mode));
  node.events().push(sim_time, text);
}

}  // namespace

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-plant",
      "Integrates the quadrotor (eq. 1, Table 1) with the scenario's disturbances and publishes\n"
      "quad/plant/true_state; applies quad/attitude/actuator_cmd; failsafe on command loss.");
  return run_guarded([&]() -> int {
    Node node("plant", opts);
    const Profile& p = node.profile();
    auto cmd_reader = node.runtime().make_reader<ActuatorCmd>(topics::kActuatorCmd);
    auto state_writer = node.runtime().make_writer<TrueState>(topics::kTrueState);

    plant::Plant plant;  // airframe, environment, command check and failsafe (shared with quadsim)
    plant.configure(p);
    const plant::VehicleModel& vehicle = plant.vehicle();
    const plant::Failsafe& failsafe = plant.failsafe();
    node.add_input(cmd_reader.get(), [&plant] { return static_cast<uint64_t>(plant.rejected()); });
    node.add_output(state_writer.get());

    PiMutex e2e_mutex;  // the loop adds, housekeeping reads (priority-inheriting: dds/pi_mutex.hpp)
    LatencyHistogram e2e;  // sense -> actuate: command arrival - stamp of the true_state it came from
    node.add_measure("e2e_sense_to_actuate", [&] { std::lock_guard<PiMutex> l(e2e_mutex); return e2e.stats(); });

    PeriodicLoop loop(p.rates.plant_hz);
    release_phased(loop, p, 0);  // the chain's reference phase
    // Catch up stalls of up to 5 ms (the loops tolerate that much actuation
    // latency); longer ones pause the clock: integrating them back to back
    // would fly the vehicle without its controllers for that long.
    loop.set_catch_up(static_cast<int>(0.005 * p.rates.plant_hz));
    node.set_loop(&loop);
    const double dt = 1.0 / p.rates.plant_hz;
    ActuatorCmd cmd;
    TrueState out;
    plant::EnvironmentSample env;  // of the last step (zero on the ground before the flight)
    unsigned long rejected_reported = 0;  // rejections already reported as an event
    OwnerLog owner;
    double sim_time = 0.0;
    uint64_t ticks = 0;
    node.set_status_line([&] {
      char b[160];
      std::snprintf(b, sizeof b, "sim %.2f s, z %.3f m, failsafe %s (%lu entries, %lu bridged), cmd deadline missed %llu",
                    sim_time, vehicle.state().position.z(), plant::to_string(failsafe.mode()), failsafe.entries(),
                    failsafe.bridges(),
                    static_cast<unsigned long long>(cmd_reader->gap_deadline_missed()));
      return std::string(b);
    });
    spdlog::info("waiting for {} (the flight starts with the first command)", topics::kActuatorCmd.name);
    node.start();
    loop.run(g_stop, [&](int64_t) {
      bool fresh = false;
      if (cmd_reader->latest(cmd, &fresh) && fresh) {
        if (!plant.flying() && plant.check(msgs::rotor_speeds_of(cmd)) == CommandFault::kNone)
          spdlog::info("first actuator command from '{}' ({}): flight starts", cmd.instance(), cmd.law());
        owner.on_command(node, sim_time, cmd.instance().c_str(), cmd_reader->last_arrival_ns());
        {  // arrival (taken by the listener) minus the true_state stamp the command came from
          std::lock_guard<PiMutex> l(e2e_mutex);
          e2e.add((cmd_reader->last_arrival_ns() - cmd.source_stamp_ns()) * 1e-3);
        }
      }
      loop.input_seen(fresh);  // its command's delivery starved: give way (docs/realtime.md#starved-inputs)
      const plant::CommandResult applied = plant.command(sim_time, dt, fresh, msgs::rotor_speeds_of(cmd));
      if (applied.fault != CommandFault::kNone && plant.rejected() == 1 + rejected_reported) {
        // One event per run of rejections (a bad writer at 1 kHz must not flood the log).
        char text[112];
        std::snprintf(text, sizeof text, "rejected actuator_cmd from '%s': %s (rotor speeds)", cmd.instance().c_str(),
                      to_string(applied.fault));
        node.events().push(sim_time, text);
      }
      if (applied.fault == CommandFault::kNone) rejected_reported = plant.rejected();
      if (plant.flying()) {
        if (applied.mode_changed)
          report_mode(node, sim_time, applied.mode, cmd_reader->last_arrival_ns(), cmd_reader->deadline_ns());
        env = plant.environment(sim_time);
        plant.advance(sim_time, dt);
        sim_time += dt;
      }
      msgs::to_msg(plant.truth(env), &out);  // after the step: the state at the new sim_time
      state_writer->publish(out, sim_time);
      if ((++ticks & 63) == 0) node.set_sim_time(sim_time);
    });
    node.set_sim_time(sim_time);
    node.finish();
    spdlog::info("flight ended at sim time {:.3f} s, failsafe entries {}, silences bridged {}, rejected commands {}",
                 sim_time, failsafe.entries(), failsafe.bridges(), plant.rejected());
    node.runtime().destroy(cmd_reader);
    node.runtime().destroy(state_writer);
    return 0;
  });
}
