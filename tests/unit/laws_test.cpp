#include <catch2/catch.hpp>
#include <algorithm>
#include <cmath>

#include "attitude/attitude_laws.hpp"
#include "common/config.hpp"
#include "common/math_util.hpp"
#include "plant/vehicle_model.hpp"
#include "position/position_laws.hpp"

using namespace quad;

TEST_CASE("the controller tables: every law of kLawNames, in order, built under its name, described") {
  for (size_t i = 0; i < kLawNames.size(); ++i) {
    const auto& a = attitude::attitude_law_table()[i];
    const auto& p = position::position_law_table()[i];
    CHECK(std::string(a.name) == kLawNames[i]);
    CHECK(std::string(p.name) == kLawNames[i]);
    CHECK(std::string(a.description).size() > 3);
    CHECK(std::string(p.description).size() > 3);
    auto al = attitude::make_attitude_law(kLawNames[i]);
    auto pl = position::make_position_law(kLawNames[i]);
    REQUIRE(al);
    REQUIRE(pl);
    CHECK(std::string(al->name()) == kLawNames[i]);
    CHECK(std::string(pl->name()) == kLawNames[i]);
  }
  CHECK_FALSE(attitude::make_attitude_law("lqr"));
  CHECK_FALSE(position::make_position_law(""));
  // The profile accepts exactly the table's laws.
  Profile prof = load_profile("", {});
  for (const char* name : kLawNames) CHECK_NOTHROW(set_key(prof, "controller.attitude", name));
  CHECK_THROWS_AS(set_key(prof, "controller.position", "lqr"), ConfigError);
}

TEST_CASE("zero error and zero reference give zero correction") {
  Profile p = load_profile("", {});
  for (const char* form : {"paper", "practical"}) {
    p.controller.form = form;
    for (const char* name : kLawNames) {
      auto law = attitude::make_attitude_law(name);
      law->configure(attitude::AttitudeController::law_params_of(p), law_form(p.controller.form), true);
      attitude::AttitudeInput in;  // all zero: on the setpoint, at rest
      for (int k = 0; k < 10; ++k) {
        const Vector3 torque = law->step(in, 1e-3);
        INFO(name << " " << form);
        CHECK(torque.norm() < 1e-12);
      }
    }
    for (const char* name : kLawNames) {
      auto law = position::make_position_law(name);
      law->configure(position::PositionController::law_params_of(p), law_form(p.controller.form), true);
      position::PositionInput in;
      for (int k = 0; k < 10; ++k) {
        const Vector3 nu = law->step(in, 5e-3);
        INFO(name << " " << form);
        CHECK(std::abs(nu[0]) < 1e-12);
        CHECK(std::abs(nu[1]) < 1e-12);
        CHECK(nu[2] == Approx(p.vehicle.g));  // U_z = g: hover
      }
    }
  }
}

TEST_CASE("the estimated disturbance is cancelled only when the observer is on") {
  Profile p = load_profile("", {});
  auto law = attitude::make_attitude_law("ntsmc");
  attitude::AttitudeInput in;
  in.disturbance_hat = {2.0, 0.0, 0.0};
  law->configure(attitude::AttitudeController::law_params_of(p), LawForm::kPaper, true);
  CHECK(law->step(in, 1e-3)[0] == Approx(-2.0 * p.vehicle.jx));
  law->configure(attitude::AttitudeController::law_params_of(p), LawForm::kPaper, false);
  CHECK(law->step(in, 1e-3)[0] == Approx(0.0).margin(1e-12));
}

TEST_CASE("closed attitude loop converges from an offset, every law and form") {
  Profile p = load_profile("", {});
  for (const char* form : {"paper", "practical"}) {
    for (const char* name : kLawNames) {
      p.controller.form = form;
      p.controller.attitude = name;
      attitude::AttitudeController ctrl;
      ctrl.configure(p);
      plant::VehicleModel m;
      m.configure(p.vehicle, 4);
      RigidState s;
      s.position = {0, 0, 5};
      s.attitude = {0.3, -0.2, 0.4};
      m.reset(s);
      attitude::AttitudeInput in;
      in.setpoint.thrust_u1 = p.vehicle.mass_kg * p.vehicle.g;
      const double initial = s.attitude.norm();
      double worst_last_second = 0;
      for (int k = 0; k < 3000; ++k) {
        if (k >= 2000) worst_last_second = std::max(worst_last_second, m.state().attitude.norm());
        in.measured = m.state();
        in.sim_time = k * 1e-3;
        in.setpoint.sim_time = in.sim_time;
        in.sigma_bar = sigma_bar_of(m.rotor_speed());
        const auto out = ctrl.step(in, 1e-3);
        m.set_rotor_command(out.mix.rotor_speed);
        m.step(1e-3, Vector6::Zero(), nominal_drag(p.vehicle));
      }
      INFO(name << " " << form << " attitude " << m.state().attitude.transpose() << " rates " << m.state().euler_rates.transpose());
      // The paper form approaches zero like 1/t (the |e'|^(2-gamma) term has
      // infinite slope at e' = 0) and its supertwisting integral then winds up
      // into a slow oscillation: require a 30x reduction over the whole last second.
      CHECK(worst_last_second < initial / 30);
      if (form == std::string("practical")) CHECK(worst_last_second < 2e-3);
      CHECK(m.state().euler_rates.norm() < 2e-2);
    }
  }
}

TEST_CASE("controller swap: validated, applied at the next tick, bumpless") {
  Profile p = load_profile("", {});
  attitude::AttitudeController ctrl;
  ctrl.configure(p);
  std::string reason;
  CHECK_FALSE(ctrl.request("lqr", "", &reason));
  CHECK_THAT(reason, Catch::Contains("lqr"));
  // Gains in flight are validated on a profile (set_gain_key), then handed
  // to the controller as its laws' parameters.
  Profile gains = p;
  CHECK_FALSE(set_gain_key(gains, "gains.attitude.", "tau1", NAN, &reason));
  CHECK_FALSE(set_gain_key(gains, "gains.attitude.", "tau9", 1.0, &reason));
  // Gains are set as numbers, not through text: 6-decimal printing would make
  // 5.567e-5 0.000056 and 3e-7 zero.
  REQUIRE(set_gain_key(gains, "gains.attitude.", "kappa", 5.567e-5, &reason));
  REQUIRE(set_gain_key(gains, "gains.attitude.", "gains.practical.eps_sigma_attitude", 3e-7, &reason));
  CHECK_FALSE(set_gain_key(gains, "gains.attitude.", "kappa", 1e9, &reason));  // out of range: rejected, unchanged
  CHECK_THAT(reason, Catch::Contains("out of range"));
  ctrl.set_law_params(attitude::AttitudeController::law_params_of(gains));
  CHECK(ctrl.law_params().smc.kappa == 5.567e-5);
  CHECK(ctrl.law_params().practical.eps_sigma_attitude == 3e-7);
  ctrl.configure(p);
  CHECK(std::string(ctrl.active_law()) == "stntsmc");
  attitude::AttitudeInput in;
  in.measured.attitude = {0.05, 0, 0};
  in.setpoint.thrust_u1 = 7.26;
  const auto before = ctrl.step(in, 1e-3);
  REQUIRE(ctrl.request("pid", "", &reason));
  CHECK(std::string(ctrl.active_law()) == "stntsmc");  // not before the next tick
  const auto after = ctrl.step(in, 1e-3);
  CHECK(std::string(ctrl.active_law()) == "pid");
  CHECK((after.desired - before.desired).norm() < 1e-3 * before.desired.tail<3>().norm() + 1e-9);
}

TEST_CASE("attitude controller: a setpoint no newer one follows for 1.5 position periods is held still") {
  Profile p = load_profile("", {});
  const double att_dt = 1.0 / p.rates.attitude_hz, pos_dt = 1.0 / p.rates.position_hz;
  // Two controllers fed the same ticks: one with a moving setpoint's rate and
  // acceleration, one with the same setpoint at rest.
  attitude::AttitudeController moving, still;
  moving.configure(p);
  still.configure(p);
  attitude::AttitudeInput in;
  in.measured.position = {0, 0, 5};
  in.setpoint.thrust_u1 = p.vehicle.mass_kg * p.vehicle.g;
  in.setpoint.attitude = {0.05, -0.02, 0.0};
  attitude::AttitudeInput at_rest = in;
  in.setpoint.rate = {0.5, 0.3, 0.0};           // rad/s
  in.setpoint.acceleration = {2.0, -1.0, 0.0};  // rad/s^2
  // The setpoint made at t = 1 s arrives then and is the last for 20 ms.
  in.setpoint.sim_time = at_rest.setpoint.sim_time = 1.0;
  double diff_fresh = 0.0, diff_held = 0.0;
  for (int k = 0; k <= 20; ++k) {
    in.sim_time = at_rest.sim_time = 1.0 + k * att_dt;
    const attitude::AttitudeOutput a = moving.step(in, att_dt), b = still.step(at_rest, att_dt);
    const double age = k * att_dt;
    const Vector3 diff = a.desired.tail<3>() - b.desired.tail<3>();
    INFO("tick " << k << " age " << age);
    CHECK(a.setpoint_held == (age > 1.5 * pos_dt + 1e-9));
    if (age <= pos_dt) diff_fresh = std::max(diff_fresh, diff.norm());  // extrapolated along its rate
    // Held, both fly a setpoint at rest (the moving one where its
    // extrapolation stopped, ~3 mrad on): what is left of the difference is
    // that offset, not the feedforward (0.5 rad/s).
    if (k > 8) diff_held = std::max(diff_held, diff.norm());
  }
  INFO("torque difference fresh " << diff_fresh << " N m, held " << diff_held);
  CHECK(diff_fresh > 1e-2);  // the feedforward acts while the setpoint is current
  CHECK(diff_held < 0.1 * diff_fresh);
  // A constant delay is not a held setpoint: every position period a newer (late) one comes.
  attitude::AttitudeController delayed;
  delayed.configure(p);
  for (int k = 0; k <= 40; ++k) {
    in.sim_time = 2.0 + k * att_dt;
    in.setpoint.sim_time = 2.0 + std::floor(k * att_dt / pos_dt + 1e-9) * pos_dt - 0.020;  // 20 ms late
    CHECK_FALSE(delayed.step(in, att_dt).setpoint_held);
  }
}

TEST_CASE("command filter: its acceleration output is the derivative of its rate output, 0 at the rate limit") {
  // 1 rad step at the position rate (200 Hz), the default limits: the rate
  // saturates at 10 rad/s for most of the way.
  CommandFilter2 f;
  f.configure(100.0, 0.7, 10.0, 500.0);
  f.reset(0.0);
  const double dt = 0.005;
  int ticks_at_limit = 0;
  double max_abs_acc = 0.0;
  for (int k = 0; k < 100; ++k) {
    const double rate_before = f.rate();
    f.step(1.0, dt);
    max_abs_acc = std::max(max_abs_acc, std::abs(f.acceleration()));
    CHECK(std::abs(f.acceleration()) <= 500.0 + 1e-9);
    if (std::abs(f.rate()) >= 10.0 - 1e-12 && std::abs(rate_before) >= 10.0 - 1e-12) {
      ++ticks_at_limit;
      // Riding the rate limit, the setpoint does not accelerate: the attitude
      // law's feedforward must be 0 here, not acc_limit.
      CHECK(std::abs(f.acceleration()) < 1e-9);
    }
  }
  CHECK(ticks_at_limit >= 10);
  CHECK(max_abs_acc > 100.0);             // it does accelerate into and out of the ramp
  CHECK(f.value() == Approx(1.0).margin(1e-3));
  CHECK(std::abs(f.rate()) < 1e-2);
}

TEST_CASE("reference governor: idle at take-off and while tracking, then a bounded, leashed catch-up") {
  RecoveryParams rp;  // defaults: starts beyond 1 m, leash 0.3 m, 2 m/s^2, closing 1 m/s
  position::ReferenceGovernor g;
  g.configure(rp);
  const double dt = 0.005;
  ReferenceData ref;
  ref.position = {0, 0, 5};
  RigidState vehicle;  // on the ground, 5 m below: take-off, not a recovery
  CHECK(g.step(ref, vehicle, dt).position == ref.position);
  CHECK_FALSE(g.governing());
  vehicle.position = {0, 0, 4.9};  // tracking established
  CHECK(g.step(ref, vehicle, dt).position == ref.position);
  // The reference runs away at 1 m/s along x while the vehicle stays (an outage).
  ref.velocity = {1, 0, 0};
  double lead_max = 0.0, accel_max = 0.0;
  for (int i = 0; i < 600; ++i) {
    ref.position.x() += ref.velocity.x() * dt;
    const ReferenceData out = g.step(ref, vehicle, dt);
    if (!g.governing()) continue;  // the first metre is ordinary tracking
    lead_max = std::max(lead_max, (out.position - vehicle.position).norm());
    accel_max = std::max(accel_max, out.acceleration.norm());
  }
  CHECK(g.governing());
  CHECK(g.recoveries() == 1);
  CHECK(lead_max <= rp.leash_m + 1e-9);  // it waits for a vehicle that does not follow
  CHECK(accel_max <= rp.accel_m_s2 + 1e-9);
  // The vehicle follows the governed point perfectly: it catches the reference up and hands back.
  ReferenceData out = g.step(ref, vehicle, dt);
  int steps = 0;
  for (; g.governing() && steps < 20000; ++steps) {
    vehicle.position = out.position;
    vehicle.velocity = out.velocity;
    ref.position.x() += ref.velocity.x() * dt;
    out = g.step(ref, vehicle, dt);
    accel_max = std::max(accel_max, out.acceleration.norm());
  }
  INFO("caught up after " << steps * dt << " s");
  CHECK_FALSE(g.governing());
  CHECK(accel_max <= rp.accel_m_s2 + 1e-9);
  CHECK(out.position == ref.position);
  rp.error_m = 0.0;  // off
  g.configure(rp);
  vehicle.position = {0, 0, 4.9};
  g.step(ref, vehicle, dt);
  CHECK(g.step(ref, vehicle, dt).position == ref.position);
}

TEST_CASE("position controller: a measurement no newer than the last step's holds the output (no wind-up)") {
  Profile p = load_profile("", {});
  for (const char* name : kLawNames) {
    INFO(name);
    position::PositionController held, fresh;
    held.configure(p);
    fresh.configure(p);
    REQUIRE(held.request(name, "practical", nullptr));
    REQUIRE(fresh.request(name, "practical", nullptr));
    position::PositionInput in;
    in.measured.position = {0.0, 0.0, 4.9};  // 0.1 m below a 5 m hover reference
    in.measured.attitude = Vector3::Zero();
    in.reference.position = {0.2, 0.0, 5.0};
    held.reset(in.measured);
    fresh.reset(in.measured);
    in.sim_time = 0.005;
    const position::PositionOutput first = held.step(in, 5e-3);
    fresh.step(in, 5e-3);
    CHECK_FALSE(first.measurement_stale);
    for (int k = 0; k < 200; ++k) {  // 1 s of ticks on the same measurement (a cut link)
      const position::PositionOutput o = held.step(in, 5e-3);
      CHECK(o.measurement_stale);
      CHECK(o.thrust_u1 == first.thrust_u1);
      CHECK(o.virtual_accel == first.virtual_accel);
    }
    // The next measurement steps both alike: nothing was integrated meanwhile.
    in.sim_time = 0.010;
    const position::PositionOutput a = held.step(in, 5e-3), b = fresh.step(in, 5e-3);
    CHECK_FALSE(a.measurement_stale);
    CHECK(a.virtual_accel.isApprox(b.virtual_accel, 1e-12));
  }
}
