// The estimator core (components/estimator/ekf.hpp) on a synthetic flight:
// analytic position and attitude (kinematically consistent), measured by the
// real IMU model (sensors.hpp, bias random walks on) and the motion-capture
// model (mocap.hpp, 10 ms latency), as quadsim and the nodes feed them.
#include <catch2/catch.hpp>
#include <cmath>

#include "estimator/ekf.hpp"
#include "sensors/mocap.hpp"
#include "sensors/sensors.hpp"

using namespace quad;
using estimator::Ekf;

namespace {

struct Truth {
  RigidState state;
  Vector3 accel = Vector3::Zero();  // world [m/s^2]
};

// A lissajous path with a tilting, turning airframe; w [rad/s].
Truth truth_at(double t) {
  const double w = 0.8;
  Truth out;
  auto& s = out.state;
  s.position = {1.5 * std::sin(w * t), 1.0 * std::sin(2 * w * t), 2.0 + 0.3 * std::sin(0.5 * w * t)};
  s.velocity = {1.5 * w * std::cos(w * t), 2.0 * w * std::cos(2 * w * t), 0.15 * w * std::cos(0.5 * w * t)};
  out.accel = {-1.5 * w * w * std::sin(w * t), -4.0 * w * w * std::sin(2 * w * t), -0.075 * w * w * std::sin(0.5 * w * t)};
  s.attitude = {0.15 * std::sin(1.3 * t), 0.12 * std::cos(1.1 * t), 0.4 * std::sin(0.3 * t)};
  s.euler_rates = {0.195 * std::cos(1.3 * t), -0.132 * std::sin(1.1 * t), 0.12 * std::cos(0.3 * t)};
  return out;
}

struct Flight {
  SensorParams sensor_params;
  EstimatorParams est;
  sensors::SensorModel imu;
  sensors::MocapSensor mocap;
  Ekf ekf;
  unsigned long seed = 1;
  explicit Flight(unsigned long s, EstimatorParams e = {}) : est(e), seed(s) {
    sensor_params.accel_bias_walk = est.accel_bias_walk;  // the filter knows its IMU
    imu.configure(sensor_params, 9.81, seed);
    mocap.configure(est, seed);
    ekf.configure(est, 9.81);
  }
  // Runs [t0, t1) at 1 kHz; on_tick(t, truth, measurement) after each IMU step.
  template <class F>
  void run(double t0, double t1, F on_tick) {
    const double dt = 1e-3;
    for (long k = std::lround(t0 / dt); k < std::lround(t1 / dt); ++k) {
      const double t = k * dt;
      const Truth tr = truth_at(t);
      const sensors::Measurement m = imu.sample(tr.state, tr.accel, dt);
      mocap.step(t, tr.state);
      sensors::MocapSample ms;
      while (mocap.deliver(t, &ms)) ekf.mocap({ms.t_s, ms.position, ms.yaw_rad});
      ekf.imu({t, m.gyro, m.accel});
      on_tick(t, tr, m);
    }
  }
};

double angle_between(const Vector3& a, const Vector3& b) {
  return 2.0 * std::asin(std::min(1.0, 0.5 * (estimator::quaternion_from_euler(a).coeffs() -
                                              estimator::quaternion_from_euler(b).coeffs()).norm()));
}

}  // namespace

TEST_CASE("estimator: Euler <-> quaternion round trip in the plant's ZYX convention") {
  const Vector3 att(0.3, -0.2, 2.9);
  CHECK((estimator::euler_from_quaternion(estimator::quaternion_from_euler(att)) - att).norm() < 1e-12);
  CHECK((estimator::quaternion_from_euler(att).toRotationMatrix() - rotation_world_from_body(att)).norm() < 1e-12);
}

TEST_CASE("estimator: converges from a wrong initial state") {
  Flight f(3);
  RigidState guess;
  guess.position = truth_at(0).state.position + Vector3(0.4, -0.3, 0.3);
  guess.velocity = truth_at(0).state.velocity + Vector3(0.3, 0.2, -0.2);
  guess.attitude = truth_at(0).state.attitude + Vector3(0.08, -0.06, 0.3);
  f.ekf.reset(guess, 0.0);
  double pos_err_early = 0, att_err_at_1s = 0;
  f.run(0.0, 8.0, [&](double t, const Truth& tr, const sensors::Measurement&) {
    if (std::abs(t - 0.01) < 5e-4) pos_err_early = (f.ekf.output().position - tr.state.position).norm();
    if (std::abs(t - 1.0) < 5e-4) att_err_at_1s = angle_between(f.ekf.output().attitude, tr.state.attitude);
  });
  INFO("position error at 10 ms " << pos_err_early << " m, attitude error at 1 s " << att_err_at_1s << " rad");
  const Truth tr = truth_at(8.0 - 1e-3);
  const RigidState& est = f.ekf.output();
  CHECK(pos_err_early > 0.2);  // it did start wrong (the first fusion waits for the 25 ms horizon)
  CHECK((est.position - tr.state.position).norm() < 0.005);
  CHECK((est.velocity - tr.state.velocity).norm() < 0.05);
  CHECK(angle_between(est.attitude, tr.state.attitude) < 0.01);
  CHECK(f.ekf.counters().mocap_fused > 700);
  CHECK(f.ekf.counters().mocap_too_old == 0);
}

TEST_CASE("estimator: NEES within its chi-square bounds over seeds (a consistent filter)") {
  // The time average (2-20 s, every 10 ms) of the NEES averaged over M seeds:
  // M times that per-instant average is chi-square with 15 M dof; its 99.9 %
  // interval for M = 8 is [0.67, 1.41] x 15. The time average only narrows it.
  const int seeds = 8;
  double sum = 0;
  long n = 0;
  double worst_seed_mean = 0;
  for (int seed = 1; seed <= seeds; ++seed) {
    EstimatorParams est;
    est.accel_bias_walk = 1e-3;
    Flight f(seed, est);
    f.ekf.reset(truth_at(0).state, 0.0);
    double seed_sum = 0;
    long seed_n = 0;
    f.run(0.0, 20.0, [&](double t, const Truth&, const sensors::Measurement& m) {
      if (t < 2.0 || std::lround(t * 1e3) % 10 != 0) return;
      // The filter's horizon is 25 ms behind: its truth and the IMU's biases then.
      const double th = f.ekf.horizon_time();
      const Truth tr = truth_at(th);
      // The biases walk by ~1e-4 * sqrt(0.025 s): far below their sigma; today's stand in for the horizon's.
      const double e = estimator::nees(estimator::state_error(f.ekf.horizon_state(), tr.state, m.gyro_bias, m.accel_bias),
                                       f.ekf.covariance());
      seed_sum += e;
      ++seed_n;
    });
    sum += seed_sum;
    n += seed_n;
    worst_seed_mean = std::max(worst_seed_mean, seed_sum / seed_n);
  }
  const double mean = sum / n;
  INFO("mean NEES " << mean << " (15 if consistent), worst seed " << worst_seed_mean);
  CHECK(mean > 0.67 * 15);
  CHECK(mean < 1.41 * 15);
}

TEST_CASE("estimator: a 1 s motion-capture dropout grows the covariance, no divergence, reconverges") {
  EstimatorParams est;
  est.mocap_dropouts = "5:1000";
  Flight f(5, est);
  f.ekf.reset(truth_at(0).state, 0.0);
  double worst_in_dropout = 0, sigma_before = 0, sigma_end_of_dropout = 0;
  f.run(0.0, 9.0, [&](double t, const Truth& tr, const sensors::Measurement&) {
    const double err = (f.ekf.output().position - tr.state.position).norm();
    if (t >= 5.0 && t < 6.1) worst_in_dropout = std::max(worst_in_dropout, err);
    if (std::abs(t - 4.99) < 5e-4) sigma_before = std::sqrt(f.ekf.covariance()(0, 0));
    if (std::abs(t - 6.02) < 5e-4) sigma_end_of_dropout = std::sqrt(f.ekf.covariance()(0, 0));
  });
  INFO("worst position error in the dropout " << worst_in_dropout << " m");
  CHECK(f.mocap.dropped() == 100);
  CHECK(sigma_end_of_dropout > 5 * sigma_before);
  CHECK(worst_in_dropout < 0.3);  // IMU-only for 1 s: dead reckoning on calibrated biases
  const Truth tr = truth_at(9.0 - 1e-3);
  CHECK((f.ekf.output().position - tr.state.position).norm() < 0.005);
}

TEST_CASE("estimator: non-finite measurements are rejected and counted, the estimate stays finite") {
  Flight f(2);
  f.ekf.reset(truth_at(0).state, 0.0);
  f.run(0.0, 1.0, [](double, const Truth&, const sensors::Measurement&) {});
  const RigidState before = f.ekf.output();
  CHECK(f.ekf.mocap({0.99, Vector3(NAN, 0, 0), 0.0}) == estimator::MocapResult::kNonFinite);
  CHECK(f.ekf.mocap({0.99, Vector3::Zero(), INFINITY}) == estimator::MocapResult::kNonFinite);
  CHECK_FALSE(f.ekf.imu({1.0, Vector3(0, NAN, 0), Vector3::Zero()}));
  CHECK_FALSE(f.ekf.imu({0.5, Vector3::Zero(), Vector3::Zero()}));  // older than the last sample
  CHECK(f.ekf.imu({999 * 1e-3, Vector3::Zero(), Vector3::Zero()}));   // the same time (a clock standing still): no fault
  CHECK(f.ekf.counters().mocap_nonfinite == 2);
  CHECK(f.ekf.counters().imu_rejected == 2);
  CHECK((f.ekf.output().position - before.position).norm() == 0.0);
  f.run(1.0, 2.0, [](double, const Truth&, const sensors::Measurement&) {});
  CHECK(f.ekf.output().position.allFinite());
  CHECK((f.ekf.output().position - truth_at(2.0 - 1e-3).state.position).norm() < 0.005);
}

TEST_CASE("estimator: a measurement older than the horizon cannot be fused and is counted") {
  EstimatorParams est;
  est.horizon_ms = 5.0;
  est.mocap_latency_ms = 20.0;  // config.cpp refuses this profile; the core still counts it
  Flight f(4, est);
  f.ekf.reset(truth_at(0).state, 0.0);
  f.run(0.0, 1.0, [](double, const Truth&, const sensors::Measurement&) {});
  CHECK(f.ekf.counters().mocap_fused == 0);
  CHECK(f.ekf.counters().mocap_too_old > 90);
}

TEST_CASE("motion capture: rate, latency, dropouts and loss as configured") {
  EstimatorParams est;
  est.mocap_hz = 200;
  est.mocap_latency_ms = 15;
  est.mocap_loss_pct = 10;
  est.mocap_dropouts = "0.5:100";
  sensors::MocapSensor m;
  m.configure(est, 9);
  long delivered = 0;
  double worst_latency = 0, best_latency = 1;
  for (long k = 0; k < 2000; ++k) {
    const double t = k * 1e-3;
    m.step(t, truth_at(t).state);
    sensors::MocapSample s;
    while (m.deliver(t, &s)) {
      ++delivered;
      worst_latency = std::max(worst_latency, t - s.t_s);
      best_latency = std::min(best_latency, t - s.t_s);
      CHECK_FALSE((s.t_s >= 0.5 && s.t_s < 0.6));
    }
  }
  CHECK(m.dropped() == 20);
  CHECK(best_latency == Approx(0.015).margin(1e-9));
  CHECK(worst_latency == Approx(0.015).margin(1e-9));
  // 400 samples in 2 s, 20 in the dropout, ~10 % of the rest lost, the last 15 ms not yet delivered.
  CHECK(m.lost() > 20);
  CHECK(m.lost() < 60);
  CHECK(delivered == 400 - 20 - static_cast<long>(m.lost()) - 3);
}
