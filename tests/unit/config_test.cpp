#include <catch2/catch.hpp>
#include <cstdio>
#include <fstream>

#include "common/config.hpp"
#include "common/cpu_list.hpp"

using namespace quad;

TEST_CASE("defaults are Table 1 and Table 2") {
  Profile p = load_profile("", {});
  CHECK(p.vehicle.mass_kg == Approx(0.74));
  CHECK(p.gains.attitude.tau1 == Approx(500));
  CHECK(p.gains.position.tau2 == Approx(0.05));  // ERRATA #15
  CHECK(p.observer.gain_l[0] == Approx(50));
  CHECK(p.observer.gain_l[3] == Approx(6));
}

TEST_CASE("overrides (--set) change a value by its dotted key") {
  Profile p = load_profile("", {"gains.attitude.tau1=400", "observer.gain_l=[1,2,3,4,5,6]"});
  CHECK(p.gains.attitude.tau1 == Approx(400));
  CHECK(p.observer.gain_l[5] == Approx(6));
}

TEST_CASE("unknown keys, wrong types and out-of-range values name the key") {
  auto msg = [](std::vector<std::string> o) {
    try { load_profile("", o); } catch (const ConfigError& e) { return std::string(e.what()); }
    return std::string("no error");
  };
  CHECK_THAT(msg({"gains.attitude.tua1=3"}), Catch::Contains("gains.attitude.tua1") && Catch::Contains("unknown"));
  CHECK_THAT(msg({"gains.attitude.tau1=abc"}), Catch::Contains("gains.attitude.tau1") && Catch::Contains("number"));
  CHECK_THAT(msg({"gains.attitude.gamma=2.5"}), Catch::Contains("gains.attitude.gamma") && Catch::Contains("range"));
  CHECK_THAT(msg({"controller.attitude=lqr"}), Catch::Contains("lqr"));
  CHECK_THAT(msg({"rates.position_hz=300"}), Catch::Contains("divide"));
  CHECK_THAT(msg({"gains.attitude.tau1=nan"}), Catch::Contains("tau1"));
  CHECK_THAT(msg({"novalue"}), Catch::Contains("key=value"));
}

TEST_CASE("profile files: nested keys load, malformed and missing files fail clearly") {
  const std::string good = "/tmp/quad_config_test_good.yaml", bad = "/tmp/quad_config_test_bad.yaml",
                    unknown = "/tmp/quad_config_test_unknown.yaml";
  std::ofstream(good) << "gains:\n  position:\n    tau1: 42\nscenario:\n  name: square\n";
  std::ofstream(bad) << "gains: [unclosed\n";
  std::ofstream(unknown) << "gains:\n  positon:\n    tau1: 42\n";
  Profile p = load_profile(good, {});
  CHECK(p.gains.position.tau1 == Approx(42));
  CHECK(p.scenario.name == "square");
  CHECK_THROWS_WITH(load_profile(bad, {}), Catch::Contains("malformed"));
  CHECK_THROWS_WITH(load_profile(unknown, {}), Catch::Contains("gains.positon"));
  CHECK_THROWS_WITH(load_profile("/nonexistent/x.yaml", {}), Catch::Contains("cannot open"));
  // The YAML dump loads back to the same profile.
  const std::string dump = "/tmp/quad_config_test_dump.yaml";
  std::ofstream(dump) << profile_to_yaml(p);
  Profile q = load_profile(dump, {});
  CHECK(q.gains.position.tau1 == Approx(42));
  CHECK(q.scenario.name == "square");
  for (auto f : {good, bad, unknown, dump}) std::remove(f.c_str());
}

TEST_CASE("runtime.cpus: none, last, lists and ranges, malformed lists name the key") {
  CpuSpec s;
  std::string why;
  REQUIRE(parse_cpu_spec("", &s, &why));
  CHECK(s.none);
  REQUIRE(parse_cpu_spec("none", &s, &why));
  CHECK(s.none);
  REQUIRE(parse_cpu_spec("last", &s, &why));
  CHECK((!s.none && s.last && s.cpus.empty()));
  REQUIRE(parse_cpu_spec("3,0-1,1", &s, &why));
  CHECK(s.cpus == std::vector<int>{0, 1, 3});
  for (const char* bad : {"1,", "a", "2-1", "-1", "1;2", "0-99999", ","}) {
    INFO(bad);
    CHECK_FALSE(parse_cpu_spec(bad, &s, &why));
    CHECK_THAT(why, Catch::Contains(bad));
  }
  CHECK(load_profile("", {"runtime.cpus=0-1"}).runtime.cpus == "0-1");
  try {
    load_profile("", {"runtime.cpus=1,x"});
    FAIL("accepted a malformed CPU list");
  } catch (const ConfigError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Contains("runtime.cpus"));
  }
}

TEST_CASE("estimator keys: kind, dropout windows and the latency within the horizon") {
  auto error_of = [](std::vector<std::string> o) -> std::string {
    try { load_profile("", o); } catch (const ConfigError& e) { return std::string(e.what()); }
    return "";
  };
  CHECK(load_profile("", {}).estimator.kind == "none");
  const Profile p = load_profile("", {"estimator.kind=ekf", "estimator.mocap_dropouts=12:1000; 30.5:250"});
  CHECK(p.estimator.kind == "ekf");
  CHECK(load_profile("", {"estimator=ekf"}).estimator.kind == "ekf");  // docs/estimation.md's `estimator: ekf`
  CHECK(load_profile_text("estimator: ekf\n", "text").estimator.kind == "ekf");
  CHECK(load_profile_text("estimator:\n  kind: ekf\n  mocap_hz: 200\n", "text").estimator.mocap_hz == 200);
  CHECK(error_of({"estimator.kind=ukf"}).find("estimator.kind") != std::string::npos);
  CHECK(error_of({"estimator.mocap_dropouts=12-1000"}).find("estimator.mocap_dropouts") != std::string::npos);
  CHECK(error_of({"estimator.mocap_dropouts=12:abc"}).find("expected numbers") != std::string::npos);
  CHECK(error_of({"estimator.mocap_dropouts=-1:100"}).find(">= 0") != std::string::npos);
  CHECK(error_of({"estimator.kind=ekf", "estimator.mocap_latency_ms=30"}).find("estimator.horizon_ms") != std::string::npos);
  CHECK(error_of({"estimator.mocap_latency_ms=30"}).empty());  // kind none: the estimator's keys are not in use
  CHECK(error_of({"estimator.kind=ekf", "estimator.horizon_ms=100", "rates.sensors_hz=1000"}).find("100 IMU samples") == std::string::npos);
  CHECK(error_of({"estimator.kind=ekf", "estimator.horizon_ms=101"}).find("estimator.horizon_ms") != std::string::npos);
}
