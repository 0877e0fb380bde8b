// quad-sensors: IMU and full-state measurement emulation at rates.sensors_hz.
// Triggered by each true_state sample (runtime.trigger=input, default) or by
// its own timer; carries the true_state stamp on for the e2e latency. With
// estimator.kind ekf it publishes the motion capture instead of the full
// state: quad-estimator makes measured_state from the IMU and the poses.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "msgs/convert.hpp"
#include "sensors_stage.hpp"

constexpr const char* kUsage =
    "Reads quad/plant/true_state, adds noise, bias and rate (sensors.*), publishes\n"
    "quad/sensors/measured_state and quad/sensors/imu (estimator.kind ekf: quad/sensors/imu\n"
    "and the motion capture quad/sensors/mocap, estimator.mocap_*).";

namespace quad::dds {

static int fly(Node& node, sensors::SensorsStage& stage, const Profile& p) {
  auto& truth_reader = node.input<TrueState>(topics::kTrueState);
  auto* meas_writer = stage.estimated() ? nullptr : &node.output<MeasuredState>(topics::kMeasuredState);
  auto* mocap_writer = stage.estimated() ? &node.output<MocapPose>(topics::kMocap) : nullptr;
  auto& imu_writer = node.output<Imu>(topics::kImu);
  PeriodicLoop& loop = node.make_loop(p.rates.sensors_hz);
  release_phased(loop, p, p.runtime.sensors_release_us);
  MeasuredState meas;
  Imu imu;
  MocapPose pose;
  sensors::MocapSample s;
  auto process = [&](const TrueState& truth) {  // one measurement per plant sample
    const double sim = truth.hdr().sim_time();
    const auto& m = stage.step(sim, msgs::rigid_state_of(truth), msgs::vector_of<3>(truth.acceleration()));
    if (meas_writer) {
      msgs::to_msg(m, &meas);
      meas.source_stamp_ns(truth.hdr().stamp_ns());
      meas_writer->publish(meas, sim);
    }
    while (stage.next_pose(sim, &s)) {  // a pose is published when it arrives: its latency after the moment it measures
      msgs::to_msg(s, &pose);
      mocap_writer->publish(pose, sim);
    }
    msgs::to_msg(m, &imu);
    imu.source_stamp_ns(truth.hdr().stamp_ns());
    imu_writer.publish(imu, sim);
    node.set_sim_time(sim);
  };
  spdlog::info("waiting for {}", topics::kTrueState.name);
  node.start();
  run_chain(loop, p.runtime.trigger, truth_reader, process);
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kSensors{"sensors", kUsage, quad::dds::run_stage<quad::sensors::SensorsStage, quad::dds::fly>};
