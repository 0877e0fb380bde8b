// quad-plant: motors + airframe in real time. The plant is the clock: it
// integrates eq. (1) at rates.plant_hz and stamps sim_time. The flight starts
// with the first actuator command; before it the vehicle rests on the ground.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "disturbance.hpp"
#include "failsafe.hpp"
#include "vehicle_model.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-plant",
      "Integrates the quadrotor (eq. 1, Table 1) with the scenario's disturbances and publishes\n"
      "quad/plant/true_state; applies quad/attitude/actuator_cmd; failsafe on command loss.");
  return run_guarded([&]() -> int {
    Node node("plant", opts);
    const Profile& p = node.profile();
    auto cmd_reader = node.runtime().make_reader<ActuatorCmd>(topics::kActuatorCmd);
    auto state_writer = node.runtime().make_writer<TrueState>(topics::kTrueState);
    node.add_input(cmd_reader.get());
    node.add_output(state_writer.get());

    plant::VehicleModel vehicle;
    vehicle.configure(p.vehicle, p.rates.plant_substeps);
    vehicle.reset(RigidState{});
    plant::Environment env;
    plant::configure_environment(p, &env);
    plant::DisturbanceProfile& disturbance = env.disturbance;
    plant::RandomDrag& drag = env.drag;
    plant::Failsafe failsafe;
    failsafe.configure(p.failsafe, p.vehicle);

    std::mutex e2e_mutex;
    LatencyHistogram e2e;  // sense -> actuate: command arrival - stamp of the true_state it came from
    node.add_measure("e2e_sense_to_actuate", [&] { std::lock_guard<std::mutex> l(e2e_mutex); return e2e.stats(); });

    PeriodicLoop loop(p.rates.plant_hz);
    // Catch up stalls of up to 5 ms (the loops tolerate that much actuation
    // latency); longer ones pause the clock: integrating them back to back
    // would fly the vehicle without its controllers for that long.
    loop.set_catch_up(static_cast<int>(0.005 * p.rates.plant_hz));
    node.set_loop(&loop);
    const double dt = 1.0 / p.rates.plant_hz;
    ActuatorCmd cmd;
    TrueState out;
    bool flying = false;
    std::string owner;          // instance whose commands the plant applies (EXCLUSIVE ownership)
    int64_t owner_last_ns = 0;  // arrival of the owner's last command
    double sim_time = 0.0;
    uint64_t ticks = 0;
    node.set_status_line([&] {
      char b[160];
      std::snprintf(b, sizeof b, "sim %.2f s, z %.3f m, failsafe %s (%lu entries), cmd deadline missed %llu", sim_time,
                    vehicle.state().position.z(), plant::to_string(failsafe.mode()), failsafe.entries(),
                    static_cast<unsigned long long>(cmd_reader->requested_deadline_missed()));
      return std::string(b);
    });
    spdlog::info("waiting for {} (the flight starts with the first command)", topics::kActuatorCmd.name);
    node.start();
    loop.run(g_stop, [&](int64_t) {
      bool fresh = false;
      if (cmd_reader->latest(cmd, &fresh) && fresh) {
        if (!flying) spdlog::info("first actuator command from '{}' ({}): flight starts", cmd.instance(), cmd.law());
        flying = true;
        const int64_t arrival = cmd_reader->last_arrival_ns();
        if (owner != cmd.instance().c_str()) {  // failover or promotion: a new owner's commands
          if (!owner.empty()) {
            char text[96];
            std::snprintf(text, sizeof text, "owner %s -> %s after %.1f ms", owner.c_str(), cmd.instance().c_str(),
                          (arrival - owner_last_ns) * 1e-6);
            node.events().push(sim_time, text);
          }
          owner = cmd.instance().c_str();
        }
        owner_last_ns = arrival;
        {  // arrival (taken by the listener) minus the true_state stamp the command came from
          std::lock_guard<std::mutex> l(e2e_mutex);
          e2e.add((cmd_reader->last_arrival_ns() - cmd.source_stamp_ns()) * 1e-3);
        }
      }
      if (flying) {
        bool changed = false;
        const auto mode = failsafe.update(sim_time, fresh, vehicle.on_ground(), &changed);
        if (changed) {
          char text[80];
          std::snprintf(text, sizeof text, "failsafe %s", plant::to_string(mode));
          node.events().push(sim_time, text);
        }
        Vector4 commanded, w;
        for (int i = 0; i < 4; ++i) commanded[i] = cmd.rotor_speed()[i];
        if (failsafe.rotor_command(mode, changed, commanded, vehicle.rotor_speed(), vehicle.state(), &w))
          vehicle.set_rotor_command(w);
        const Vector6 dist = disturbance.at(sim_time);
        const Vector6& k = drag.at(sim_time);
        vehicle.step(dt, dist, k);
        sim_time += dt;
        copy_into(out.disturbance(), dist);
        copy_into(out.drag(), k);
        copy_into(out.disturbance_lumped(), vehicle.lumped_disturbance(dist, k));
      }
      const RigidState& s = vehicle.state();
      copy_into(out.position(), s.position);
      copy_into(out.velocity(), s.velocity);
      copy_into(out.attitude(), s.attitude);
      copy_into(out.euler_rates(), s.euler_rates);
      copy_into(out.body_rates(), body_rates_from_euler(s.attitude, s.euler_rates));
      copy_into(out.acceleration(), vehicle.acceleration());
      copy_into(out.rotor_speed(), vehicle.rotor_speed());
      out.failsafe(static_cast<uint8_t>(failsafe.mode()));
      out.failsafe_events(failsafe.entries());
      state_writer->publish(out, sim_time);
      if ((++ticks & 63) == 0) node.set_sim_time(sim_time);
    });
    node.set_sim_time(sim_time);
    node.finish();
    spdlog::info("flight ended at sim time {:.3f} s, failsafe entries {}", sim_time, failsafe.entries());
    node.runtime().destroy(cmd_reader);
    node.runtime().destroy(state_writer);
    return 0;
  });
}
