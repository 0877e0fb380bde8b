// Closed-loop scenario results in quadsim (noise off, 1 kHz / 200 Hz unless said).
#include <catch2/catch.hpp>

#include "common/config.hpp"
#include "sim/simulation.hpp"

#include <functional>
#include <stdexcept>

using namespace quad;

namespace {
MetricsSummary fly(const std::string& scenario, const std::string& law, bool observer, bool noise,
                   const std::string& form = "practical", std::vector<std::string> extra = {},
                   const sim::FlightEvents& events = {},
                   const std::function<void(const sim::TickRecord&)>& on_tick = {}) {
  std::vector<std::string> o = {"scenario.name=" + scenario, "controller.attitude=" + law,
                                "controller.position=" + law, std::string("controller.observer=") + (observer ? "true" : "false"),
                                std::string("sensors.noise=") + (noise ? "true" : "false"), "controller.form=" + form};
  o.insert(o.end(), extra.begin(), extra.end());
  Profile p = load_profile("", o);
  return sim::Simulation(p).run(on_tick, events).metrics;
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

// A stalled process (a 20-50 ms VM pause, SIGSTOP) at figure8's velocity jump:
// the command filter rides its rate limit there, and any feedforward of an
// acceleration the setpoint does not have would overshoot the recovery's large
// tilt steps into a persistent y oscillation.
TEST_CASE("figure8 recovers from an attitude-controller stall at the velocity jump") {
  const auto stalled_for = [](double ms, const char* window) {
    sim::FlightEvents ev;
    ev.stalls.push_back({10.0, "attitude", ms});
    return fly("figure8", "stntsmc", true, true, "practical", {"scenario.duration_s=25", window}, ev);
  };
  // 20 ms (the common VM stall): the flight stays ok through the jump.
  const auto short_stall = stalled_for(20.0, "scenario.window_s=[10,25]");
  INFO("20 ms: " << short_stall.verdict << ", rmse " << rmse_xyz(short_stall) << " m");
  CHECK(short_stall.verdict == "ok");
  CHECK(rmse_xyz(short_stall) < 0.05);
  // 50 and 100 ms: a saturated transient of ~2 s, then back on the figure8.
  for (double ms : {50.0, 100.0}) {
    const auto whole = stalled_for(ms, "scenario.window_s=[10,25]");
    const auto after = stalled_for(ms, "scenario.window_s=[14,25]");
    INFO(ms << " ms: " << whole.verdict << " (rmse " << rmse_xyz(whole) << " m), from 14 s " << after.verdict
            << " (rmse " << rmse_xyz(after) << " m)");
    CHECK(whole.verdict != "diverged");
    CHECK(after.verdict == "ok");
    CHECK(rmse_xyz(after) < 0.02);
  }
}

TEST_CASE("stall injection: the plant's failsafe sees the commands stop, input-triggered loops wait for the sensors") {
  using plant::FailsafeMode;
  // 275 ms without actuator commands: hold after 20 ms, descent after 220 ms, normal again after.
  sim::FlightEvents ev;
  ev.stalls.push_back({8.0, "attitude", 275.0});
  double hold_from = -1, descent_from = -1, normal_again = -1;
  fly("hover", "stntsmc", true, false, "practical", {"scenario.duration_s=10", "scenario.window_s=[5,10]"}, ev,
      [&](const sim::TickRecord& r) {
        if (r.truth.failsafe == FailsafeMode::kHold && hold_from < 0) hold_from = r.t;
        if (r.truth.failsafe == FailsafeMode::kDescent && descent_from < 0) descent_from = r.t;
        if (descent_from > 0 && r.truth.failsafe == FailsafeMode::kNormal && normal_again < 0) normal_again = r.t;
      });
  CHECK(hold_from == Approx(8.021).margin(2e-3));
  CHECK(descent_from == Approx(8.221).margin(2e-3));
  CHECK(normal_again == Approx(8.275).margin(2e-3));

  // A sensors stall: no fresh measurement, estimate or command while it lasts (trigger=input) ...
  sim::FlightEvents sensors;
  sensors.stalls.push_back({6.0, "sensors", 30.0});
  int fresh_during = 0, estimates_after = 0;
  const auto watch = [&](const sim::TickRecord& r) {
    if (r.t >= 6.0 && r.t < 6.03) fresh_during += r.fresh_measurement + r.fresh_estimate;
    if (r.t >= 6.03 && r.t < 6.04) estimates_after += r.fresh_estimate;
  };
  fly("hover", "stntsmc", true, false, "practical", {"scenario.duration_s=7", "scenario.window_s=[5,7]"}, sensors, watch);
  CHECK(fresh_during == 0);
  CHECK(estimates_after == 10);
  // ... while timer-triggered loops go on with the last measurement.
  fresh_during = estimates_after = 0;
  fly("hover", "stntsmc", true, false, "practical",
      {"scenario.duration_s=7", "scenario.window_s=[5,7]", "runtime.trigger=timer"}, sensors, watch);
  CHECK(fresh_during == 30);

  sim::FlightEvents bad;
  bad.stalls.push_back({1.0, "plant", 10.0});
  CHECK_THROWS_AS(fly("hover", "stntsmc", true, false, "practical", {}, bad), std::invalid_argument);
}

TEST_CASE("clustered stalls (a VM's bad phase) no longer drive a noisy hover into oscillation") {
  // The reproduction of docs/timing.md#attribution: a loop stopped again and
  // again, each stall shorter than the failsafe's timeout. Before the bridge
  // and the held setpoint: 0.19 rad (attitude), 0.19 (sensors), 0.23 (position).
  struct Case { const char* component; double ms, period_s; int count; double bound_rad; };
  const auto max_tilt = [](const Case& c, std::vector<std::string> extra) {
    sim::FlightEvents ev;
    for (int i = 0; i < c.count; ++i) ev.stalls.push_back({8.0 + c.period_s * i, c.component, c.ms});
    double tilt = 0.0;
    extra.insert(extra.end(), {"scenario.duration_s=12", "scenario.window_s=[5,12]"});
    fly("hover", "stntsmc", true, true, "practical", extra, ev, [&](const sim::TickRecord& r) {
      if (r.t > 7.9) tilt = std::max({tilt, std::abs(r.truth.state.attitude[0]), std::abs(r.truth.state.attitude[1])});
    });
    return tilt;
  };
  for (const Case& c : {Case{"attitude", 20, 0.04, 25, 0.10}, Case{"sensors", 20, 0.04, 25, 0.10},
                        Case{"position", 40, 0.06, 25, 0.07}}) {
    const double tilt = max_tilt(c, {});
    INFO(c.component << " stalled " << c.ms << " ms every " << c.period_s * 1e3 << " ms: max tilt " << tilt << " rad");
    CHECK(tilt < c.bound_rad);
    if (std::string(c.component) != "position") {
      // Holding the last command's torque instead (no bridge) is what oscillated.
      const double held = max_tilt(c, {"failsafe.bridge_after_ms=0"});
      INFO("without the bridge " << held << " rad");
      CHECK(held > 1.5 * tilt);
    }
  }
}

TEST_CASE("outages that tumbled the vehicle before: 1 s attitude, 3 s sensors, 20 s position, level, no drift, lands") {
  struct Case { const char* component; double ms; };
  for (const Case c : {Case{"attitude", 1000.0}, Case{"sensors", 3000.0}, Case{"position", 20000.0}}) {
    sim::FlightEvents ev;
    const double t0 = 9.4, t1 = t0 + 1e-3 * c.ms;
    ev.stalls.push_back({t0, c.component, c.ms});
    double tilt_during = 0.0, tilt_after = 0.0, drift_max = 0.0, z_min = 10.0, vz_at_ground = 0.0, prev_vz = 0.0;
    bool finite = true, landed = false;
    Vector3 fault = Vector3::Zero();
    fly("figure8", "stntsmc", true, true, "practical", {"scenario.duration_s=32", "scenario.window_s=[5,32]"}, ev,
        [&](const sim::TickRecord& r) {
          finite = finite && r.truth.state.position.allFinite() && r.truth.state.attitude.allFinite();
          if (r.t < t0) { fault = r.truth.state.position; return; }
          const double tilt = std::acos(std::cos(r.truth.state.attitude[0]) * std::cos(r.truth.state.attitude[1])) * 57.29578;
          if (r.t < t1) {
            tilt_during = std::max(tilt_during, tilt);
            drift_max = std::max(drift_max, (r.truth.state.position - fault).head<2>().norm());
            z_min = std::min(z_min, r.truth.state.position.z());
          } else {
            tilt_after = std::max(tilt_after, tilt);
          }
          if (!landed && r.truth.state.position.z() <= 0.0) { landed = true; vz_at_ground = prev_vz; }
          prev_vz = r.truth.state.velocity.z();
        });
    INFO(c.component << " " << c.ms << " ms: tilt max " << tilt_during << " deg during, " << tilt_after << " after; drift "
                     << drift_max << " m, z min " << z_min << ", landed " << landed << " at " << vz_at_ground << " m/s");
    CHECK(finite);
    CHECK(tilt_during < 30.0);
    CHECK(drift_max < 2.0);
    if (landed) CHECK(std::abs(vz_at_ground) < 0.5);
    if (std::string(c.component) == "position") CHECK(z_min < 0.05);  // the attitude controller's own level descent
  }
}

// A component lost for good in the figure8 (the kill matrix's real-process
// kills, flown here at the figure8's speed): its last output stays published
// and nothing of it comes again. The vehicle never tumbles: without commands,
// measurements or setpoints it lands level near where the loss happened (the
// plant's failsafe, the attitude controller's level descent); without a
// reference the position controller holds the last one.
TEST_CASE("figure8: a component lost for the rest of the flight lands level near the loss, or holds without a reference") {
  for (const char* component : {"attitude", "sensors", "position", "trajectory"}) {
    sim::FlightEvents ev;
    const double t0 = 13.0;
    ev.stalls.push_back({t0, component, 60000.0});
    double tilt_max = 0.0, vz_at_ground = 0.0, prev_vz = 0.0;
    bool finite = true, landed = false;
    Vector3 at_loss = Vector3::Zero(), at_ground = Vector3::Zero(), end = Vector3::Zero(), v_end = Vector3::Zero();
    fly("figure8", "stntsmc", true, true, "practical",
        {"scenario.duration_s=28", "scenario.window_s=[5,28]", "failsafe.descent_rate_m_s=1.0"}, ev,
        [&](const sim::TickRecord& r) {
          const auto& x = r.truth.state;
          finite = finite && x.position.allFinite() && x.attitude.allFinite();
          if (r.t < t0) { at_loss = x.position; return; }
          tilt_max = std::max(tilt_max, std::acos(std::cos(x.attitude[0]) * std::cos(x.attitude[1])) * 57.29578);
          if (!landed && x.position.z() <= 1e-6) { landed = true; vz_at_ground = prev_vz; at_ground = x.position; }
          prev_vz = x.velocity.z();
          end = x.position;
          v_end = x.velocity;
        });
    const double drift = (at_ground - at_loss).head<2>().norm();
    INFO(component << " lost at t=" << t0 << ": tilt max " << tilt_max << " deg, landed " << landed << " " << drift
                   << " m from the loss at " << vz_at_ground << " m/s; end " << end.transpose() << ", v " << v_end.transpose());
    CHECK(finite);
    CHECK(tilt_max < 45.0);  // the kill matrix's bound
    if (std::string(component) == "trajectory") {
      CHECK_FALSE(landed);
      CHECK(v_end.norm() < 0.2);  // holding still on the last reference
      CHECK(end.z() > 1.0);
    } else {
      REQUIRE(landed);
      CHECK(drift < 2.0);
      CHECK(std::abs(vz_at_ground) < 0.5);
    }
  }
}

// The climb-away (docs/fault-tolerance.md#mixer): after a 3 s attitude outage in a hover the
// vehicle came back 1.3 m low and climbing; the position law asked its 0.3 g
// thrust floor to brake, the torque-saturated mixer gave mid-range thrust
// (9.28 N, weight 7.26 N) and the vehicle climbed to 46 m.
TEST_CASE("after a long outage the recovery never climbs away") {
  for (double ms : {2000.0, 3000.0, 5000.0}) {
    sim::FlightEvents ev;
    ev.stalls.push_back({10.0, "attitude", ms});
    double z_max_after = 0.0, z_end = 0.0;
    const double t_back = 10.0 + 1e-3 * ms;
    fly("hover", "stntsmc", true, true, "practical", {"scenario.duration_s=30"}, ev, [&](const sim::TickRecord& r) {
      if (r.t > t_back) z_max_after = std::max(z_max_after, r.truth.state.position.z());
      z_end = r.truth.state.position.z();
    });
    INFO(ms << " ms outage: z max after it " << z_max_after << " m, z at the end " << z_end << " m");
    CHECK(z_max_after < 5.5);  // the hover is at 5 m
    CHECK(std::abs(z_end - 5.0) < 0.1);
  }
}

// The recovery after an outage (docs/fault-tolerance.md#failsafe): the vehicle comes back
// metres behind figure8's moving reference. Tracking that error at once swung
// it between the per-axis tilt limits (40-50 deg); the position controller's
// reference governor closes the gap with a bounded acceleration instead.
TEST_CASE("after an outage at figure8 the recovery stays moderate and catches the reference up") {
  for (double ms : {1000.0, 2000.0}) {
    sim::FlightEvents ev;
    const double t0 = 12.0, t1 = t0 + 1e-3 * ms;
    ev.stalls.push_back({t0, "attitude", ms});
    double tilt_after = 0.0, error_at_return = 0.0, error_end = 0.0;
    const auto m = fly("figure8", "stntsmc", true, true, "practical", {"scenario.duration_s=32", "scenario.window_s=[5,32]"},
                       ev, [&](const sim::TickRecord& r) {
                         if (r.t < t1) return;
                         const double tilt = std::acos(std::cos(r.truth.state.attitude[0]) * std::cos(r.truth.state.attitude[1])) * 57.29578;
                         tilt_after = std::max(tilt_after, tilt);
                         const double e = (r.reference.position - r.truth.state.position).norm();
                         if (error_at_return == 0.0) error_at_return = e;
                         error_end = e;
                       });
    INFO(ms << " ms outage: error " << error_at_return << " m at the return, tilt max after it " << tilt_after
            << " deg, error at the end " << error_end << " m, verdict " << m.verdict);
    CHECK(error_at_return > 0.4);  // a real recovery, not a blip
    CHECK(tilt_after < 30.0);
    CHECK(error_end < 0.05);       // back on the figure8
  }
}

// The vehicle-ground link (docs/hosts-and-links.md#the-link-in-quadsim, components/common/link_model.hpp).
TEST_CASE("link: a clean link is no link, a short delay flies, a cut descends level on the spot and a restore flies again") {
  const MetricsSummary plain = fly("figure8", "stntsmc", true, true);
  const MetricsSummary zero = fly("figure8", "stntsmc", true, true, "practical", {"link.delay_ms=0"});
  CHECK(zero.rmse_m == plain.rmse_m);  // the model off: to the digit
  const MetricsSummary slow = fly("figure8", "stntsmc", true, true, "practical", {"link.delay_ms=5", "link.jitter_ms=1", "link.loss_percent=1"});
  INFO("delay 5 ms 1 ms loss 1 %: rmse " << rmse_xyz(slow) << " m, verdict " << slow.verdict);
  CHECK(slow.verdict == "ok");
  CHECK(rmse_xyz(slow) < 2.0 * rmse_xyz(plain));

  // Hover at 5 m; the link is cut at 10 s for 4 s, then restored.
  sim::FlightEvents ev;
  ev.links = {{10.0, LinkParams{0.0, 0.0, 100.0}}, {14.0, LinkParams{}}};
  double z_at_cut = 0.0, z_min = 10.0, tilt_max = 0.0, drift = 0.0, z_end = 0.0;
  Vector3 at_cut = Vector3::Zero();
  fly("hover", "stntsmc", true, true, "practical", {"scenario.duration_s=24", "scenario.window_s=[5,24]"}, ev,
      [&](const sim::TickRecord& r) {
        if (r.t < 10.0) { at_cut = r.truth.state.position; z_at_cut = at_cut.z(); return; }
        const double tilt = std::acos(std::cos(r.truth.state.attitude[0]) * std::cos(r.truth.state.attitude[1])) * 57.29578;
        tilt_max = std::max(tilt_max, tilt);
        if (r.t < 14.0) {
          z_min = std::min(z_min, r.truth.state.position.z());
          drift = std::max(drift, (r.truth.state.position - at_cut).head<2>().norm());
        }
        z_end = r.truth.state.position.z();
      });
  INFO("cut at z " << z_at_cut << ": z min " << z_min << " during, drift " << drift << " m, tilt max " << tilt_max << " deg, z at the end " << z_end);
  CHECK(z_min < z_at_cut - 0.5);      // the attitude controller's own descent after its setpoint timeout
  CHECK(drift < 0.3);                 // over the spot
  CHECK(tilt_max < 20.0);             // level
  CHECK(std::abs(z_end - 5.0) < 0.2); // the restored link flies the hover again
}

TEST_CASE("estimator in the loop: every law flies figure8 on the EKF's estimate, a 1 s mocap dropout does not lose it") {
  for (const char* law : {"stntsmc", "ntsmc", "pid"}) {
    Profile p = load_profile("", {"scenario.name=figure8", std::string("controller.attitude=") + law,
                                  std::string("controller.position=") + law, "estimator.kind=ekf"});
    const sim::SimResult r = sim::Simulation(p).run();
    INFO(law << ": RMSE " << rmse_xyz(r.metrics) << " m, estimate position RMSE " << r.estimator.rmse_position_m
              << " m, NEES " << r.estimator.nees_mean);
    CHECK(r.metrics.verdict == "ok");
    CHECK(r.estimator.kind == "ekf");
    CHECK(r.estimator.rmse_position_m < 0.003);   // ~1 mm motion capture, fused
    CHECK(r.estimator.rmse_attitude_rad < 0.01);
    CHECK(r.estimator.nees_mean > 5.0);           // neither blind nor wildly over-confident
    CHECK(r.estimator.nees_mean < 45.0);
    CHECK(r.estimator.counters.mocap_fused > 3500);
  }
  Profile p = load_profile("", {"scenario.name=figure8", "estimator.kind=ekf", "estimator.mocap_dropouts=20:1000"});
  double worst = 0;
  const sim::SimResult r = sim::Simulation(p).run([&](const sim::TickRecord& t) {
    if (t.t >= 20.0 && t.t < 21.5 && t.fresh_measurement)
      worst = std::max(worst, (t.measured.state.position - t.truth.state.position).norm());
  });
  INFO("worst estimate error in the dropout " << worst << " m");
  CHECK(r.metrics.verdict == "ok");
  CHECK(worst < 0.3);
}
