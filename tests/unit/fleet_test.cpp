// The fleet's pure parts: vehicle names and their topics, fleet profiles and
// their validation, the grid, each vehicle's profile, and the fleet metrics
// on positions made up for the purpose.
#include <catch2/catch.hpp>
#include <cmath>

#include "common/config.hpp"
#include "common/fleet.hpp"
#include "common/topic_table.hpp"
#include "trajectory/trajectory_stage.hpp"

using namespace quad;

TEST_CASE("a vehicle's topics sit under its name, and are found back from it", "[fleet]") {
  CHECK(topics::vehicle_topic(topics::kTrueState.name, "") == "quad/plant/true_state");
  CHECK(topics::vehicle_topic(topics::kTrueState.name, "alpha") == "quad/alpha/plant/true_state");
  CHECK(topics::vehicle_topic(topics::kHealth.name, "v2") == "quad/v2/health");
  std::string vehicle = "x";
  CHECK(topics::find("quad/plant/true_state", &vehicle) == &topics::kTrueState);
  CHECK(vehicle.empty());
  CHECK(topics::find("quad/alpha/attitude/actuator_cmd", &vehicle) == &topics::kActuatorCmd);
  CHECK(vehicle == "alpha");
  CHECK(topics::find("quad/alpha/nothing/here") == nullptr);
  CHECK(topics::find("quad/Alpha/plant/true_state") == nullptr);  // not a vehicle name
  CHECK(topics::vehicle_name_fault("v1") == nullptr);
  CHECK(topics::vehicle_name_fault("") != nullptr);
  CHECK(topics::vehicle_name_fault("1v") != nullptr);
  CHECK(topics::vehicle_name_fault("a-b") != nullptr);
  CHECK(topics::vehicle_name_fault("plant") != nullptr);
  CHECK(topics::vehicle_name_fault(std::string(25, 'a')) != nullptr);
}

TEST_CASE("fleet profiles: duplicate names, close start points or places, bad names and fields exit with the key", "[fleet]") {
  auto error_of = [](const std::vector<std::string>& sets) -> std::string {
    try {
      Profile p = load_profile("", sets);
      validate(p);
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "";
  };
  CHECK(error_of({"fleet.vehicles=[{name: a, offset_m: [0, 0]}, {name: b, offset_m: [3, 0]}]"}).empty());
  CHECK_THAT(error_of({"fleet.vehicles=[{name: a}, {name: a, offset_m: [3, 0]}]"}), Catch::Contains("two vehicles are called 'a'"));
  CHECK_THAT(error_of({"fleet.vehicles=[{name: a, start_m: [0, 0], offset_m: [0, 0]}, {name: b, start_m: [0.4, 0], offset_m: [3, 0]}]"}),
             Catch::Contains("'a' and 'b' start 0.4 m apart"));
  CHECK_THAT(error_of({"fleet.vehicles=[{name: a, start_m: [0, 0]}, {name: b, start_m: [5, 0], offset_m: [0.5, 0]}]"}),
             Catch::Contains("have formation places 0.5 m apart"));
  CHECK_THAT(error_of({"fleet.vehicles=[{name: Bad}]"}), Catch::Contains("fleet.vehicles"));
  CHECK_THAT(error_of({"fleet.vehicles=[{name: a, speed: 3}]"}), Catch::Contains("unknown field 'speed'"));
  CHECK_THAT(error_of({"fleet.vehicles=[{name: a, offset_m: [1]}]"}), Catch::Contains("offset_m is [x, y]"));
  CHECK_THAT(error_of({"vehicle.name=sensors"}), Catch::Contains("vehicle.name"));
  // A start point defaults to the place.
  const Profile p = load_profile("", {"fleet.vehicles=[{name: a, offset_m: [2, 1]}]"});
  CHECK(p.fleet.vehicles.at(0).start_m == std::array<double, 2>{2, 1});
  // The whole profile round-trips through its YAML (the copy a run folder keeps).
  const Profile q = load_profile_text(profile_to_yaml(p), "test");
  CHECK(q.fleet.vehicles.at(0).name == "a");
  CHECK(q.fleet.vehicles.at(0).offset_m == std::array<double, 2>{2, 1});
}

TEST_CASE("the grid and each vehicle's profile", "[fleet]") {
  const auto g = fleet::grid(5, 2.0);
  REQUIRE(g.size() == 5);
  CHECK(g[0].name == "v1");
  CHECK(g[4].name == "v5");
  CHECK(g[2].offset_m == std::array<double, 2>{4, 0});  // 3 columns
  CHECK(g[3].offset_m == std::array<double, 2>{0, 2});
  CHECK(g[3].start_m == g[3].offset_m);
  Profile fp = load_profile("", {"seed=7"});
  fp.fleet.vehicles = g;
  const Profile v = fleet::vehicle_profile(fp, 3);
  CHECK(v.vehicle.name == "v4");
  CHECK(v.vehicle.offset_m == g[3].offset_m);
  CHECK(v.seed == 10);
  CHECK(v.fleet.vehicles.empty());
  // The 200 / 100 Hz loops' release spins off in a fleet, unless set otherwise.
  CHECK(fp.runtime.position_spin_us > 0);
  CHECK(v.runtime.position_spin_us == 0);
  CHECK(v.runtime.trajectory_spin_us == 0);
  CHECK(v.runtime.position_input_wake_us == 0);
  CHECK(v.runtime.trajectory_input_wake_us == 0);
  fp.runtime.position_spin_us = 30;
  CHECK(fleet::vehicle_profile(fp, 0).runtime.position_spin_us == 30);
  CHECK(fleet::vehicle_profile(fp, 0).runtime.trajectory_input_wake_us == fp.runtime.trajectory_input_wake_us);
}

TEST_CASE("a vehicle's reference: its start point at t = 0, its place in the formation after the take-off", "[fleet]") {
  Profile p = load_profile("", {"scenario.name=hover", "vehicle.start_m=[4, -2]", "vehicle.offset_m=[1, 1]"});
  trajectory::TrajectoryStage stage;
  stage.configure(p);
  const ReferenceData at0 = stage.step(0.0);
  CHECK(at0.position.x() == Approx(4));
  CHECK(at0.position.y() == Approx(-2));
  const ReferenceData after = stage.step(p.scenario.takeoff_time_s + 1.0);
  CHECK(after.position.x() == Approx(1));
  CHECK(after.position.y() == Approx(1));
  CHECK(after.position.z() == Approx(p.scenario.takeoff_height_m));
  CHECK(after.velocity.norm() == Approx(0).margin(1e-12));
}

TEST_CASE("a held reference rests where the mission was, and resuming continues the mission from there", "[fleet]") {
  Profile p = load_profile("", {"scenario.name=figure8"});
  trajectory::TrajectoryStage stage, mission;
  stage.configure(p);
  mission.configure(p);
  const double t_hold = 12.0, held_s = 3.0;
  const ReferenceData at_hold = mission.step(t_hold);
  REQUIRE(at_hold.velocity.norm() > 0.1);  // moving: the hold is seen
  CHECK(stage.hold(t_hold));
  CHECK_FALSE(stage.hold(t_hold + 0.5));  // already held
  for (double t : {t_hold, t_hold + 1.0, t_hold + held_s}) {
    const ReferenceData r = stage.step(t);
    CHECK((r.position - at_hold.position).norm() == Approx(0).margin(1e-12));
    CHECK(r.velocity.norm() == 0.0);
    CHECK(r.acceleration.norm() == 0.0);
    CHECK(r.yaw == at_hold.yaw);
    CHECK(r.sim_time == t);
  }
  CHECK(stage.resume(t_hold + held_s));
  CHECK_FALSE(stage.resume(t_hold + held_s));
  // From the resume on, the mission as it was, later by the time held.
  for (double dt : {0.0, 0.5, 4.0}) {
    const ReferenceData r = stage.step(t_hold + held_s + dt), m = mission.step(t_hold + dt);
    CHECK((r.position - m.position).norm() == Approx(0).margin(1e-12));
    CHECK((r.velocity - m.velocity).norm() == Approx(0).margin(1e-12));
  }
  CHECK_FALSE(stage.held());
}

TEST_CASE("the separation failsafe holds both vehicles of a pair under the bound, again after a release, and only with action hold", "[fleet]") {
  std::vector<FleetVehicle> v = fleet::grid(3, 3.0);  // v1 (0, 0), v2 (3, 0), v3 (0, 3)
  FleetParams bounds;
  bounds.min_separation_m = 1.0;
  fleet::SeparationFailsafe failsafe(v, bounds);
  std::vector<size_t> hold;
  // Not heard from yet: each at its start point, 3 m apart.
  CHECK(failsafe.check(0.0, &hold).empty());
  CHECK(hold.empty());
  failsafe.set_position(0, {0, 0, 2});
  failsafe.set_position(1, {0.5, 0, 2});  // v2 within 0.5 m of v1
  failsafe.set_position(2, {0, 3, 2});
  const auto& events = failsafe.check(0.02, &hold);
  REQUIRE(events.size() == 1);
  CHECK(events[0].first == "v1");
  CHECK(events[0].second == "v2");
  CHECK(events[0].distance_m == Approx(0.5));
  CHECK(hold == std::vector<size_t>{0, 1});
  CHECK(failsafe.held(0));
  CHECK_FALSE(failsafe.held(2));
  // Still close: no new event, nobody held twice.
  CHECK(failsafe.check(0.04, &hold).empty());
  CHECK(hold.empty());
  // v2 resumed by hand while still close: held again.
  failsafe.release(1);
  CHECK(failsafe.check(0.05, &hold).empty());
  CHECK(hold == std::vector<size_t>{1});
  // v3 comes close to v1 (held already): one new event, only v3 to hold.
  failsafe.set_position(2, {-0.6, 0, 2});
  CHECK(failsafe.check(0.06, &hold).size() == 1);
  CHECK(hold == std::vector<size_t>{2});
  // A non-finite position is ignored (the last one stands).
  failsafe.set_position(2, {std::nan(""), 0, 2});
  CHECK(failsafe.check(0.08, &hold).empty());
  CHECK(failsafe.summary().samples == 6);
  // Apart again (beyond the 5 %): released vehicles stay free.
  failsafe.set_position(1, {3, 0, 2});
  failsafe.set_position(2, {0, 3, 2});
  failsafe.release(0);
  failsafe.release(1);
  failsafe.release(2);
  CHECK(failsafe.check(0.10, &hold).empty());
  CHECK(hold.empty());
  CHECK_FALSE(failsafe.held(0));

  bounds.separation_action = "report";
  fleet::SeparationFailsafe reporter(v, bounds);
  reporter.set_position(1, {0.5, 0, 0});
  CHECK(reporter.check(0.0, &hold).size() == 1);
  CHECK(hold.empty());
  CHECK_FALSE(reporter.held(0));
}

TEST_CASE("fleet metrics: separation events, formation error and time to assemble", "[fleet]") {
  std::vector<FleetVehicle> v(2);
  v[0].name = "a";
  v[1].name = "b";
  v[1].offset_m = {2, 0};
  FleetParams bounds;
  bounds.min_separation_m = 1.0;
  bounds.assemble_tolerance_m = 0.1;
  fleet::FleetMetrics m(v, bounds, 1.0, 10.0);
  // b starts 0.5 m too close, holds its place from t = 2, then comes within 0.8 m twice.
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.1 * k;
    double bx = t < 2.0 ? 1.5 + 0.25 * t : 2.0;
    if ((t > 5.0 && t < 5.5) || (t > 7.0 && t < 7.3)) bx = 0.8;
    m.add(t, {Vector3(0, 0, 5), Vector3(bx, 0, 5)});
  }
  m.add(11.0, {Vector3(NAN, 0, 5), Vector3(2, 0, 5)});  // skipped
  const double assembled_at = m.summary().time_to_assemble_s;
  // Around the bound (a pair held at it): one event until 5 % beyond.
  for (double bx : {0.99, 1.01, 0.99, 1.04, 0.98, 1.06, 0.99}) m.add(12.0, {Vector3(0, 0, 5), Vector3(bx, 0, 5)});
  const fleet::FleetSummary s = m.summary();
  CHECK(s.samples == 108);
  REQUIRE(s.events.size() == 4);
  CHECK(s.events[2].distance_m == Approx(0.99));
  CHECK(s.events[3].distance_m == Approx(0.99));
  CHECK(s.min_separation_m == Approx(0.8));
  CHECK(s.closest_first == "a");
  CHECK(s.closest_second == "b");
  CHECK(s.events[0].t_s == Approx(5.1));
  CHECK(s.events[1].t_s == Approx(7.1));
  CHECK(s.events[0].distance_m == Approx(0.8));
  // Each vehicle is off its place by half the spacing's error; the largest 0.6 m at 0.8 m apart.
  CHECK(s.formation_error_max_m == Approx(0.6));
  CHECK(s.formation_error_m > 0.0);
  CHECK(assembled_at == Approx(7.3));  // within 0.1 m from then on
  CHECK(s.time_to_assemble_s == -1.0);  // until out of formation again
  // One vehicle: no pairs, always in formation.
  fleet::FleetMetrics one({v[0]}, bounds, 0.0, 10.0);
  one.add(0.0, {Vector3(0, 0, 0)});
  CHECK(std::isinf(one.summary().min_separation_m));
  CHECK(one.summary().formation_error_max_m == 0.0);
  CHECK(one.summary().time_to_assemble_s == 0.0);
}
