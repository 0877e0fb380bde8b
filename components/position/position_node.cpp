// quad-position: the position controller (law table + eq. 5 + command filter)
// at rates.position_hz on its own timer. Publishes the attitude setpoint on the
// exclusive topic (strength runtime.ownership_strength) and the SHARED
// diagnostic topic. Swaps laws on quad/control/select.
#include <spdlog/spdlog.h>

#include "dds/control_link.hpp"
#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "position_laws.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-position",
      "Reads measured_state, reference and disturbance_estimate; publishes attitude_setpoint.\n"
      "Laws: stntsmc (eq. 24), ntsmc (eq. 18), pid; controller.position, controller.form.");
  return run_guarded([&]() -> int {
    Node node("position", opts);
    const Profile& p = node.profile();
    position::PositionController ctrl;
    ctrl.configure(p);
    // One plant tick in 5 of the 1 kHz streams, filtered at their writers, and
    // a step on each arrival (runtime.decimate; else every sample, a timer).
    const ReaderOptions decimation = decimated_for(p, p.rates.position_hz, p.runtime.position_phase_ticks);
    auto meas_reader = node.runtime().make_reader<MeasuredState>(topics::kMeasuredState, decimation);
    auto ref_reader = node.runtime().make_reader<Reference>(topics::kReference);
    auto est_reader = node.runtime().make_reader<DisturbanceEstimate>(topics::kDisturbanceEstimate, decimation);
    auto sp_writer = node.runtime().make_writer<AttitudeSetpoint>(topics::kAttitudeSetpoint, {p.runtime.ownership_strength});
    auto diag_writer = node.runtime().make_writer<AttitudeSetpoint>(topics::kAttitudeSetpointDiag);
    node.add_input(meas_reader.get());
    std::atomic<uint64_t> rejected_refs{0};
    node.add_input(ref_reader.get(), [&rejected_refs] { return rejected_refs.load(); });
    node.add_input(est_reader.get());
    node.add_output(sp_writer.get());
    uint32_t strength = static_cast<uint32_t>(p.runtime.ownership_strength);
    StandbyGrace grace = node.standby_grace(strength);

    ControlLink link(node, "position", [&](const ControlSelect& req, std::string* reason) {
      return apply_select(ctrl, "gains.position.", req, *sp_writer, strength, reason);
    });

    StepInterval interval(1.0 / p.rates.position_hz, 4.0);
    RateDivider diag_rate(p.rates.position_hz, p.rates.diag_hz);
    RateDivider status_rate(p.rates.position_hz, 10.0);
    PeriodicLoop loop(p.rates.position_hz);
    apply_release_waits(loop, p.runtime.position_spin_us, p.runtime.position_input_wake_us, "position");
    node.set_loop(&loop);
    MeasuredState meas;
    Reference ref, ref_in;
    bool has_ref = false;
    uint64_t rejected_reported = 0;  // one event per run of rejected references
    DisturbanceEstimate est;
    AttitudeSetpoint out;
    out.instance(node.instance());
    bool ready = false;
    uint64_t recoveries_reported = 0;
    spdlog::info("waiting for {}, {}, {}", topics::kMeasuredState.name, topics::kReference.name, topics::kDisturbanceEstimate.name);
    node.start();
    auto tick = [&](int64_t) -> int {
      bool fresh = false;
      const bool has_meas = meas_reader->latest(meas, &fresh), has_est = est_reader->latest(est);
      const double sim = meas.hdr().sim_time();
      // A reference older than the one in use is stale (a writer without the
      // plant's clock, a replay): keep the newer one.
      if (ref_reader->latest(ref_in)) {
        if (!has_ref || ref_in.hdr().sim_time() >= ref.hdr().sim_time()) {
          ref = ref_in;
          has_ref = true;
          rejected_reported = rejected_refs.load();
        } else if (rejected_refs.fetch_add(1) == rejected_reported) {
          char text[96];
          std::snprintf(text, sizeof text, "rejected reference of t=%.3f (older than the one in use, t=%.3f)",
                        ref_in.hdr().sim_time(), ref.hdr().sim_time());
          node.events().push(sim, text);
        }
      }
      link.poll(sim);
      if (status_rate.tick()) {
        link.set_state(ctrl.active_law(), to_string(ctrl.form()), strength, ready);
        link.publish(sim);
      }
      if (!(has_meas && has_ref && has_est)) return 0;
      position::PositionInput in;
      in.measured = msgs::rigid_state_of(meas);
      in.reference = msgs::reference_of(ref);
      in.disturbance_hat = msgs::estimate_of(est).head<3>();
      in.sim_time = sim;
      if (!ready) {
        spdlog::info("inputs complete: {} ({}) active, strength {}", ctrl.active_law(), to_string(ctrl.form()), strength);
        ctrl.reset(in.measured);
        ready = true;
      }
      const position::PositionOutput o = ctrl.step(in, interval.next(sim));
      if (ctrl.governor().recoveries() > recoveries_reported) {  // docs/fault-tolerance.md#failsafe: the reference governor
        recoveries_reported = ctrl.governor().recoveries();
        char text[96];
        std::snprintf(text, sizeof text, "recovery: closing on the reference from %.2f m",
                      (in.reference.position - in.measured.position).norm());
        node.events().push(sim, text);
      }
      msgs::to_msg(o, &out);
      out.source_stamp_ns(meas.source_stamp_ns());
      out.law(ctrl.active_law());
      if (!grace.holding(monotonic_ns, strength)) sp_writer->publish(out, sim);
      if (diag_rate.tick()) diag_writer->publish(out, sim);
      node.set_sim_time(sim);
      return fresh ? 1 : 0;
    };
    run_on_input_or_timer(loop, p, decimation, *meas_reader, tick);
    node.finish();
    node.runtime().destroy(meas_reader);
    node.runtime().destroy(ref_reader);
    node.runtime().destroy(est_reader);
    node.runtime().destroy(sp_writer);
    node.runtime().destroy(diag_writer);
    return 0;
  });
}
