// quad-attitude: the attitude controller (law table + mixer) at
// rates.attitude_hz, triggered by each measurement (runtime.trigger=input) or
// its timer. Publishes rotor speeds and the achieved wrench on the exclusive
// actuator_cmd topic (strength runtime.ownership_strength) and on the SHARED
// diagnostic topic. Swaps laws on quad/control/select.
#include <spdlog/spdlog.h>

#include <atomic>

#include "attitude_laws.hpp"
#include "dds/control_link.hpp"
#include "dds/node.hpp"
#include "msgs/convert.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-attitude",
      "Reads measured_state, attitude_setpoint and disturbance_estimate; publishes actuator_cmd.\n"
      "Laws: stntsmc (eq. 24), ntsmc (eq. 17), pid; controller.attitude, controller.form.");
  return run_guarded([&]() -> int {
    Node node("attitude", opts);
    const Profile& p = node.profile();
    attitude::AttitudeController ctrl;
    ctrl.configure(p);
    auto meas_reader = node.runtime().make_reader<MeasuredState>(topics::kMeasuredState);
    auto sp_reader = node.runtime().make_reader<AttitudeSetpoint>(topics::kAttitudeSetpoint);
    auto est_reader = node.runtime().make_reader<DisturbanceEstimate>(topics::kDisturbanceEstimate);
    auto cmd_writer = node.runtime().make_writer<ActuatorCmd>(topics::kActuatorCmd, {p.runtime.ownership_strength});
    auto diag_writer = node.runtime().make_writer<ActuatorCmd>(topics::kActuatorCmdDiag);
    node.add_input(meas_reader.get());
    std::atomic<uint64_t> rejected_setpoints{0};
    node.add_input(sp_reader.get(), [&rejected_setpoints] { return rejected_setpoints.load(); });
    node.add_input(est_reader.get());
    node.add_output(cmd_writer.get());
    uint32_t strength = static_cast<uint32_t>(p.runtime.ownership_strength);
    StandbyGrace grace = node.standby_grace(strength);

    ControlLink link(node, "attitude", [&](const ControlSelect& req, std::string* reason) {
      return apply_select(ctrl, "gains.attitude.", req, *cmd_writer, strength, reason);
    });

    StepInterval interval(1.0 / p.rates.attitude_hz, 20.0);
    RateDivider diag_rate(p.rates.attitude_hz, p.rates.diag_hz);
    RateDivider status_rate(p.rates.attitude_hz, 10.0);
    PeriodicLoop loop(p.rates.attitude_hz);
    release_phased(loop, p, p.runtime.attitude_release_us);
    node.set_loop(&loop);
    AttitudeSetpoint sp;
    DisturbanceEstimate est;
    ActuatorCmd out;
    out.instance(node.instance());
    bool ready = false;
    uint64_t rejected_reported = 0;  // one event per run of rejected setpoints
    attitude::SetpointUse setpoint_use = attitude::SetpointUse::kSetpoint;
    auto process = [&](const MeasuredState& meas) {
      const bool has_meas = true;
      bool sp_fresh = false;
      const bool has_sp = sp_reader->latest(sp, &sp_fresh), has_est = est_reader->latest(est);
      const double sim = meas.hdr().sim_time();
      link.poll(sim);
      if (status_rate.tick()) {
        link.set_state(ctrl.active_law(), to_string(ctrl.form()), strength, ready);
        link.publish(sim);
      }
      if (!(has_meas && has_sp && has_est)) return;
      if (!ready) {
        spdlog::info("inputs complete: {} ({}) active, strength {}", ctrl.active_law(), to_string(ctrl.form()), strength);
        ready = true;
      }
      attitude::AttitudeInput in;
      in.measured = msgs::rigid_state_of(meas);
      in.setpoint = msgs::setpoint_of(sp);
      in.disturbance_hat = msgs::estimate_of(est).tail<3>();
      in.sim_time = sim;
      in.sigma_bar = sigma_bar_of(msgs::rotor_speeds_of(out));  // of the last command, as quadsim
      const attitude::AttitudeOutput o = ctrl.step(in, interval.next(sim));
      if (o.setpoint_rejected && sp_fresh && rejected_setpoints.fetch_add(1) == rejected_reported) {
        node.events().push(sim, "rejected attitude_setpoint (non-finite or beyond the limits)");
      }
      if (!o.setpoint_rejected && sp_fresh) rejected_reported = rejected_setpoints.load();
      if (o.setpoint_use != setpoint_use) {
        char text[80];
        std::snprintf(text, sizeof text, "flying %s", attitude::to_string(o.setpoint_use));
        node.events().push(sim, text);
        setpoint_use = o.setpoint_use;
      }
      msgs::to_msg(o, &out);
      out.source_stamp_ns(meas.source_stamp_ns());
      out.law(ctrl.active_law());
      if (!grace.holding(monotonic_ns, strength)) cmd_writer->publish(out, sim);
      if (diag_rate.tick()) diag_writer->publish(out, sim);
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {}, {}, {}", topics::kMeasuredState.name, topics::kAttitudeSetpoint.name,
                 topics::kDisturbanceEstimate.name);
    node.start();
    run_chain(loop, p.runtime.trigger, *meas_reader, process);
    node.finish();
    node.runtime().destroy(meas_reader);
    node.runtime().destroy(sp_reader);
    node.runtime().destroy(est_reader);
    node.runtime().destroy(cmd_writer);
    node.runtime().destroy(diag_writer);
    return 0;
  });
}
