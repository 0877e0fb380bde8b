#include <catch2/catch.hpp>

#include "common/mixer.hpp"

using namespace quad;

TEST_CASE("mixer inverts the plus-frame map when nothing saturates") {
  VehicleParams v;
  attitude::Mixer mixer;
  mixer.configure(v, LimitParams{}.mixer_raise_ceiling_g);
  const Wrench desired(7.5, 0.02, -0.03, 0.004);
  const auto r = mixer.mix(desired);
  CHECK_FALSE(r.saturated);
  CHECK((r.achieved - desired).norm() < 1e-9);
  CHECK((wrench_from_rotor_speeds(v, r.rotor_speed) - desired).norm() < 1e-9);
}

TEST_CASE("under saturation roll/pitch keep priority over thrust, thrust over yaw") {
  VehicleParams v;
  attitude::Mixer mixer;
  mixer.configure(v, LimitParams{}.mixer_raise_ceiling_g);
  SECTION("a huge yaw request is cut, roll/pitch/thrust kept") {
    const Wrench desired(7.26, 0.05, 0.05, 1.0);
    const auto r = mixer.mix(desired);
    CHECK(r.saturated);
    CHECK(r.achieved[0] == Approx(desired[0]));
    CHECK(r.achieved[1] == Approx(desired[1]));
    CHECK(r.achieved[2] == Approx(desired[2]));
    CHECK(r.achieved[3] > 0);
    CHECK(r.achieved[3] < desired[3]);
  }
  SECTION("too much thrust: roll kept, thrust reduced") {
    const Wrench desired(30.0, 0.3, 0.0, 0.0);
    const auto r = mixer.mix(desired);
    CHECK(r.saturated);
    CHECK(r.achieved[1] == Approx(desired[1]));
    CHECK(r.achieved[0] < desired[0]);
  }
  SECTION("zero thrust with a roll request: roll kept by raising thrust") {
    const auto r = mixer.mix(Wrench(0.0, 0.1, 0.0, 0.0));
    CHECK(r.achieved[1] == Approx(0.1));
  }
  for (int i = 0; i < 4; ++i) {
    const auto r = mixer.mix(Wrench(50, 5, -5, 2));
    CHECK(r.rotor_speed[i] <= v.rotor_max_rad_s + 1e-9);
    CHECK(r.rotor_speed[i] >= 0);
  }
}

TEST_CASE("a NaN request yields finite rotor speeds") {
  attitude::Mixer mixer;
  mixer.configure(VehicleParams{}, LimitParams{}.mixer_raise_ceiling_g);
  const auto r = mixer.mix(Wrench(NAN, 0, 0, 0));
  CHECK(r.rotor_speed.allFinite());
  CHECK(r.saturated);
}

TEST_CASE("the collective is raised for roll/pitch only up to the ceiling") {
  VehicleParams v;
  attitude::Mixer mixer;
  const double ceiling_g = 0.8;
  mixer.configure(v, ceiling_g);
  const double weight = v.mass_kg * v.g;
  SECTION("a full-span torque request at little thrust: the vehicle is not lifted") {
    // What the climb-away looked like: U1 asked 2.18 N, roll/pitch at the limits,
    // and the old mixer gave mid-range thrust (9.28 N > 7.26 N weight).
    const auto r = mixer.mix(Wrench(2.18, 5.0, -5.0, 0.0));
    CHECK(r.saturated);
    CHECK(r.achieved[0] <= ceiling_g * weight + 1e-9);
    CHECK(r.achieved[0] >= 2.18 - 1e-9);
    CHECK(r.achieved[1] > 0.0);  // roll/pitch scaled, same signs
    CHECK(r.achieved[2] < 0.0);
    CHECK(r.achieved[1] == Approx(-r.achieved[2]));
  }
  SECTION("a small torque at zero thrust still fits under the ceiling") {
    const auto r = mixer.mix(Wrench(0.0, 0.1, 0.0, 0.0));
    CHECK(r.achieved[1] == Approx(0.1));
    CHECK(r.achieved[0] < ceiling_g * weight);
  }
  SECTION("above the ceiling the request itself is the bound: never more thrust than asked") {
    const double asked = 1.1 * weight;
    const auto r = mixer.mix(Wrench(asked, 3.0, 0.0, 0.0));
    CHECK(r.achieved[0] <= asked + 1e-9);
    CHECK(r.achieved[1] > 0.0);
  }
  SECTION("ceiling 0: no raise at all, like a mixer without air mode") {
    mixer.configure(v, 0.0);
    const auto r = mixer.mix(Wrench(0.0, 0.5, 0.0, 0.0));
    CHECK(r.achieved[0] <= 1e-9 + 4 * v.b_thrust * v.rotor_min_rad_s * v.rotor_min_rad_s);
  }
}
