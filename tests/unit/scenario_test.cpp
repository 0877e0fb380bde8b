// Closed-loop scenario results in quadsim (noise off, 1 kHz / 200 Hz unless said).
#include <catch2/catch.hpp>

#include "common/config.hpp"
#include "sim/simulation.hpp"

using namespace quad;

namespace {
MetricsSummary fly(const std::string& scenario, const std::string& law, bool observer, bool noise,
                   const std::string& form = "practical", std::vector<std::string> extra = {}) {
  std::vector<std::string> o = {"scenario.name=" + scenario, "controller.attitude=" + law,
                                "controller.position=" + law, std::string("controller.observer=") + (observer ? "true" : "false"),
                                std::string("sensors.noise=") + (noise ? "true" : "false"), "controller.form=" + form};
  o.insert(o.end(), extra.begin(), extra.end());
  Profile p = load_profile("", o);
  if (form == "paper") p.observer.output_lpf_hz = 0;
  return sim::Simulation(p).run().metrics;
}
double rmse_xyz(const MetricsSummary& m) { return std::sqrt(m.rmse_m[0] * m.rmse_m[0] + m.rmse_m[1] * m.rmse_m[1] + m.rmse_m[2] * m.rmse_m[2]); }
}  // namespace

TEST_CASE("hover: every law holds (0,0,5) after take-off") {
  for (const char* law : {"stntsmc", "ntsmc", "pid"}) {
    const auto m = fly("hover", law, true, false, "practical", {"scenario.duration_s=20", "scenario.window_s=[10,20]"});
    INFO(law);
    CHECK(m.verdict == "ok");
    CHECK(rmse_xyz(m) < 0.01);
  }
}

TEST_CASE("square: stntsmc with the observer beats ntsmc without it by a wide margin") {
  const auto with_do = fly("square", "stntsmc", true, false);
  const auto without = fly("square", "ntsmc", false, false);
  INFO("stntsmc+DO " << rmse_xyz(with_do) << " m, ntsmc " << rmse_xyz(without) << " m");
  CHECK(with_do.verdict == "ok");
  CHECK(without.verdict == "ok");
  CHECK(rmse_xyz(with_do) * 5 < rmse_xyz(without));
}

TEST_CASE("figure8: stntsmc with the observer beats ntsmc without it by a wide margin") {
  const auto with_do = fly("figure8", "stntsmc", true, false);
  const auto without = fly("figure8", "ntsmc", false, false);
  INFO("stntsmc+DO " << rmse_xyz(with_do) << " m, ntsmc " << rmse_xyz(without) << " m");
  CHECK(with_do.verdict == "ok");
  // y is dominated by the printed 0.8 m/s velocity jump at t = 10 s (ERRATA #16); x and z are not.
  CHECK(rmse_xyz(with_do) * 2 < rmse_xyz(without));
  CHECK(with_do.rmse_m[0] * 4 < without.rmse_m[0]);
  CHECK(with_do.rmse_m[2] * 4 < without.rmse_m[2]);
}

TEST_CASE("practical form: every law stays stable on both scenarios with sensor noise") {
  for (const char* scenario : {"square", "figure8"})
    for (const char* law : {"stntsmc", "ntsmc", "pid"}) {
      const auto m = fly(scenario, law, true, true);
      INFO(scenario << " " << law << " rmse " << rmse_xyz(m));
      CHECK(m.verdict == "ok");
      CHECK(rmse_xyz(m) < 0.2);
    }
}

TEST_CASE("paper form: the printed law chatters at the loop rate even with perfect sensing") {
  const auto paper = fly("square", "ntsmc", true, false, "paper");
  const auto practical = fly("square", "ntsmc", true, false, "practical");
  CHECK(paper.verdict == "limit_cycle");
  CHECK(paper.tv_per_s[3] > 20 * practical.tv_per_s[3]);  // yaw torque chattering
}

TEST_CASE("modelled latency of a few ms is tolerated (ERRATA practical notes)") {
  const auto square = fly("square", "stntsmc", true, true, "practical", {"controller.latency_ms=5"});
  CHECK(square.verdict == "ok");
  CHECK(rmse_xyz(square) < 0.01);
  // figure8's printed velocity jump at t = 10 s saturates tilt and torque: the
  // hardest case for latency (see gains.practical.eps_sigma_position).
  const auto figure8 = fly("figure8", "stntsmc", true, true, "practical", {"controller.latency_ms=5"});
  CHECK(figure8.verdict == "ok");
  CHECK(rmse_xyz(figure8) < 0.05);
}

TEST_CASE("a run is deterministic for a seed and differs across seeds") {
  const auto a = fly("square", "stntsmc", true, true, "practical", {"seed=5", "scenario.duration_s=15", "scenario.window_s=[10,15]"});
  const auto b = fly("square", "stntsmc", true, true, "practical", {"seed=5", "scenario.duration_s=15", "scenario.window_s=[10,15]"});
  const auto c = fly("square", "stntsmc", true, true, "practical", {"seed=6", "scenario.duration_s=15", "scenario.window_s=[10,15]"});
  CHECK(a.rmse_m == b.rmse_m);
  CHECK(a.rmse_m != c.rmse_m);
}
