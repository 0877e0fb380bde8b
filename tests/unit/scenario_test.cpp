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
