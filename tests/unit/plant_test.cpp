// The plant core: the command check and the failsafe that flies the vehicle
// when the commands stop (docs/fault-tolerance.md#failsafe).
#include <catch2/catch.hpp>
#include <cmath>

#include "common/config.hpp"
#include "plant/plant.hpp"
#include "plant/vehicle_model.hpp"

using namespace quad;

TEST_CASE("failsafe: timeline normal -> hold -> descent -> motors off, normal on a fresh command") {
  VehicleParams v;
  FailsafeParams fp;
  plant::Failsafe fs;
  fs.configure(fp, v, LimitParams{}.mixer_raise_ceiling_g);
  RigidState s;
  bool changed = false;
  CHECK(fs.update(0.0, false, true, s, &changed) == plant::FailsafeMode::kNormal);  // not armed before the first command
  CHECK(fs.update(1.0, true, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK(fs.update(1.0 + 0.5 * fp.cmd_timeout_ms * 1e-3, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  s.position = {1.0, 2.0, 5.0};
  CHECK(fs.update(1.0 + 2e-3 * fp.cmd_timeout_ms, false, false, s, &changed) == plant::FailsafeMode::kHold);
  CHECK(changed);
  CHECK(fs.hold_position().isApprox(Vector3(1.0, 2.0, 5.0)));  // latched where the fault happened
  s.position = {9.0, 9.0, 9.0};
  CHECK(fs.update(1.0 + (fp.cmd_timeout_ms + fp.hold_ms + 1) * 1e-3, false, false, s, &changed) == plant::FailsafeMode::kDescent);
  CHECK(fs.hold_position().isApprox(Vector3(1.0, 2.0, 5.0)));
  CHECK(fs.update(3.0, false, true, s, &changed) == plant::FailsafeMode::kMotorsOff);
  CHECK(fs.update(3.5, false, true, s, &changed) == plant::FailsafeMode::kMotorsOff);
  CHECK(fs.update(3.6, true, true, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK(fs.entries() == 1);
  // Level at the hold point, at rest: hover thrust, no torques (never the last command's).
  RigidState at_hold;
  at_hold.position = fs.hold_position();
  const Vector4 w = fs.rotor_command(plant::FailsafeMode::kHold, Vector4(240, 260, 250, 250), at_hold, 1e-3);
  const Wrench u = wrench_from_rotor_speeds(v, w);
  CHECK(u[0] == Approx(v.mass_kg * v.g).epsilon(1e-6));
  CHECK(u.tail<3>().norm() < 1e-9);
  CHECK(fs.descent_speed(5.0) == fp.descent_rate_m_s);
  CHECK(fs.descent_speed(0.5) == fp.land_rate_m_s);
}

TEST_CASE("failsafe bridge: a short silence keeps the collective and damps the rates, a command ends it") {
  VehicleParams v;
  FailsafeParams fp;  // bridge after 3 ms, failsafe after 20 ms
  plant::Failsafe fs;
  fs.configure(fp, v, LimitParams{}.mixer_raise_ceiling_g);
  RigidState s;
  s.position = {0, 0, 5};
  s.euler_rates = {1.0, -0.5, 0.2};  // rad/s
  const Vector4 last(240, 260, 250, 250);  // a command with roll, pitch and yaw torque
  const Wrench sent = wrench_from_rotor_speeds(v, last);
  bool changed = false;
  fs.update(1.0, true, false, s, &changed);
  // Within bridge_after_ms the command is applied as sent.
  CHECK(fs.update(1.002, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK_FALSE(fs.bridging());
  CHECK(fs.rotor_command(plant::FailsafeMode::kNormal, last, s, 1e-3) == last);
  // Beyond it: still normal (no failsafe entry), the collective of the command,
  // torques against the rates instead of the command's.
  CHECK(fs.update(1.004, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK(fs.bridging());
  const Wrench u = wrench_from_rotor_speeds(v, fs.rotor_command(plant::FailsafeMode::kNormal, last, s, 1e-3));
  CHECK(u[0] == Approx(sent[0]).epsilon(1e-6));
  for (int i = 0; i < 3; ++i) CHECK(u[1 + i] * s.euler_rates[i] < 0.0);
  CHECK(u[1] == Approx(-v.jx * 2.0 * 0.8 * fp.attitude_wn_rad_s * s.euler_rates[0]).epsilon(1e-6));
  CHECK(fs.update(1.010, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK(fs.bridges() == 1);  // one silence, one bridge
  // A command ends it; the next silence is a second bridge, and past
  // cmd_timeout_ms it is the failsafe's hold.
  fs.update(1.011, true, false, s, &changed);
  CHECK_FALSE(fs.bridging());
  CHECK(fs.update(1.015, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK(fs.bridges() == 2);
  CHECK(fs.update(1.011 + 1e-3 * fp.cmd_timeout_ms + 1e-4, false, false, s, &changed) == plant::FailsafeMode::kHold);
  CHECK_FALSE(fs.bridging());
  CHECK(fs.entries() == 1);
  // bridge_after_ms 0: the last command is held until the timeout, as before.
  fp.bridge_after_ms = 0.0;
  plant::Failsafe hold;
  hold.configure(fp, v, LimitParams{}.mixer_raise_ceiling_g);
  hold.update(1.0, true, false, s, &changed);
  CHECK(hold.update(1.010, false, false, s, &changed) == plant::FailsafeMode::kNormal);
  CHECK_FALSE(hold.bridging());
  CHECK(hold.rotor_command(plant::FailsafeMode::kNormal, last, s, 1e-3) == last);
}

namespace {
// Flies the plant core after one valid command, then silence, from `start`;
// returns what a flight controller's failsafe must guarantee.
struct LandingFigures {
  double tilt_max_deg = 0, tilt_after_1s_deg = 180, tilt_max_after_1s_deg = 0, tilt_after_4s_deg = 180, touchdown_speed = -1, drift_m = -1, t_land = -1;
  bool finite = true, motors_off = false;
};
LandingFigures fly_failsafe(Profile p, const RigidState& start, const Vector4& last_cmd) {
  plant::Plant plant;
  plant.configure(p);
  plant.reset(start);
  const double dt = 1e-3;
  LandingFigures f;
  double t = 0.0;
  plant.command(t, dt, true, last_cmd);
  const Vector3 fault = start.position;
  double vz_before = 0.0;
  for (int k = 0; k < 60000; ++k, t += dt) {
    plant.command(t, dt, false, Vector4::Zero());
    plant.advance(plant.environment(t), dt);
    const RigidState& s = plant.vehicle().state();
    f.finite = f.finite && s.position.allFinite() && s.attitude.allFinite();
    const double tilt = std::acos(std::clamp(std::cos(s.attitude[0]) * std::cos(s.attitude[1]), -1.0, 1.0)) * 57.29578;
    if (t > 0.1) f.tilt_max_deg = std::max(f.tilt_max_deg, tilt);
    if (t > 1.0 && f.tilt_after_1s_deg == 180) f.tilt_after_1s_deg = tilt;
    if (t > 1.0) f.tilt_max_after_1s_deg = std::max(f.tilt_max_after_1s_deg, tilt);
    if (t > 4.0 && f.tilt_after_4s_deg == 180) f.tilt_after_4s_deg = tilt;
    if (plant.vehicle().on_ground() && f.t_land < 0) {
      f.t_land = t;
      f.touchdown_speed = std::abs(vz_before);
      f.drift_m = (s.position - fault).head<2>().norm();
    }
    vz_before = s.velocity.z();
    if (plant.failsafe().mode() == plant::FailsafeMode::kMotorsOff) { f.motors_off = true; break; }
  }
  return f;
}
}  // namespace

TEST_CASE("failsafe core: from a tumbling, drifting vehicle it levels, lands over the fault's spot, motors off") {
  Profile p;
  p.scenario.name = "hover";
  p.scenario.disturbance = false;
  RigidState s;
  s.position = {3.0, -2.0, 5.0};
  s.velocity = {2.0, -1.0, 0.5};
  s.attitude = {0.8, -0.5, 0.3};     // 46 and 29 degrees
  s.euler_rates = {4.0, -3.0, 1.0};  // tumbling
  const LandingFigures f = fly_failsafe(p, s, Vector4(200, 300, 200, 300));
  INFO("tilt after 1 s " << f.tilt_after_1s_deg << " deg, max after 1 s " << f.tilt_max_after_1s_deg << ", after 4 s "
       << f.tilt_after_4s_deg << " deg, touch-down " << f.touchdown_speed << " m/s, drift "
       << f.drift_m << " m, landed at " << f.t_land << " s");
  CHECK(f.finite);
  // Righted within 1 s; from then on only the position hold's braking tilt
  // (limited to failsafe.tilt_max_deg); level once stopped.
  CHECK(f.tilt_max_after_1s_deg < p.failsafe.tilt_max_deg + 2.0);
  CHECK(f.tilt_after_4s_deg < 3.0);
  CHECK(f.touchdown_speed >= 0.0);
  CHECK(f.touchdown_speed < 0.5);
  CHECK(f.drift_m < 2.0);
  CHECK(f.motors_off);
}

TEST_CASE("failsafe core: with the figure8 disturbances it still lands within 2 m of the fault") {
  Profile p;
  p.scenario.name = "figure8";
  RigidState s;
  s.position = {0.5, 0.5, 5.0};
  s.velocity = {1.0, 0.8, 0.0};
  const LandingFigures f = fly_failsafe(p, s, Vector4::Constant(250));
  INFO("tilt max " << f.tilt_max_deg << " deg, touch-down " << f.touchdown_speed << " m/s, drift " << f.drift_m << " m");
  CHECK(f.finite);
  CHECK(f.tilt_max_deg < 45.0);
  CHECK(f.touchdown_speed < 0.5);
  CHECK(f.drift_m < 2.0);
  CHECK(f.motors_off);
}

TEST_CASE("plant core: non-finite and out-of-range commands are rejected, counted and count as missing") {
  Profile p;
  p.scenario.name = "hover";
  p.scenario.disturbance = false;
  plant::Plant plant;
  plant.configure(p);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // Before any valid command the vehicle stays on the ground, whatever arrives.
  CHECK(plant.command(0.0, 1e-3, true, Vector4(nan, 250, 250, 250)).fault == CommandFault::kNonFinite);
  CHECK_FALSE(plant.flying());
  CHECK(plant.command(0.0, 1e-3, true, Vector4::Constant(250)).accepted);
  CHECK(plant.flying());
  double t = 0.0;
  plant::FailsafeMode mode = plant::FailsafeMode::kNormal;
  for (int k = 1; k <= 100; ++k) {  // 100 ms of bad commands at 1 kHz
    t = k * 1e-3;
    const Vector4 bad = k % 2 ? Vector4(nan, 250, 250, 250) : Vector4(250, 250, 1e4, 250);
    const plant::CommandResult r = plant.command(t, 1e-3, true, bad);
    CHECK_FALSE(r.accepted);
    mode = r.mode;
    plant.advance(plant.environment(t), 1e-3);
  }
  CHECK(plant.rejected() == 101);
  CHECK(plant.rejected_bursts() == 2);
  CHECK(mode == plant::FailsafeMode::kHold);  // the timeout ran through the bad commands
  CHECK(plant.vehicle().rotor_speed().allFinite());
  CHECK(plant.vehicle().rotor_speed().maxCoeff() < 300.0);
  CHECK(plant.command(t + 1e-3, 1e-3, true, Vector4::Constant(250)).mode == plant::FailsafeMode::kNormal);
  CHECK(plant.check(Vector4(-10, 250, 250, 250)) == CommandFault::kOutOfRange);
  CHECK(plant.check(Vector4(0, 400, 250, 250)) == CommandFault::kNone);
}
