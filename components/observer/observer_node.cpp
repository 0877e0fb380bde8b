// quad-observer: the disturbance observer, eq. (6), on the measured state and
// the wrench the mixer achieved (actuator_cmd). Runs on each measurement
// (runtime.trigger=input) or on its timer; its input rule is the stage's
// (observer_stage.hpp, shared with quadsim).
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "observer_stage.hpp"

constexpr const char* kUsage =
    "Reads quad/sensors/measured_state and quad/attitude/actuator_cmd, publishes\n"
    "quad/observer/disturbance_estimate (Delta-hat for x, y, z, phi, theta, psi).";

namespace quad::dds {

static int fly(Node& node, observer::ObserverStage& stage, const Profile& p) {
  auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState);
  auto& cmd_reader = node.input<ActuatorCmd>(topics::kActuatorCmd, {}, [&] { return stage.rejected_commands().count(); });
  auto& est_writer = node.output<DisturbanceEstimate>(topics::kDisturbanceEstimate);
  PeriodicLoop& loop = node.make_loop(p.rates.observer_hz);
  release_phased(loop, p, p.runtime.observer_release_us);
  ActuatorCmd cmd;
  DisturbanceEstimate out;
  auto process = [&](const MeasuredState& meas) {
    const double sim = meas.hdr().sim_time();
    bool fresh = false;
    if (cmd_reader.latest(cmd, &fresh) && fresh)
      stage.offer_command(sim, msgs::rotor_speeds_of(cmd), msgs::achieved_wrench_of(cmd));
    msgs::to_msg(stage.step(sim, msgs::rigid_state_of(meas)), &out);
    out.source_stamp_ns(meas.source_stamp_ns());
    est_writer.publish(out, sim);
    node.report(stage.events());
    node.set_sim_time(sim);
  };
  spdlog::info("waiting for {} and {}", topics::kMeasuredState.name, topics::kActuatorCmd.name);
  node.start();
  run_chain(loop, p.runtime.trigger, meas_reader, process);  // input: every measurement is one exact DO interval
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kObserver{"observer", kUsage, quad::dds::run_stage<quad::observer::ObserverStage, quad::dds::fly>};
