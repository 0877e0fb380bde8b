// quad-sensors: IMU and full-state measurement emulation at rates.sensors_hz.
// Triggered by each true_state sample (runtime.trigger=input, default) or by
// its own timer; carries the true_state stamp on for the e2e latency. With
// estimator.kind ekf it publishes the motion capture instead of the full
// state: quad-estimator makes measured_state from the IMU and the poses.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "sensors.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-sensors",
      "Reads quad/plant/true_state, adds noise, bias and rate (sensors.*), publishes\n"
      "quad/sensors/measured_state and quad/sensors/imu (estimator.kind ekf: quad/sensors/imu\n"
      "and the motion capture quad/sensors/mocap, estimator.mocap_*).");
  return run_guarded([&]() -> int {
    Node node("sensors", opts);
    const Profile& p = node.profile();
    auto truth_reader = node.runtime().make_reader<TrueState>(topics::kTrueState);
    // One writer of measured_state: this node, or the estimator.
    const bool estimated = p.estimator.kind == "ekf";
    auto meas_writer = estimated ? nullptr : node.runtime().make_writer<MeasuredState>(topics::kMeasuredState);
    auto mocap_writer = estimated ? node.runtime().make_writer<MocapPose>(topics::kMocap) : nullptr;
    auto imu_writer = node.runtime().make_writer<Imu>(topics::kImu);
    node.add_input(truth_reader.get());
    if (meas_writer) node.add_output(meas_writer.get());
    if (mocap_writer) node.add_output(mocap_writer.get());
    node.add_output(imu_writer.get());
    sensors::SensorModel model;
    model.configure(p.sensors, p.vehicle.g, p.seed);
    sensors::MocapSensor mocap;  // quadsim's model and stream (sensors/mocap.hpp)
    mocap.configure(p.estimator, p.seed);
    MocapPose pose;
    const double dt = 1.0 / p.rates.sensors_hz;
    PeriodicLoop loop(p.rates.sensors_hz);
    release_phased(loop, p, p.runtime.sensors_release_us);
    node.set_loop(&loop);
    MeasuredState meas;
    Imu imu;
    bool announced = false;
    // One measurement per plant sample.
    auto process = [&](const TrueState& truth) {
      if (!announced) { spdlog::info("true_state arriving: publishing measurements"); announced = true; }
      const double sim = truth.hdr().sim_time();
      const auto m = model.sample(msgs::rigid_state_of(truth), msgs::vector_of<3>(truth.acceleration()), dt);
      if (meas_writer) {
        msgs::to_msg(m, &meas);
        meas.source_stamp_ns(truth.hdr().stamp_ns());
        meas_writer->publish(meas, sim);
      } else {
        // A pose is published when it arrives: its latency after the moment it measures.
        mocap.step(sim, msgs::rigid_state_of(truth));
        sensors::MocapSample s;
        while (mocap.deliver(sim, &s)) {
          msgs::to_msg(s, &pose);
          mocap_writer->publish(pose, sim);
        }
      }
      msgs::to_msg(m, &imu);
      imu.source_stamp_ns(truth.hdr().stamp_ns());
      imu_writer->publish(imu, sim);
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {}", topics::kTrueState.name);
    node.start();
    run_chain(loop, p.runtime.trigger, *truth_reader, process);  // input: one measurement per plant sample
    node.finish();
    node.runtime().destroy(truth_reader);
    if (meas_writer) node.runtime().destroy(meas_writer);
    if (mocap_writer) node.runtime().destroy(mocap_writer);
    node.runtime().destroy(imu_writer);
    return 0;
  });
}
