// quad-estimator: the EKF (ekf.hpp) on quad/sensors/imu and the motion
// capture quad/sensors/mocap; publishes quad/sensors/measured_state (the same
// type the sensors publish without an estimator, so the controllers and the
// observer do not change) and quad/estimator/status. Runs on each IMU sample
// (runtime.trigger=input) or on its timer. Started by deploy/up.sh when the
// profile says estimator.kind: ekf.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <cmath>

#include "dds/node.hpp"
#include "ekf.hpp"
#include "msgs/convert.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  const NodeOptions opts = parse_node_args(argc, argv, "quad-estimator",
      "Reads quad/sensors/imu and quad/sensors/mocap, runs the error-state EKF (estimator.*),\n"
      "publishes quad/sensors/measured_state and quad/estimator/status.");
  return run_guarded([&]() -> int {
    Node node("estimator", opts);
    const Profile& p = node.profile();
    if (p.estimator.kind != "ekf") {
      spdlog::error("estimator.kind is '{}': the sensors publish measured_state themselves; nothing to do", p.estimator.kind);
      return 2;
    }
    auto imu_reader = node.runtime().make_reader<Imu>(topics::kImu);
    auto mocap_reader = node.runtime().make_reader<MocapPose>(topics::kMocap);
    auto meas_writer = node.runtime().make_writer<MeasuredState>(topics::kMeasuredState);
    auto status_writer = node.runtime().make_writer<EstimatorStatus>(topics::kEstimatorStatus);
    std::atomic<uint64_t> rejected_imu{0}, rejected_mocap{0};
    node.add_input(imu_reader.get(), [&rejected_imu] { return rejected_imu.load(); });
    node.add_input(mocap_reader.get(), [&rejected_mocap] { return rejected_mocap.load(); });
    node.add_output(meas_writer.get());
    node.add_output(status_writer.get());
    mocap_reader->enable_queue(64);  // every pose, not the newest only

    estimator::Ekf ekf;
    ekf.configure(p.estimator, p.vehicle.g);
    // Started before the flight (sim time 0), the vehicle rests at the origin:
    // the filter starts there and publishes at once. Restarted in flight, it
    // starts on the first pose and publishes nothing until its tilt and
    // velocity have converged (a level guess of a tilted vehicle, flown, tilts
    // it: seen 30-48 deg); meanwhile the plant's failsafe flies the vehicle.
    bool initialised = false, ready = false;
    double started_s = 0.0;
    PeriodicLoop loop(p.rates.sensors_hz);
    release_phased(loop, p, p.runtime.observer_release_us);
    node.set_loop(&loop);
    MeasuredState meas;
    EstimatorStatus status;
    RateDivider status_rate(p.rates.sensors_hz, 50.0);  // the status at 50 Hz
    bool announced = false;
    unsigned long nonfinite_reported = 0;
    node.set_status_line([&] {
      const estimator::EkfCounters& c = ekf.counters();
      char b[200];
      std::snprintf(b, sizeof b, "horizon %.2f s, mocap fused %lu gated %lu too old %lu, rejected imu %lu mocap %lu, NIS %.1f",
                    ekf.horizon_time(), c.mocap_fused, c.mocap_gated, c.mocap_too_old, c.imu_rejected, c.mocap_nonfinite, ekf.nis());
      return std::string(b);
    });
    auto process = [&](const Imu& imu) {
      const double sim = imu.hdr().sim_time();
      if (!initialised && sim <= 0.0) {
        ekf.reset(RigidState{}, 0.0);
        initialised = ready = true;
      }
      mocap_reader->drain([&](const MocapPose& pose, int64_t) {
        const estimator::MocapMeasurement m = msgs::mocap_of(pose);
        if (!initialised && m.position.allFinite() && std::isfinite(m.yaw_rad)) {
          RigidState guess;
          guess.position = m.position;
          guess.attitude = {0.0, 0.0, m.yaw_rad};
          ekf.reset(guess, m.t_s);
          initialised = true;
          started_s = sim;
          spdlog::info("started in flight: the filter starts on the pose of t = {:.3f} s", m.t_s);
          node.events().push(sim, "estimator started on a motion-capture pose");
        }
        ekf.mocap(m);
      });
      if (!initialised) return;  // in flight, before the first pose
      // A bad sample counts as missing: the filter does not step and nothing is published for it.
      const bool stepped = ekf.imu(msgs::imu_sample_of(imu));
      const estimator::EkfCounters& c = ekf.counters();
      rejected_imu.store(c.imu_rejected);
      rejected_mocap.store(c.mocap_nonfinite);
      if (c.imu_rejected + c.mocap_nonfinite > nonfinite_reported) {
        nonfinite_reported = c.imu_rejected + c.mocap_nonfinite;
        if (nonfinite_reported == 1 || nonfinite_reported % 1000 == 0)  // not one event per sample of a bad writer
          node.events().push(sim, "estimator rejected a non-finite or out-of-order sample");
      }
      if (!stepped) return;
      if (!ready) {
        const auto& P = ekf.covariance();
        ready = std::sqrt(std::max(P(6, 6), P(7, 7))) < p.estimator.ready_tilt_std_rad &&
                std::sqrt(std::max({P(3, 3), P(4, 4), P(5, 5)})) < p.estimator.ready_velocity_std_m_s;
        if (!ready) return;
        char text[96];
        std::snprintf(text, sizeof text, "estimator converged %.0f ms after its start: publishing", (sim - started_s) * 1e3);
        node.events().push(sim, text);
        spdlog::info("{}", text);
      }
      if (!announced && ekf.running()) { spdlog::info("imu arriving: estimator running"); announced = true; }
      msgs::to_msg(ekf.output(), &meas);
      meas.source_stamp_ns(imu.source_stamp_ns());
      meas_writer->publish(meas, sim);
      if (status_rate.tick()) {
        msgs::to_msg(ekf, &status);
        status_writer->publish(status, sim);
      }
      node.set_sim_time(sim);
    };
    spdlog::info("waiting for {} and {}", topics::kImu.name, topics::kMocap.name);
    node.start();
    run_chain(loop, p.runtime.trigger, *imu_reader, process);  // input: one estimate per IMU sample
    node.finish();
    const estimator::EkfCounters& c = ekf.counters();
    spdlog::info("estimator ended: mocap fused {}, gated {}, too old {}, rejected imu {} mocap {}", c.mocap_fused,
                 c.mocap_gated, c.mocap_too_old, c.imu_rejected, c.mocap_nonfinite);
    node.runtime().destroy(imu_reader);
    node.runtime().destroy(mocap_reader);
    node.runtime().destroy(meas_writer);
    node.runtime().destroy(status_writer);
    return 0;
  });
}
