#include <catch2/catch.hpp>
#include <cmath>

#include "common/config.hpp"
#include "plant/vehicle_model.hpp"

using namespace quad;

namespace {
plant::VehicleModel make_model(VehicleParams v = {}) {
  plant::VehicleModel m;
  m.configure(v, 4);
  RigidState s;
  s.position = {0, 0, 5};
  m.reset(s);
  return m;
}
}  // namespace

TEST_CASE("hover: the trim rotor speed sqrt(m g / 4 b) holds position") {
  VehicleParams v;
  const double trim = std::sqrt(v.mass_kg * v.g / (4 * v.b_thrust));
  CHECK(trim == Approx(250.2).epsilon(1e-3));
  auto m = make_model(v);
  m.set_rotor_command(Vector4::Constant(trim));
  for (int i = 0; i < 5000; ++i) m.step(1e-3, Vector6::Zero(), nominal_drag(v));
  CHECK((m.state().position - Vector3(0, 0, 5)).norm() < 1e-6);
  CHECK(m.state().attitude.norm() < 1e-9);
}

TEST_CASE("free fall matches g t^2 / 2, the ground stops it") {
  VehicleParams v;
  v.k_trans = {0, 0, 0};
  plant::VehicleModel m;
  m.configure(v, 4);
  RigidState s;
  s.position = {0, 0, 50};
  m.reset(s);
  m.set_rotor_command(Vector4::Zero());
  for (int i = 0; i < 2000; ++i) m.step(1e-3, Vector6::Zero(), nominal_drag(v));
  CHECK(m.state().position.z() == Approx(50.0 - 0.5 * v.g * 4.0).epsilon(1e-9));
  CHECK(m.state().velocity.z() == Approx(-v.g * 2.0).epsilon(1e-9));
  CHECK_FALSE(m.on_ground());
  for (int i = 0; i < 3000; ++i) m.step(1e-3, Vector6::Zero(), nominal_drag(v));
  CHECK(m.state().position.z() == 0.0);
  CHECK(m.state().velocity.norm() == 0.0);
  CHECK(m.on_ground());
}

TEST_CASE("on the ground below the weight's thrust the vehicle rests level and still, it lifts off above") {
  VehicleParams v;
  plant::VehicleModel m;
  m.configure(v, 4);
  RigidState s;
  s.position = {0, 0, 0.001};
  s.velocity = {0.3, -0.2, -0.3};
  s.attitude = {0.2, -0.1, 0.5};
  s.euler_rates = {2.0, -1.5, 0.7};  // a touch-down from a figure8 with the vehicle still turning
  m.reset(s);
  m.set_rotor_command(Vector4::Zero());  // motors off
  for (int i = 0; i < 1000; ++i) m.step(1e-3, Vector6::Zero(), nominal_drag(v));
  CHECK(m.on_ground());
  CHECK(m.state().attitude[0] == 0.0);
  CHECK(m.state().attitude[1] == 0.0);
  CHECK(m.state().attitude[2] == Approx(0.5).margin(0.01));  // heading kept
  CHECK(m.state().euler_rates.norm() == 0.0);
  CHECK(m.state().velocity.norm() == 0.0);
  const double trim = std::sqrt(v.mass_kg * v.g / (4 * v.b_thrust));
  m.set_rotor_command(Vector4::Constant(1.1 * trim));
  for (int i = 0; i < 1000; ++i) m.step(1e-3, Vector6::Zero(), nominal_drag(v));
  CHECK_FALSE(m.on_ground());
  CHECK(m.state().position.z() > 0.05);
}

TEST_CASE("a pure roll torque gives U_phi / Jx angular acceleration") {
  VehicleParams v;
  auto m = make_model(v);
  // w2 > w4, w1 = w3: U_phi = l b (w2^2 - w4^2), no pitch, yaw balanced by w1=w3.
  const Vector4 w(250, 260, 250, 240);
  const Wrench u = wrench_from_rotor_speeds(v, w);
  CHECK(u[2] == Approx(0).margin(1e-12));
  m.set_rotor_command(w);
  const double dt = 1e-3;
  m.step(dt, Vector6::Zero(), nominal_drag(v));
  const double expected_acc = u[1] / v.jx;
  CHECK(m.state().euler_rates[0] / dt == Approx(expected_acc).epsilon(1e-3));
  CHECK(m.state().attitude[0] == Approx(0.5 * expected_acc * dt * dt).epsilon(1e-3));
}

TEST_CASE("rotational drag opposes the motion in both directions (ERRATA #4)") {
  VehicleParams v;
  v.k_rot = {0.01, 0.01, 0.01};
  for (double rate0 : {2.0, -2.0}) {
    auto m = make_model(v);
    RigidState s = m.state();
    s.euler_rates = {rate0, 0, 0};
    m.reset(s);
    m.set_rotor_command(Vector4::Zero());
    m.step(1e-2, Vector6::Zero(), nominal_drag(v));
    CHECK(std::abs(m.state().euler_rates[0]) < std::abs(rate0));
  }
}

TEST_CASE("disturbance enters as an acceleration, commands are clamped to [0, 400]") {
  VehicleParams v;
  auto m = make_model(v);
  const double trim = std::sqrt(v.mass_kg * v.g / (4 * v.b_thrust));
  m.set_rotor_command(Vector4::Constant(trim));
  Vector6 d = Vector6::Zero();
  d[0] = 1.0;
  m.step(1.0, d, Vector6::Zero());
  CHECK(m.state().position.x() == Approx(0.5).epsilon(1e-6));
  m.set_rotor_command(Vector4(1000, -5, NAN, 100));
  CHECK(m.rotor_speed()[0] == Approx(400));
  CHECK(m.rotor_speed()[1] == Approx(0));
  CHECK(m.rotor_speed()[2] == Approx(trim));  // a NaN keeps the previous command
}

TEST_CASE("motor lag: first-order response with the configured time constant") {
  VehicleParams v;
  v.motor_tau_s = 0.02;
  auto m = make_model(v);
  m.set_rotor_command(Vector4::Constant(300));
  m.step(0.02, Vector6::Zero(), nominal_drag(v));
  CHECK(m.rotor_speed()[0] == Approx(300 * (1 - std::exp(-1.0))).epsilon(1e-6));
}
