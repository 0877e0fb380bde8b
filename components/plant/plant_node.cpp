// quad-plant: motors + airframe in real time. The plant is the clock: it
// integrates eq. (1) at rates.plant_hz and stamps sim_time. The flight starts
// with the first actuator command; before it the vehicle rests on the ground.
// What a tick applies and reports is the stage's (plant_stage.hpp, shared with quadsim).
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "plant_stage.hpp"

constexpr const char* kUsage =
    "Integrates the quadrotor (eq. 1, Table 1) with the scenario's disturbances and publishes\n"
    "quad/plant/true_state; applies quad/attitude/actuator_cmd; failsafe on command loss.";

namespace quad::dds {

static int fly(Node& node, plant::PlantStage& stage, const Profile& p) {
  const plant::Plant& plant = stage.plant();
  auto& cmd_reader = node.input<ActuatorCmd>(topics::kActuatorCmd, {}, [&plant] { return uint64_t{plant.rejected()}; });
  auto& state_writer = node.output<TrueState>(topics::kTrueState);
  const MachineSilence<ActuatorCmd> silence(cmd_reader);  // a hold the machine explains says so
  PiMutex e2e_mutex;  // the loop adds, housekeeping reads (priority-inheriting: dds/pi_mutex.hpp)
  LatencyHistogram e2e;  // sense -> actuate: command arrival - stamp of the true_state it came from
  node.add_measure("e2e_sense_to_actuate", [&] { std::lock_guard<PiMutex> l(e2e_mutex); return e2e.stats(); });
  PeriodicLoop& loop = node.make_loop(p.rates.plant_hz);
  release_phased(loop, p, 0);  // the chain's reference phase
  // Catch up stalls of up to 5 ms (the loops tolerate that much actuation
  // latency); longer ones pause the clock: integrating them back to back
  // would fly the vehicle without its controllers for that long.
  constexpr double kCatchUpS = 0.005;
  loop.set_catch_up(static_cast<int>(kCatchUpS * p.rates.plant_hz));
  ActuatorCmd cmd;
  TrueState out;
  plant::EnvironmentSample env;  // of the last step (zero on the ground before the flight)
  double sim_time = 0.0;
  uint64_t ticks = 0;
  node.set_status_line([&] {
    char b[160];
    std::snprintf(b, sizeof b, "sim %.2f s, z %.3f m, failsafe %s (%lu entries, %lu bridged), cmd deadline missed %llu",
                  sim_time, plant.vehicle().state().position.z(), plant::to_string(plant.failsafe().mode()),
                  plant.failsafe().entries(), plant.failsafe().bridges(),
                  static_cast<unsigned long long>(cmd_reader.gap_deadline_missed()));
    return std::string(b);
  });
  spdlog::info("waiting for {} (the flight starts with the first command)", topics::kActuatorCmd.name);
  node.start();
  loop.run(g_stop, [&](int64_t) {
    bool fresh = false;
    if (cmd_reader.latest(cmd, &fresh) && fresh) {
      stage.note_owner(sim_time, cmd.instance().c_str(), cmd_reader.last_arrival_ns());
      std::lock_guard<PiMutex> l(e2e_mutex);  // arrival (taken by the listener) minus the true_state stamp it came from
      e2e.add((cmd_reader.last_arrival_ns() - cmd.source_stamp_ns()) * 1e-3);
    }
    loop.input_seen(fresh);  // its command's delivery starved: give way (docs/realtime.md#starved-inputs)
    stage.command(sim_time, fresh, msgs::rotor_speeds_of(cmd), cmd.instance().c_str(), &silence);
    if (plant.flying()) {
      env = stage.environment(sim_time);
      stage.advance(env);
      sim_time += stage.dt();
    }
    msgs::to_msg(stage.truth(env), &out);  // after the step: the state at the new sim_time
    state_writer.publish(out, sim_time);
    node.report(stage.events());
    if ((++ticks & 63) == 0) node.set_sim_time(sim_time);
  });
  node.set_sim_time(sim_time);
  spdlog::info("flight ended at sim time {:.3f} s, failsafe entries {}, silences bridged {}, rejected commands {}",
               sim_time, plant.failsafe().entries(), plant.failsafe().bridges(), plant.rejected());
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kPlant{"plant", kUsage, quad::dds::run_stage<quad::plant::PlantStage, quad::dds::fly>};
