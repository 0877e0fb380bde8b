// quad-trajectory: the mission source. Samples the scenario's reference at
// rates.trajectory_hz on the plant's clock (sim_time of measured_state): the
// stage's rule (trajectory_stage.hpp, shared with quadsim).
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "trajectory_stage.hpp"

constexpr const char* kUsage =
    "Publishes quad/trajectory/reference for scenario.name (hover, square, figure8, waypoints).";

namespace quad::dds {

static int fly(Node& node, trajectory::TrajectoryStage& stage, const Profile& p) {
  // The plant's clock from one tick in 10 of measured_state, filtered at the
  // writer, a reference on each arrival (runtime.decimate; else a timer).
  const ReaderOptions decimation = decimated_for(p, p.rates.trajectory_hz, p.runtime.trajectory_phase_ticks);
  auto& meas_reader = node.input<MeasuredState>(topics::kMeasuredState, decimation);
  auto& ref_writer = node.output<Reference>(topics::kReference);
  PeriodicLoop& loop = node.make_loop(p.rates.trajectory_hz);
  apply_release_waits(loop, p.runtime.trajectory_spin_us, p.runtime.trajectory_input_wake_us, "trajectory");
  MeasuredState meas;
  Reference out;
  node.start();
  spdlog::info("scenario {}: waiting for {} (the plant's clock)", p.scenario.name, topics::kMeasuredState.name);
  auto tick = [&](int64_t) -> int {
    bool fresh = false;
    if (!meas_reader.latest(meas, &fresh)) return 0;  // nothing before the plant's clock
    const double sim = meas.hdr().sim_time();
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
