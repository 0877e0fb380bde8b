// quad-estimator: the EKF (ekf.hpp) on quad/sensors/imu and the motion
// capture quad/sensors/mocap; publishes quad/sensors/measured_state (the same
// type the sensors publish without an estimator, so the controllers and the
// observer do not change) and quad/estimator/status. Runs on each IMU sample
// (runtime.trigger=input) or on its timer; its start rule is the stage's
// (estimator_stage.hpp, shared with quadsim). Started by deploy/up.sh when
// the profile says estimator.kind: ekf.
#include <spdlog/spdlog.h>

#include "dds/node.hpp"
#include "vehicle/nodes.hpp"
#include "estimator_stage.hpp"
#include "msgs/convert.hpp"

constexpr const char* kUsage =
    "Reads quad/sensors/imu and quad/sensors/mocap, runs the error-state EKF (estimator.*),\n"
    "publishes quad/sensors/measured_state and quad/estimator/status.";

namespace quad::dds {

static int fly(Node& node, estimator::EstimatorStage& stage, const Profile& p) {
  if (p.estimator.kind != "ekf") {
    spdlog::error("estimator.kind is '{}': the sensors publish measured_state themselves; nothing to do", p.estimator.kind);
    return 2;
  }
  const estimator::Ekf& ekf = stage.ekf();
  auto& imu_reader = node.input<Imu>(topics::kImu, {}, [&] { return stage.rejected_imu().count(); });
  auto& mocap_reader = node.input<MocapPose>(topics::kMocap, {}, [&] { return stage.rejected_mocap().count(); });
  auto& meas_writer = node.output<MeasuredState>(topics::kMeasuredState);
  auto& status_writer = node.output<EstimatorStatus>(topics::kEstimatorStatus);
  mocap_reader.enable_queue(64);  // every pose, not the newest only
  PeriodicLoop& loop = node.make_loop(p.rates.sensors_hz);
  release_phased(loop, p, p.runtime.observer_release_us);
  MeasuredState meas;
  EstimatorStatus status;
  constexpr double kStatusHz = 50.0;  // quad/estimator/status (the report's 3-sigma band)
  RateDivider status_rate(p.rates.sensors_hz, kStatusHz);
  node.set_status_line([&] {
    const estimator::EkfCounters& c = ekf.counters();
    char b[200];
    std::snprintf(b, sizeof b, "horizon %.2f s, mocap fused %lu gated %lu too old %lu, rejected imu %lu mocap %lu, NIS %.1f",
                  ekf.horizon_time(), c.mocap_fused, c.mocap_gated, c.mocap_too_old, c.imu_rejected, c.mocap_nonfinite, ekf.nis());
    return std::string(b);
  });
  auto process = [&](const Imu& imu) {
    const double sim = imu.hdr().sim_time();
    mocap_reader.drain([&](const MocapPose& pose, int64_t) { stage.pose(sim, msgs::mocap_of(pose)); });
    const bool publish = stage.imu(sim, msgs::imu_sample_of(imu));
    node.report(stage.events());
    if (!publish) return;  // not started, not converged, or a bad sample (counted as missing)
    msgs::to_msg(stage.output(), &meas);
    meas.source_stamp_ns(imu.source_stamp_ns());
    meas_writer.publish(meas, sim);
    if (status_rate.tick()) {
      msgs::to_msg(ekf, &status);
      status_writer.publish(status, sim);
    }
    node.set_sim_time(sim);
  };
  spdlog::info("waiting for {} and {}", topics::kImu.name, topics::kMocap.name);
  node.start();
  run_chain(loop, p.runtime.trigger, imu_reader, process);  // input: one estimate per IMU sample
  const estimator::EkfCounters& c = ekf.counters();
  spdlog::info("estimator ended: mocap fused {}, gated {}, too old {}, rejected imu {} mocap {}", c.mocap_fused,
               c.mocap_gated, c.mocap_too_old, c.imu_rejected, c.mocap_nonfinite);
  return 0;
}

}  // namespace quad::dds

const quad::dds::Component quad::nodes::kEstimator{"estimator", kUsage, quad::dds::run_stage<quad::estimator::EstimatorStage, quad::dds::fly>};
