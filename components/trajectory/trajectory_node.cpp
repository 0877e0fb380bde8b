// quad-trajectory: the mission source. Samples the scenario's reference at
// rates.trajectory_hz on the plant's clock (sim_time of measured_state): the
// stage's rule (trajectory_stage.hpp, shared with quadsim).
#include <spdlog/spdlog.h>

#include "dds/control_link.hpp"
#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "trajectory_stage.hpp"

constexpr const char* kUsage =
    "Publishes quad/trajectory/reference for scenario.name (hover, square, figure8, waypoints).\n"
    "Holds or resumes its mission on quad/control/select (target trajectory; quadctl trajectory hold|mission).";

namespace quad::dds {

static bool apply_mode(trajectory::TrajectoryStage& stage, double sim, const ::quad::ControlSelect& req, std::string* reason) {
  const std::string mode = req.law().to_string();
  if ((mode != "hold" && mode != "mission") || req.form().size() != 0 || !req.parameters().empty() || req.ownership_strength() != 0) {
    *reason = "the trajectory takes a mode: hold or mission";
    return false;
  }
  if (mode == "hold") {
    const bool changed = stage.hold(sim);
    const Vector3& at = stage.step(sim).position;
    char text[96];
    std::snprintf(text, sizeof text, "%s at (%.2f, %.2f, %.2f) m", changed ? "holding" : "already holding", at.x(), at.y(), at.z());
    *reason = text;
  } else {
    *reason = stage.resume(sim) ? "mission resumed" : "already on the mission";
  }
  return true;
}

static int fly(Node& node, trajectory::TrajectoryStage& stage, const Profile& p) {
  // The plant's clock from one tick in 10 of measured_state, filtered at the
  // writer, a reference on each arrival (runtime.decimate; else a timer).
  const ReaderOptions decimation = decimated_for(p, p.rates.trajectory_hz, p.runtime.trajectory_phase_ticks);
  auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState, decimation);
  auto& ref_writer = node.output<Reference>(topics::kReference);
  PeriodicLoop& loop = node.make_loop(p.rates.trajectory_hz);
  apply_release_waits(loop, p.runtime.trajectory_spin_us, p.runtime.trajectory_input_wake_us, "trajectory");
  // Its mode on quad/control/select, target "trajectory": law "hold" (the
  // separation failsafe's, or quadctl trajectory hold) or "mission".
  double now = 0.0;
  ControlLink link(node, "trajectory", [&](const ::quad::ControlSelect& req, std::string* reason) {
    return apply_mode(stage, now, req, reason);
  });
  // Its status with the mode it left (quad-fleet needs only the changes).
  RateDivider status_rate(p.rates.trajectory_hz, kTrajectoryStatusHz);
  MeasuredState meas;
  Reference out;
  node.start();
  spdlog::info("scenario {}: waiting for {} (the plant's clock)", p.scenario.name, topics::kMeasuredState.name);
  auto tick = [&](int64_t) -> int {
    bool fresh = false;
    if (!meas_reader.latest(meas, &fresh)) return 0;  // nothing before the plant's clock
    const double sim = meas.hdr().sim_time();
    now = sim;
    if (link.poll(sim) || status_rate.tick()) link.publish_mode(sim, stage.held() ? "hold" : "mission", true);
    msgs::to_msg(stage.step(sim), &out);
    ref_writer.publish(out, sim);
    node.set_sim_time(sim);
    return fresh ? 1 : 0;
  };
  run_on_input_or_timer(loop, p, decimation, meas_reader, tick);
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kTrajectory{"trajectory", kUsage, quad::dds::run_stage<quad::trajectory::TrajectoryStage, quad::dds::fly>};
