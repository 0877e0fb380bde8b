#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "common/config.hpp"
#include "trajectory/trajectory.hpp"

using namespace quad;

namespace {
trajectory::Trajectory make(const std::string& name, const std::string& file = "") {
  ScenarioParams sc;
  sc.name = name;
  if (!file.empty()) sc.waypoints = read_waypoint_file(file);
  trajectory::Trajectory t;
  t.configure(sc);
  return t;
}
void check_derivatives(const trajectory::Trajectory& tr, double t0, double t1) {
  const double h = 1e-5;
  for (double t = t0; t < t1; t += 0.37) {
    const auto a = tr.sample(t - h), b = tr.sample(t + h), c = tr.sample(t);
    INFO("t = " << t);
    CHECK(((b.position - a.position) / (2 * h) - c.velocity).norm() < 1e-4);
    CHECK(((b.velocity - a.velocity) / (2 * h) - c.acceleration).norm() < 1e-4);
  }
}
}  // namespace

TEST_CASE("take-off: quintic from rest at the origin to z = 5 m over 5 s") {
  auto tr = make("hover");
  CHECK(tr.sample(0).position.norm() < 1e-12);
  CHECK(tr.sample(2.5).position.z() == Approx(2.5));
  CHECK(tr.sample(5).position.z() == Approx(5));
  CHECK(tr.sample(5).velocity.norm() < 1e-12);
  CHECK(tr.sample(30).position.z() == Approx(5));
  check_derivatives(tr, 0.1, 4.9);
}

TEST_CASE("figure8 follows eq. (25) after the take-off") {
  auto tr = make("figure8");
  const double t = 23.0, u = t - 10;
  const auto r = tr.sample(t);
  CHECK(r.position.x() == Approx(2 * (1 - std::cos(0.2 * u))));
  CHECK(r.position.y() == Approx(2 * std::sin(0.4 * u)));
  CHECK(r.position.z() == Approx(5));
  CHECK(tr.sample(10.0).velocity.y() == Approx(0.8));  // the printed velocity jump (ERRATA #16)
  check_derivatives(tr, 10.1, 49.9);
}

TEST_CASE("square visits its corners at the end of each 6 s leg") {
  auto tr = make("square");
  CHECK((tr.sample(16).position - Vector3(2, 0, 5)).norm() < 1e-12);
  CHECK((tr.sample(26).position - Vector3(2, 2, 5)).norm() < 1e-12);
  CHECK((tr.sample(36).position - Vector3(0, 2, 5)).norm() < 1e-12);
  CHECK((tr.sample(49).position - Vector3(0, 0, 5)).norm() < 1e-12);
  CHECK(tr.sample(13).velocity.x() > 0);
  check_derivatives(tr, 10.05, 49.0);
}

TEST_CASE("waypoint files: CSV and YAML, with clear errors") {
  const std::string csv = "/tmp/quad_wp_test.csv", yml = "/tmp/quad_wp_test.yaml", bad = "/tmp/quad_wp_bad.csv";
  std::ofstream(csv) << "t,x,y,z,yaw\n4,0,0,3\n10,1,2,3,0.5\n";
  std::ofstream(yml) << "waypoints:\n  - {t: 4, x: 0, y: 0, z: 3}\n  - {t: 10, x: 1, y: 2, z: 3, yaw: 0.5}\n";
  std::ofstream(bad) << "4,0,0\n";
  for (const auto& f : {csv, yml}) {
    auto tr = make("waypoints", f);
    CHECK((tr.sample(4).position - Vector3(0, 0, 3)).norm() < 1e-12);
    CHECK((tr.sample(10).position - Vector3(1, 2, 3)).norm() < 1e-12);
    CHECK(tr.sample(12).yaw == Approx(0.5));
  }
  CHECK_THROWS_WITH(make("waypoints", bad), Catch::Contains("line 1"));
  CHECK_THROWS_WITH(make("waypoints", "/nonexistent.csv"), Catch::Contains("cannot open"));
  CHECK_THROWS_WITH(make("circle"), Catch::Contains("unknown scenario"));
  for (auto f : {csv, yml, bad}) std::remove(f.c_str());
}
