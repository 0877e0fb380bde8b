// quad-position: the position controller (law table + eq. 5 + command filter)
// at rates.position_hz on its own timer; its input rule is the stage's
// (position_stage.hpp, shared with quadsim). Publishes the attitude setpoint
// on the exclusive topic (strength runtime.ownership_strength) and the SHARED
// diagnostic topic. Swaps laws on quad/control/select.
#include <spdlog/spdlog.h>

#include "dds/control_link.hpp"
#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "position_stage.hpp"

constexpr const char* kUsage =
    "Reads measured_state, reference and disturbance_estimate; publishes attitude_setpoint.\n"
    "Laws: stntsmc (eq. 24), ntsmc (eq. 18), pid; controller.position, controller.form.";

namespace quad::dds {

static int fly(Node& node, position::PositionStage& stage, const Profile& p) {
  // One plant tick in 5 of the 1 kHz streams, filtered at their writers, and
  // a step on each arrival (runtime.decimate; else every sample, a timer);
  // runtime.lockstep: every sample, a step per measurement that arrives.
  const bool lockstep = p.runtime.lockstep;
  const ReaderOptions decimation = lockstep ? ReaderOptions{} : decimated_for(p, p.rates.position_hz, p.runtime.position_phase_ticks);
  auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState, decimation);
  auto& ref_reader = node.input<Reference>(topics::kReference, {}, [&] { return stage.rejected_references().count(); });
  auto& est_reader = node.input<DisturbanceEstimate>(topics::kDisturbanceEstimate, decimation);
  ControllerPort<AttitudeSetpoint, position::PositionController> port(
      node, "position", topics::kAttitudeSetpoint, topics::kAttitudeSetpointDiag, p.rates.position_hz, stage.controller());
  PeriodicLoop& loop = node.make_loop(p.rates.position_hz);
  apply_release_waits(loop, p.runtime.position_spin_us, p.runtime.position_input_wake_us, "position");
  MeasuredState meas;
  Reference ref;
  DisturbanceEstimate est;
  spdlog::info("waiting for {}, {}, {}", topics::kMeasuredState.name, topics::kReference.name, topics::kDisturbanceEstimate.name);
  node.start();
  auto tick = [&](int64_t) -> int {
    bool fresh = false;
    const bool has_meas = meas_reader.latest(meas, &fresh), has_est = est_reader.latest(est);
    const double sim = meas.hdr().sim_time();
    if (ref_reader.latest(ref)) stage.offer_reference(sim, msgs::reference_of(ref));
    node.report(stage.events());
    port.poll(sim, stage.ready());
    if (!(has_meas && has_est && stage.has_reference()) || (lockstep && !fresh)) return 0;
    msgs::to_msg(stage.step(sim, msgs::rigid_state_of(meas), msgs::estimate_of(est).head<3>()), &port.message());
    port.publish(sim, meas.source_stamp_ns());
    node.report(stage.events());
    node.set_sim_time(sim);
    return fresh ? 1 : 0;
  };
  if (lockstep) run_on_each_input(loop, meas_reader, tick);
  else run_on_input_or_timer(loop, p, decimation, meas_reader, tick);
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kPosition{"position", kUsage, quad::dds::run_stage<quad::position::PositionStage, quad::dds::fly>};
