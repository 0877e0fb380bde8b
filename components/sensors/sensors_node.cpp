// quad-sensors: IMU and full-state measurement emulation at rates.sensors_hz.
// Triggered by each true_state sample (runtime.trigger=input, default) or by
// its own timer; carries the true_state stamp on for the e2e latency.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "msgs/convert.hpp"
#include "sensors.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-sensors",
      "Reads quad/plant/true_state, adds noise, bias and rate (sensors.*), publishes\n"
      "quad/sensors/measured_state and quad/sensors/imu.");
  return run_guarded([&]() -> int {
    Node node("sensors", opts);
    const Profile& p = node.profile();
    auto truth_reader = node.runtime().make_reader<TrueState>(topics::kTrueState);
    auto meas_writer = node.runtime().make_writer<MeasuredState>(topics::kMeasuredState);
    auto imu_writer = node.runtime().make_writer<Imu>(topics::kImu);
    node.add_input(truth_reader.get());
    node.add_output(meas_writer.get());
    node.add_output(imu_writer.get());
    sensors::SensorModel model;
    model.configure(p.sensors, p.vehicle.g, p.seed);
    const double dt = 1.0 / p.rates.sensors_hz;
    PeriodicLoop loop(p.rates.sensors_hz);
    node.set_loop(&loop);
    MeasuredState meas;
    Imu imu;
    bool announced = false;
    // One measurement per plant sample.
    auto process = [&](const TrueState& truth) {
      if (!announced) { spdlog::info("true_state arriving: publishing measurements"); announced = true; }
      const double sim = truth.hdr().sim_time();
      const auto m = model.sample(msgs::rigid_state_of(truth), msgs::vector_of<3>(truth.acceleration()), dt);
      msgs::to_msg(m, &meas);
      meas.source_stamp_ns(truth.hdr().stamp_ns());
      meas_writer->publish(meas, sim);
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
    node.runtime().destroy(meas_writer);
    node.runtime().destroy(imu_writer);
    return 0;
  });
}
