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
#include "msgs/convert.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  return run_stage_node<attitude::AttitudeStage>(argc, argv, "attitude",
      "Reads measured_state, attitude_setpoint and disturbance_estimate; publishes actuator_cmd.\n"
      "Laws: stntsmc (eq. 24), ntsmc (eq. 17), pid; controller.attitude, controller.form.",
      [](Node& node, attitude::AttitudeStage& stage) -> int {
    const Profile& p = node.profile();
    auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState);
    auto& sp_reader = node.input<AttitudeSetpoint>(topics::kAttitudeSetpoint, {}, [&] { return stage.rejected_setpoints().count(); });
    auto& est_reader = node.input<DisturbanceEstimate>(topics::kDisturbanceEstimate);
    auto& cmd_writer = node.output<ActuatorCmd>(topics::kActuatorCmd, {p.runtime.ownership_strength});
    auto& diag_writer = node.output<ActuatorCmd>(topics::kActuatorCmdDiag, {}, false);
    uint32_t strength = static_cast<uint32_t>(p.runtime.ownership_strength);
    StandbyGrace grace = node.standby_grace(strength);
    Profile gains = p;  // the gains set in flight so far
    ControlLink link(node, "attitude", [&](const ControlSelect& req, std::string* reason) {
      return apply_select(stage.controller(), "gains.attitude.", req, cmd_writer, strength, gains, reason);
    });
    RateDivider diag_rate(p.rates.attitude_hz, p.rates.diag_hz), status_rate(p.rates.attitude_hz, 10.0);
    PeriodicLoop& loop = node.make_loop(p.rates.attitude_hz);
    release_phased(loop, p, p.runtime.attitude_release_us);
    AttitudeSetpoint sp;
    DisturbanceEstimate est;
    ActuatorCmd out;
    out.instance(node.instance());
    auto process = [&](const MeasuredState& meas) {
      bool sp_fresh = false;
      const bool has_sp = sp_reader.latest(sp, &sp_fresh), has_est = est_reader.latest(est);
      const double sim = meas.hdr().sim_time();
      link.poll(sim);
      if (status_rate.tick()) link.publish_state(sim, stage.controller(), strength, stage.ready());
      if (!(has_sp && has_est)) return;
      const auto& o = stage.step(sim, msgs::rigid_state_of(meas), msgs::setpoint_of(sp), sp_fresh,
                                 msgs::estimate_of(est).tail<3>());
      msgs::to_msg(o, &out);
      out.source_stamp_ns(meas.source_stamp_ns());
      out.law(stage.controller().active_law());
      if (!grace.holding(monotonic_ns, strength)) cmd_writer.publish(out, sim);
      if (diag_rate.tick()) diag_writer.publish(out, sim);
      node.report(stage.events());
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {}, {}, {}", topics::kMeasuredState.name, topics::kAttitudeSetpoint.name,
                 topics::kDisturbanceEstimate.name);
    node.start();
    run_chain(loop, p.runtime.trigger, meas_reader, process);
    node.finish();
    return 0;
  });
}
