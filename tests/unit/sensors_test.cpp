#include <catch2/catch.hpp>
#include <cmath>

#include "plant/disturbance.hpp"
#include "sensors/sensors.hpp"

using namespace quad;

TEST_CASE("noise off: the measurement is the truth, the accelerometer reads -g rotated") {
  SensorParams sp;
  sp.noise = false;
  sensors::SensorModel s;
  s.configure(sp, 9.81, 1);
  RigidState truth;
  truth.position = {1, 2, 3};
  truth.euler_rates = {0.1, 0.2, 0.3};
  const auto m = s.sample(truth, Vector3::Zero(), 1e-3);
  CHECK((m.state.position - truth.position).norm() == 0);
  CHECK(m.accel.z() == Approx(9.81));  // at rest, level: specific force +g along body z
  CHECK((euler_rates_from_body(truth.attitude, m.gyro) - truth.euler_rates).norm() < 1e-12);
}

TEST_CASE("noise on: standard deviations as configured, seeded and repeatable") {
  SensorParams sp;
  sensors::SensorModel a, b;
  a.configure(sp, 9.81, 7);
  b.configure(sp, 9.81, 7);
  RigidState truth;
  double sum_sq_pos = 0, sum_sq_acc = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const auto ma = a.sample(truth, Vector3::Zero(), 1e-3), mb = b.sample(truth, Vector3::Zero(), 1e-3);
    REQUIRE(ma.state.position.x() == mb.state.position.x());
    sum_sq_pos += ma.state.position.x() * ma.state.position.x();
    sum_sq_acc += ma.accel.x() * ma.accel.x();
  }
  CHECK(std::sqrt(sum_sq_pos / n) == Approx(sp.position_std_m).epsilon(0.05));
  CHECK(std::sqrt(sum_sq_acc / n) == Approx(sp.accel_std_m_s2).epsilon(0.05));
  sensors::SensorModel c;
  c.configure(sp, 9.81, 8);
  CHECK(c.sample(truth, Vector3::Zero(), 1e-3).state.position.x() != a.sample(truth, Vector3::Zero(), 1e-3).state.position.x());
}

TEST_CASE("gyro bias is a random walk: its spread grows like walk * sqrt(t)") {
  SensorParams sp;
  double sum_sq = 0;
  const int runs = 300;
  for (int r = 0; r < runs; ++r) {
    sensors::SensorModel s;
    s.configure(sp, 9.81, 100 + r);
    sensors::Measurement m;
    for (int i = 0; i < 1000; ++i) m = s.sample(RigidState{}, Vector3::Zero(), 1e-3);
    sum_sq += m.gyro_bias.x() * m.gyro_bias.x();
  }
  CHECK(std::sqrt(sum_sq / runs) == Approx(sp.gyro_bias_walk * 1.0).epsilon(0.15));
}

TEST_CASE("disturbance building blocks and scenario profiles") {
  plant::DisturbanceProfile d;
  d.add_from_text("x:step:0.8:15; x:sine:0.4:0.8; z:const:-0.1; phi:cos:1:2");
  CHECK(d.at(10)[0] == Approx(0.4 * std::sin(8.0)));
  CHECK(d.at(20)[0] == Approx(0.8 + 0.4 * std::sin(16.0)));
  CHECK(d.at(3)[2] == Approx(-0.1));
  CHECK(d.at(1)[3] == Approx(std::cos(2.0)));
  CHECK_THROWS_WITH(d.add_from_text("w:step:1:2"), Catch::Contains("unknown channel"));
  CHECK_THROWS_WITH(d.add_from_text("x:ramp:1:2"), Catch::Contains("unknown kind"));
  CHECK_THROWS_WITH(d.add_from_text("x:step:1"), Catch::Contains("step takes"));
  const auto sq = plant::scenario_disturbance("square");
  CHECK(sq.at(30)[3] == Approx(2 + 1.5 * std::sin(60.0)));  // Delta_phi = 2H(t-12) + 1.5 sin 2t
  const auto f8 = plant::scenario_disturbance("figure8");
  CHECK(f8.at(36)[4] == Approx(1.5 * std::cos(0.9 * 36) - 1));
  CHECK(plant::scenario_disturbance("hover").at(20).norm() == 0);
}

TEST_CASE("disturbance: the plant's per-period recurrence follows the formula") {
  for (const char* scenario : {"square", "figure8"}) {
    auto profile = plant::scenario_disturbance(scenario);
    profile.set_period(1e-3);
    double worst = 0.0;
    for (int k = 0; k < 60000; ++k) {  // a minute at 1 kHz: 60 resyncs
      const double t = k * 1e-3;
      worst = std::max(worst, (profile.next(t) - profile.at(t)).cwiseAbs().maxCoeff());
    }
    CHECK(worst < 1e-12);
    CHECK(worst > 0.0);  // the recurrence ran: libm's sines would agree exactly
    // Any other interval (a restart, a seek) is taken from libm again.
    CHECK(profile.next(12.3456) == profile.at(12.3456));
  }
}

TEST_CASE("random drag: K_nominal + U(0, Kmax), piecewise constant, seeded") {
  Vector6 nominal = Vector6::Constant(5.567e-5);
  plant::RandomDrag a, b;
  a.configure(nominal, 0.25, 1e-3, 0.5, true, 3);
  b.configure(nominal, 0.25, 1e-3, 0.5, true, 3);
  double lo = 1e9, hi = -1e9;
  for (double t = 0; t < 100; t += 0.1) {
    const Vector6 k = a.at(t);
    REQUIRE(k == b.at(t));
    lo = std::min(lo, k[0] - nominal[0]);
    hi = std::max(hi, k[0] - nominal[0]);
    CHECK(k[3] - nominal[3] <= 1e-3);
  }
  CHECK(lo >= 0);
  CHECK(hi <= 0.25);
  CHECK(hi - lo > 0.2);
  plant::RandomDrag c;
  c.configure(nominal, 0.25, 1e-3, 0.5, true, 3);
  CHECK(c.at(0.1) == c.at(0.4));
}
