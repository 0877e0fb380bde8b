// The estimator's stage, one for quad-estimator and quadsim: the EKF and its
// start rule. Started before the flight (sim time 0) the vehicle rests at the
// origin: the filter starts there and its output is used at once. Started in
// flight, it starts on the first pose and publishes nothing until its tilt
// and velocity have converged (a level guess of a tilted vehicle, flown,
// tilts it: 30-48 deg); meanwhile the plant's failsafe flies the vehicle.
// A non-finite or out-of-order sample counts as missing (one event per run).
// Pure: time is passed in.
#pragma once
#include <algorithm>
#include <cmath>

#include "../common/event_outbox.hpp"
#include "ekf.hpp"

namespace quad::estimator {

class EstimatorStage {
 public:
  void configure(const Profile& p) {
    params_ = p.estimator;
    ekf_.configure(p.estimator, p.vehicle.g);
  }

  // A motion-capture pose taken at plant time t (before the IMU sample of t).
  void pose(double t, const MocapMeasurement& m) {
    start_at_rest(t);
    if (!initialised_ && m.position.allFinite() && std::isfinite(m.yaw_rad)) {
      RigidState guess;
      guess.position = m.position;
      guess.attitude = {0.0, 0.0, m.yaw_rad};
      ekf_.reset(guess, m.t_s);
      initialised_ = true;
      started_s_ = t;
      events_.notice(t, "started in flight: the filter starts on the pose of t = %.3f s", m.t_s);
      events_.push(t, "estimator started on a motion-capture pose");
    }
    const unsigned long before = ekf_.counters().mocap_nonfinite;
    ekf_.mocap(m);
    count(rejected_mocap_, ekf_.counters().mocap_nonfinite > before, t);
  }

  // The IMU sample of plant time t. True when it gives an output to publish.
  bool imu(double t, const ImuSample& s) {
    start_at_rest(t);
    if (!initialised_) return false;  // in flight, before the first pose
    const unsigned long before = ekf_.counters().imu_rejected;
    const bool stepped = ekf_.imu(s);
    count(rejected_imu_, ekf_.counters().imu_rejected > before, t);
    if (!stepped) return false;
    if (!ready_) {
      const auto& P = ekf_.covariance();
      ready_ = std::sqrt(std::max(P(6, 6), P(7, 7))) < params_.ready_tilt_std_rad &&
               std::sqrt(std::max({P(3, 3), P(4, 4), P(5, 5)})) < params_.ready_velocity_std_m_s;
      if (!ready_) return false;
      events_.push(t, "estimator converged %.0f ms after its start: publishing", (t - started_s_) * 1e3);
    }
    return true;
  }

  const RigidState& output() const { return ekf_.output(); }
  const Ekf& ekf() const { return ekf_; }
  const RunLimitedReporter& rejected_imu() const { return rejected_imu_; }
  const RunLimitedReporter& rejected_mocap() const { return rejected_mocap_; }
  EventOutbox& events() { return events_; }

 private:
  void start_at_rest(double t) {
    if (initialised_ || t > 0.0) return;
    ekf_.reset(RigidState{}, 0.0);
    initialised_ = ready_ = true;
  }
  void count(RunLimitedReporter& r, bool rejected, double t) {
    if (!rejected) r.accept();
    else if (r.reject()) events_.push(t, "estimator rejected a non-finite or out-of-order sample");
  }

  EstimatorParams params_;
  Ekf ekf_;
  bool initialised_ = false, ready_ = false;
  double started_s_ = 0.0;
  RunLimitedReporter rejected_imu_, rejected_mocap_;
  EventOutbox events_;
};

}  // namespace quad::estimator
