// quad-attitude: the attitude controller (law table + mixer) at
// rates.attitude_hz, triggered by each measurement (runtime.trigger=input) or
// its timer; its input rule is the stage's (attitude_stage.hpp, shared with
// quadsim). Publishes rotor speeds and the achieved wrench on the exclusive
// actuator_cmd topic (strength runtime.ownership_strength) and on the SHARED
// diagnostic topic. Swaps laws on quad/control/select.
#include <spdlog/spdlog.h>

#include "attitude_stage.hpp"
#include "dds/control_link.hpp"
#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"

constexpr const char* kUsage =
    "Reads quad/sensors/measured_state, quad/position/attitude_setpoint and\n"
    "quad/observer/disturbance_estimate; publishes quad/attitude/actuator_cmd.\n"
    "Laws: stntsmc (eq. 24), ntsmc (eq. 17), pid; controller.attitude, controller.form.";

namespace quad::dds {

static int fly(Node& node, attitude::AttitudeStage& stage, const Profile& p) {
  auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState);
  auto& est_reader = node.input<DisturbanceEstimate>(topics::kDisturbanceEstimate);
  auto& sp_reader = node.input<AttitudeSetpoint>(topics::kAttitudeSetpoint, {}, [&] { return stage.rejected_setpoints().count(); });
  ControllerPort<ActuatorCmd, attitude::AttitudeController> port(
      node, "attitude", topics::kActuatorCmd, topics::kActuatorCmdDiag, p.rates.attitude_hz, stage.controller());
  PeriodicLoop& loop = node.make_loop(p.rates.attitude_hz);
  release_phased(loop, p, p.runtime.attitude_release_us);
  AttitudeSetpoint sp;
  DisturbanceEstimate est;
  auto process = [&](const MeasuredState& meas) {
    bool sp_fresh = false;
    const bool has_sp = sp_reader.latest(sp, &sp_fresh), has_est = est_reader.latest(est);
    const double sim = meas.hdr().sim_time();
    port.poll(sim, stage.ready());
    if (!(has_sp && has_est)) return;
    msgs::to_msg(stage.step(sim, msgs::rigid_state_of(meas), msgs::setpoint_of(sp), sp_fresh, msgs::estimate_of(est).tail<3>()),
                 &port.message());
    port.publish(sim, meas.source_stamp_ns());
    node.report(stage.events());
    node.set_sim_time(sim);
  };
  spdlog::info("waiting for {}, {}, {}", topics::kMeasuredState.name, topics::kAttitudeSetpoint.name,
               topics::kDisturbanceEstimate.name);
  node.start();
  run_chain(loop, p.runtime.lockstep ? std::string("input") : p.runtime.trigger, meas_reader, process);
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kAttitude{"attitude", kUsage, quad::dds::run_stage<quad::attitude::AttitudeStage, quad::dds::fly>};
