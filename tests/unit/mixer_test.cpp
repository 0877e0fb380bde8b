#include <catch2/catch.hpp>

#include "attitude/mixer.hpp"

using namespace quad;

TEST_CASE("mixer inverts the plus-frame map when nothing saturates") {
  VehicleParams v;
  attitude::Mixer mixer;
  mixer.configure(v);
  const Wrench desired(7.5, 0.02, -0.03, 0.004);
  const auto r = mixer.mix(desired);
  CHECK_FALSE(r.saturated);
  CHECK((r.achieved - desired).norm() < 1e-9);
  CHECK((wrench_from_rotor_speeds(v, r.rotor_speed) - desired).norm() < 1e-9);
}

TEST_CASE("under saturation roll/pitch keep priority over thrust, thrust over yaw") {
  VehicleParams v;
  attitude::Mixer mixer;
  mixer.configure(v);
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
  mixer.configure(VehicleParams{});
  const auto r = mixer.mix(Wrench(NAN, 0, 0, 0));
  CHECK(r.rotor_speed.allFinite());
  CHECK(r.saturated);
}
