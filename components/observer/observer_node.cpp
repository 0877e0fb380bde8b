// quad-observer: the disturbance observer, eq. (6), on the measured state and
// the wrench the mixer achieved (actuator_cmd). Runs on each measurement
// (runtime.trigger=input) or on its timer. Holds reset until the plant's clock
// moves (before take-off the ground reaction would look like a disturbance).
#include <spdlog/spdlog.h>

#include <atomic>

#include "common/command_check.hpp"
#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "disturbance_observer.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-observer",
      "Reads quad/sensors/measured_state and quad/attitude/actuator_cmd, publishes\n"
      "quad/observer/disturbance_estimate (Delta-hat for x, y, z, phi, theta, psi).");
  return run_guarded([&]() -> int {
    Node node("observer", opts);
    const Profile& p = node.profile();
    auto meas_reader = node.runtime().make_reader<MeasuredState>(topics::kMeasuredState);
    auto cmd_reader = node.runtime().make_reader<ActuatorCmd>(topics::kActuatorCmd);
    auto est_writer = node.runtime().make_writer<DisturbanceEstimate>(topics::kDisturbanceEstimate);
    node.add_input(meas_reader.get());
    std::atomic<uint64_t> rejected_cmds{0};
    node.add_input(cmd_reader.get(), [&rejected_cmds] { return rejected_cmds.load(); });
    node.add_output(est_writer.get());
    observer::DisturbanceObserver dob;
    ObserverParams op = p.observer;
    if (p.controller.form == "paper") op.output_lpf_hz = 0.0;  // the law as printed: no filtering
    dob.configure(p.vehicle, op);
    StepInterval interval(1.0 / p.rates.observer_hz, 20.0);
    PeriodicLoop loop(p.rates.observer_hz);
    node.set_loop(&loop);
    ActuatorCmd cmd, valid_cmd;
    DisturbanceEstimate out;
    bool running = false, has_valid = false;
    double valid_cmd_sim = 0.0;  // sim time of the newest valid command
    uint64_t rejected_reported = 0;
    auto process = [&](const MeasuredState& meas) {
      const double sim = meas.hdr().sim_time();
      bool fresh = false;
      if (cmd_reader->latest(cmd, &fresh) && fresh) {
        if (check_rotor_speeds(p.vehicle, msgs::rotor_speeds_of(cmd)) == CommandFault::kNone &&
            msgs::achieved_wrench_of(cmd).allFinite()) {
          valid_cmd = cmd;
          has_valid = true;
          valid_cmd_sim = sim;
          rejected_reported = rejected_cmds.load();
        } else if (rejected_cmds.fetch_add(1) == rejected_reported) {
          node.events().push(sim, "rejected actuator_cmd (non-finite or out-of-range rotor speeds)");
        }
      }
      // Without a valid command for the plant's command timeout the applied
      // wrench is unknown (the plant's failsafe flies): hold the estimate.
      const bool has_cmd = has_valid && (sim - valid_cmd_sim) * 1e3 <= p.failsafe.cmd_timeout_ms;
      const RigidState measured = msgs::rigid_state_of(meas);
      if (has_cmd && sim > interval.last()) {
        if (!running) { spdlog::info("plant clock running: observer active"); running = true; }
        observer::ObserverInput in;
        in.measured = measured;
        in.applied_wrench = msgs::achieved_wrench_of(valid_cmd);
        in.sigma_bar = sigma_bar_of(msgs::rotor_speeds_of(valid_cmd));
        dob.step(in, interval.next(sim));
      } else {
        if (sim <= 0.0) dob.reset();
        else if (has_valid) dob.hold(measured);  // flying, no valid command live: hold, keep the state in step
        interval.note(sim);
      }
      msgs::to_msg(dob.estimate(), &out);
      out.source_stamp_ns(meas.source_stamp_ns());
      est_writer->publish(out, sim);
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {} and {}", topics::kMeasuredState.name, topics::kActuatorCmd.name);
    node.start();
    run_chain(loop, p.runtime.trigger, *meas_reader, process);  // input: every measurement is one exact DO interval
    node.finish();
    node.runtime().destroy(meas_reader);
    node.runtime().destroy(cmd_reader);
    node.runtime().destroy(est_writer);
    return 0;
  });
}
