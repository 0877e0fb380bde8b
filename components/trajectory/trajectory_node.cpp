// quad-trajectory: the mission source. Samples the scenario's reference at
// rates.trajectory_hz on the plant's clock (sim_time of measured_state).
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "trajectory.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-trajectory",
      "Publishes quad/trajectory/reference for scenario.name (hover, square, figure8, waypoints).");
  return run_guarded([&]() -> int {
    Node node("trajectory", opts);
    const Profile& p = node.profile();
    trajectory::Trajectory traj;
    try {
      traj.configure(p.scenario);
    } catch (const std::invalid_argument& e) {
      spdlog::error("{}", e.what());
      return 2;
    }
    // The plant's clock from one tick in 10 of measured_state, filtered at the
    // writer, a reference on each arrival (runtime.decimate; else a timer).
    const ReaderOptions decimation = decimated_for(p, p.rates.trajectory_hz, p.runtime.trajectory_phase_ticks);
    auto meas_reader = node.runtime().make_reader<MeasuredState>(topics::kMeasuredState, decimation);
    auto ref_writer = node.runtime().make_writer<Reference>(topics::kReference);
    node.add_input(meas_reader.get());
    node.add_output(ref_writer.get());
    PeriodicLoop loop(p.rates.trajectory_hz);
    apply_release_waits(loop, p.runtime.trajectory_spin_us, p.runtime.trajectory_input_wake_us, "trajectory");
    node.set_loop(&loop);
    MeasuredState meas;
    Reference out;
    node.start();
    spdlog::info("scenario {}: waiting for {} (the plant's clock)", p.scenario.name, topics::kMeasuredState.name);
    auto tick = [&](int64_t) -> int {
      // Nothing before the plant's clock: a restarted trajectory would otherwise
      // publish the mission's t = 0 (the ground, 5 m below a hover) until
      // discovery delivered measured_state, and a position controller that had
      // only that to go on flew the vehicle to it.
      bool fresh = false;
      if (!meas_reader->latest(meas, &fresh)) return 0;
      const double sim = meas.hdr().sim_time();
      const ReferenceData r = traj.sample(sim);
      msgs::to_msg(r, &out);
      ref_writer->publish(out, sim);
      node.set_sim_time(sim);
      return fresh ? 1 : 0;
    };
    run_on_input_or_timer(loop, p, decimation, *meas_reader, tick);
    node.finish();
    node.runtime().destroy(meas_reader);
    node.runtime().destroy(ref_writer);
    return 0;
  });
}
