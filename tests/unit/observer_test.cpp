#include <catch2/catch.hpp>
#include <cmath>

#include "common/config.hpp"
#include "observer/disturbance_observer.hpp"
#include "observer/observer_feed.hpp"
#include "plant/vehicle_model.hpp"

using namespace quad;

namespace {
// Open-loop plant at hover trim with disturbance d(t); the observer sees the true state.
template <typename DistFn>
Vector6 run_observer(double duration, DistFn dist, double output_lpf_hz, double roll_imbalance,
                     std::vector<std::pair<double, Vector6>>* trace = nullptr) {
  VehicleParams v;
  ObserverParams op;
  op.output_lpf_hz = output_lpf_hz;
  plant::VehicleModel m;
  m.configure(v, 4);
  RigidState s0;
  s0.position = {0, 0, 5};
  m.reset(s0);
  const double trim = std::sqrt(v.mass_kg * v.g / (4 * v.b_thrust));
  m.set_rotor_command(Vector4(trim, trim + roll_imbalance, trim, trim - roll_imbalance));  // torque + gyroscopic input
  observer::DisturbanceObserver dob;
  dob.configure(v, op);
  const double dt = 1e-3;
  Vector6 est = Vector6::Zero();
  for (int k = 0; k * dt < duration; ++k) {
    const double t = k * dt;
    observer::ObserverInput in{m.state(), m.wrench(), m.sigma_bar()};
    est = dob.step(in, dt);
    if (trace) trace->push_back({t, est});
    m.step(dt, dist(t), nominal_drag(v));
  }
  return est;
}
}  // namespace

TEST_CASE("constant disturbance on each axis is estimated within 2% after 5/L") {
  const ObserverParams defaults;
  const double values[6] = {0.8, -0.6, -0.8, 2.0, -2.0, 1.0};
  for (int axis = 0; axis < 6; ++axis) {
    Vector6 d = Vector6::Zero();
    d[axis] = values[axis];
    const double settle = 5.0 / defaults.gain_l[axis];
    const Vector6 est = run_observer(settle + 2e-3, [&](double) { return d; }, 0.0, 3.0);
    INFO("axis " << axis);
    CHECK(std::abs(est[axis] - d[axis]) < 0.02 * std::abs(d[axis]));
    for (int other = 0; other < 6; ++other)
      if (other != axis) CHECK(std::abs(est[other]) < 1e-3);
  }
}

TEST_CASE("a slow sine is tracked with the first-order lag of gain L") {
  const double amp = 0.5, w = 2.0, L = 50.0;  // x channel
  std::vector<std::pair<double, Vector6>> trace;
  run_observer(6.0, [&](double t) { Vector6 v = Vector6::Zero(); v[0] = amp * std::sin(w * t); return v; }, 0.0, 0.0, &trace);
  // Steady state of a first-order lag: gain 1/sqrt(1+(w/L)^2), phase -atan(w/L).
  const double gain = 1.0 / std::sqrt(1.0 + (w / L) * (w / L)), phase = -std::atan(w / L);
  double max_err = 0.0, max_err_no_lag = 0.0;
  for (const auto& [t, est] : trace) {
    if (t < 2.0) continue;
    // The estimate at sample t reflects the interval ending at t (half a sample of extra delay).
    const double ideal = amp * gain * std::sin(w * (t - 0.5e-3) + phase);
    max_err = std::max(max_err, std::abs(est[0] - ideal));
    max_err_no_lag = std::max(max_err_no_lag, std::abs(est[0] - amp * std::sin(w * t)));
  }
  CHECK(max_err < 0.005 * amp);
  CHECK(max_err_no_lag > 5 * max_err);  // the lag is really there and really L's
}

TEST_CASE("exact discretisation stays stable where forward Euler would diverge (L*T > 2)") {
  VehicleParams v;
  ObserverParams op;
  op.gain_l = {3000, 3000, 3000, 3000, 3000, 3000};  // L*T = 3 at 1 kHz
  op.output_lpf_hz = 0;
  observer::DisturbanceObserver dob;
  dob.configure(v, op);
  RigidState s;
  for (int k = 0; k < 1000; ++k) {
    s.velocity.x() += 1e-3 * 0.3;  // constant acceleration 0.3 m/s^2 with zero thrust
    s.velocity.z() -= 1e-3 * v.g;
    const auto& est = dob.step({s, Wrench::Zero(), 0.0}, 1e-3);
    REQUIRE(est.allFinite());
  }
  CHECK(dob.estimate()[0] == Approx(0.3).epsilon(1e-3));
  CHECK(std::abs(dob.estimate()[2]) < 1e-3);
}

TEST_CASE("hold: a 2 s gap with the state moving does not spike the estimate when stepping resumes") {
  VehicleParams v;
  ObserverParams op;
  op.output_lpf_hz = 0.0;
  observer::DisturbanceObserver dob, no_hold;
  dob.configure(v, op);
  no_hold.configure(v, op);
  const double dt = 1e-3;
  const Wrench hover(v.mass_kg * v.g, 0, 0, 0);
  RigidState s;
  s.position = {0, 0, 5};
  for (int k = 0; k < 500; ++k) {  // at rest at hover trim: estimate 0
    dob.step({s, hover, 0.0}, dt);
    no_hold.step({s, hover, 0.0}, dt);
  }
  // 2 s without a known wrench: the vehicle (flown by someone else) speeds up to 1 m/s down.
  for (int k = 1; k <= 2000; ++k) {
    s.velocity.z() = -1.0 * k / 2000.0;
    s.position.z() -= 0.0005;
    dob.hold(s);
  }
  // Stepping resumes on a steady state: the difference is one sample, not the gap.
  const Vector6 held = dob.step({s, hover, 0.0}, 20 * dt);         // the node's clamped interval
  const Vector6 spiked = no_hold.step({s, hover, 0.0}, 20 * dt);   // what it did before hold()
  INFO("with hold " << held.transpose() << "; without " << spiked.transpose());
  CHECK(held.norm() < 0.05);
  CHECK(std::abs(spiked[2]) > 1.0);  // the spike the hold removes (-1 m/s over 20 ms, filtered by L)
}

TEST_CASE("observer feed: the newest valid command, rejected ones count as missing, hold after the timeout") {
  VehicleParams v;
  ObserverParams op;
  observer::DisturbanceObserver dob;
  dob.configure(v, op);
  observer::ObserverFeed feed;
  feed.configure(v, 20.0);
  StepInterval interval(1e-3, 20.0);
  RigidState s;
  s.position = {0, 0, 5};
  const double trim = std::sqrt(v.mass_kg * v.g / (4 * v.b_thrust));
  const Vector4 w = Vector4::Constant(trim);
  const Wrench u = wrench_from_rotor_speeds(v, w);
  // On the ground before the clock moves: reset, even with a command.
  CHECK(feed.offer(0.0, w, u));
  CHECK_FALSE(feed.tick(dob, interval, s, 0.0));
  CHECK(dob.estimate().isZero());
  // Flying: steps on each new sim time, never twice on one.
  CHECK(feed.tick(dob, interval, s, 0.001));
  CHECK_FALSE(feed.tick(dob, interval, s, 0.001));
  // NaN and out-of-range commands are rejected, counted, and refresh nothing.
  CHECK(feed.offer(0.002, w, u));
  CHECK_FALSE(feed.offer(0.010, Vector4::Constant(NAN), u));
  CHECK_FALSE(feed.offer(0.015, Vector4::Constant(1e4), u));
  CHECK_FALSE(feed.offer(0.016, w, Wrench::Constant(INFINITY)));
  CHECK(feed.rejected() == 3);
  CHECK(feed.live(0.0215));
  CHECK_FALSE(feed.live(0.0225));  // 20 ms after the last *valid* one (0.002 s)
  // Without a live command: hold (the estimate does not move while the state does).
  for (int k = 2; k <= 22; ++k) feed.tick(dob, interval, s, k * 1e-3);
  const Vector6 held = dob.estimate();
  s.velocity = {3, 0, 0};
  for (int k = 23; k < 100; ++k) CHECK_FALSE(feed.tick(dob, interval, s, k * 1e-3));
  CHECK(dob.estimate() == held);
  // A valid command resumes stepping.
  CHECK(feed.offer(0.1, w, u));
  CHECK(feed.tick(dob, interval, s, 0.1));
}

TEST_CASE("observer parameters: the paper form is the law as printed, without the output low-pass") {
  Profile p = load_profile("", {});
  p.observer.output_lpf_hz = 40.0;
  p.controller.form = "practical";
  CHECK(observer::observer_params(p).output_lpf_hz == 40.0);
  p.controller.form = "paper";
  CHECK(observer::observer_params(p).output_lpf_hz == 0.0);
}
