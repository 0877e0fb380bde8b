#include <catch2/catch.hpp>

#include "summary/summary_io.hpp"
#include <cmath>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "common/metrics.hpp"

using namespace quad;

TEST_CASE("RMSE, max and total variation over the window from known inputs") {
  MetricsAccumulator acc;
  acc.configure(1.0, 2.0);
  for (int k = 0; k <= 3000; ++k) {
    MetricSample s;
    s.t = k * 1e-3;
    s.position = {(k % 2) ? 0.1 : -0.1, 0.0, 0.0};  // RMSE 0.1, max 0.1
    s.reference = Vector3::Zero();
    s.attitude = Vector3::Zero();
    s.attitude_sp = {0, 0.01, 0};
    s.disturbance_true = Vector6::Zero();
    s.disturbance_hat = Vector6::Constant(0.5);
    s.wrench = {s.t, 0, 0, 0};  // U1 ramps 1 N/s
    acc.add(s);
  }
  const auto m = acc.summary();
  CHECK(m.rmse_m[0] == Approx(0.1));
  CHECK(m.max_m[0] == Approx(0.1));
  CHECK(m.rmse_m[1] == 0);
  CHECK(m.rmse_rad[1] == Approx(0.01));
  CHECK(m.observer_rmse[4] == Approx(0.5));
  CHECK(m.tv_per_s[0] == Approx(1.0));
  CHECK(m.samples == 1001);
  CHECK(m.verdict == "ok");
}

TEST_CASE("verdicts: diverged on NaN or a large error, limit_cycle on chattering torques") {
  auto run = [](auto make) {
    MetricsAccumulator acc;
    acc.configure(0.0, 1.0);
    for (int k = 0; k <= 1000; ++k) acc.add(make(k));
    return acc.summary().verdict;
  };
  auto base = [](int k) {
    MetricSample s;
    s.t = k * 1e-3;
    s.position = s.reference = s.attitude = s.attitude_sp = Vector3::Zero();
    s.disturbance_true = s.disturbance_hat = Vector6::Zero();
    s.wrench = Wrench::Zero();
    return s;
  };
  CHECK(run([&](int k) { auto s = base(k); if (k == 500) s.position.x() = NAN; return s; }) == "diverged");
  CHECK(run([&](int k) { auto s = base(k); s.position.x() = 3.0; return s; }) == "diverged");
  // Torque authority 1 N m: a +-0.05 N m zig-zag at 1 kHz is TV 100/s > 80/s; +-0.03 is 60/s.
  CHECK(run([&](int k) { auto s = base(k); s.wrench[1] = (k % 2) ? 0.05 : -0.05; return s; }) == "limit_cycle");
  CHECK(run([&](int k) { auto s = base(k); s.wrench[1] = (k % 2) ? 0.03 : -0.03; return s; }) == "ok");
  CHECK(run([&](int k) { auto s = base(k); s.rotor_saturated = k % 3 == 0; return s; }) == "limit_cycle");
  CHECK(run(base) == "ok");
  // Nothing in the window is no data, not a divergence.
  MetricsAccumulator empty;
  empty.configure(10.0, 20.0);
  for (int k = 0; k <= 1000; ++k) empty.add(base(k));  // all before the window
  CHECK(empty.summary().verdict == "no_data");
}

TEST_CASE("summary: a section added to the summary's object (the netns deployment's)") {
  using quad::summary::with_member;
  CHECK(with_member("{\n  \"a\": 1\n}\n", "deployment", "{\"hosts\": 2}\n") ==
        "{\n  \"a\": 1,\n  \"deployment\": {\"hosts\": 2}\n}\n");
  CHECK(with_member("{}", "k", " [1] ") == "{\n  \"k\": [1]\n}");
  CHECK(with_member("{\"a\": 1}", "k", "  \n") == "{\"a\": 1}");  // nothing to add
  CHECK(with_member("not json", "k", "1") == "not json");
  // A run folder's deployment.json is added; without one the summary is unchanged.
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("quad_dep_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  CHECK(quad::summary::with_deployment("{\"a\": 1}", dir.string()) == "{\"a\": 1}");
  quad::summary::write_text_file((dir / "deployment.json").string(), "{\"hosts\": 2}\n");
  CHECK(quad::summary::with_deployment("{\"a\": 1}", dir.string()) == "{\"a\": 1,\n  \"deployment\": {\"hosts\": 2}\n}");
  fs::remove_all(dir);
}
