// quadsim: the in-process runner (docs/quadsim.md). Same cores as
// the distributed nodes, simulated clock, deterministic for a seed.
#include <array>
#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <functional>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/config.hpp"
#include "common/law_table.hpp"
#include "common/link_model.hpp"
#include "common/fleet.hpp"
#include "sim/batch.hpp"
#include "sim/fleet_sim.hpp"
#include "sim/sweep.hpp"
#include "sim/mcap_sink.hpp"
#include "sim/simulation.hpp"
#include "summary/summary_io.hpp"

using namespace quad;

namespace {

const char* kUsage = R"(usage: quadsim [options]
  --scenario NAME        hover | square | figure8 | waypoints        (default: profile's)
  --controller LAW       stntsmc | ntsmc | pid, for attitude and position
  --controllers A,B,..   run each law and print one comparison table
  --form paper|practical the law as printed (with errata) or regularised (default practical)
  --observer on|off      use the disturbance observer's estimate in the laws (default on)
  --noise on|off         sensor noise (default on)
  --estimator ekf|none   ekf: the controllers fly on the EKF's estimate from the IMU and motion capture
                         (estimator.* keys, docs/estimation.md); none: on full-state noise (the paper)
  --att-hz N --pos-hz N  loop rates (must divide the plant rate, 1000 Hz)
  --latency-ms X         modelled actuator-path latency (attitude -> plant, on the vehicle)
  --netem "SPEC"         the vehicle-ground link in netem's syntax, e.g. "delay 5ms 1ms loss 1%"
                         (one-way delay, uniform jitter, loss; docs/hosts-and-links.md#the-link-in-quadsim; link.* keys)
  --link-delay-ms X      one-way delay of the vehicle-ground link, each direction
  --jitter-ms X          its jitter (uniform in [-X, +X] around the delay)
  --loss PCT             its loss, percent of samples
  --link-at T:"SPEC"     change the link at sim time T to SPEC (netem syntax; "loss 100%" cuts it,
                         "" restores a clean link; repeatable, in time order)
  --duration S           scenario length [s]
  --seed N               random seed (noise, random drag)
  --seeds A..B           Monte Carlo over seeds A..B: mean, std, worst per metric
  --jobs J               runs of a comparison, Monte Carlo or sweep on J threads (default: every
                         core); the output is the same for any J; Ctrl-C stops and prints what is done
  --sweep KEY=A:B:N      fly a grid: N values of a numeric profile key from A to B (or KEY=V1,V2,...);
                         repeatable (the cross product), crossed with --seeds; --out DIR writes
                         DIR/sweep.csv (a row per point and seed) and DIR/sweep_points.csv (per point)
  --sample N             with --sweep KEY=A:B ranges: N points of a Latin hypercube instead of the grid
  --points A..B          fly only the sweep's points A..B (a shard: tools/sweep.py); --count-points
                         prints how many points the sweep has and exits
  --vehicles N           fly a fleet of N vehicles v1..vN on a grid at fleet.spacing_m (a profile's
                         fleet.vehicles list: that fleet), each its own seed (seed + i), on --jobs
                         threads; prints each vehicle and the fleet (separation, formation error);
                         --out DIR writes DIR/summary.json and DIR/vehicles/NAME/ (docs/fleet.md)
  --list-vehicles        print the fleet's vehicle names, one a line (none for one vehicle), and exit
  --dump-vehicle NAME    print that fleet vehicle's complete profile as YAML and exit (deploy/up.sh)
  --vehicle NAME         the vehicle's name (vehicle.name: its topics in a recording under quad/NAME/)
  --profile FILE         YAML profile (deploy/profiles/*.yaml); without it the built-in defaults
  --set key=value        override any profile key (repeatable); --help-keys lists them
  --dump-profile         print the complete profile (after overrides) as YAML and exit
  --out DIR              write DIR/summary.json and DIR/profile.yaml
  --trace FILE.csv       write a CSV trace of the run (time, truth, reference, commands, estimates)
  --trace-hz N           trace rate (default 100 Hz)
  --swap T:COMP:LAW      swap a controller in flight at sim time T (COMP attitude|position; repeatable)
  --stall T:COMP:MS      stop a component for MS ms at sim time T, as a stalled process (COMP sensors|
                         observer|trajectory|position|attitude; the plant's failsafe acts; repeatable)
  --swap-matrix          mid-figure8 swap (t = 25 s) for every pair of laws: command step and
                         position excursion against the same flight without a swap
  --link-margins         each law's largest link delay, jitter and loss with verdict ok (docs/hosts-and-links.md#the-link-in-quadsim)
  --quiet                only the summary line
exit codes: 0 ok, 1 run failed (diverged in a single run), 2 bad arguments, 130 interrupted (what was done printed)
)";

struct Options {
  std::string profile_file, out_dir, controllers, seeds, trace;
  std::vector<std::string> overrides;
  bool quiet = false, dump = false, swap_matrix = false, link_margins = false;
  sim::FlightEvents events;  // --swap, --stall
  double trace_hz = 100.0;
  int jobs = 0;  // 0: every core
  std::vector<std::string> sweeps;  // --sweep
  long samples = 0;                 // --sample
  std::string point_range;          // --points A..B
  bool count_points = false;        // --count-points
  long vehicles = 0;                // --vehicles N
  bool list_vehicles = false;       // --list-vehicles
  std::string dump_vehicle;         // --dump-vehicle NAME
};

std::atomic<bool> g_interrupted{false};
void on_interrupt(int) { g_interrupted.store(true); }

[[noreturn]] void usage_error(const std::string& msg) { cli::usage_error("quadsim", msg, kUsage); }

std::string onoff(const std::string& flag, const std::string& v) {
  if (v != "on" && v != "off") usage_error(flag + " expects on or off, got '" + v + "'");
  return v == "on" ? "true" : "false";
}

struct RunOutcome {
  std::string law;
  unsigned long seed;
  sim::SimResult result;
};

RunOutcome run_one(Profile p, const std::string& law, unsigned long seed, const std::string& trace_file = "",
                   double trace_hz = 100.0, const sim::FlightEvents& events = {}) {
  if (!law.empty()) p.controller.attitude = p.controller.position = law;
  p.seed = seed;
  sim::Simulation sim(p);
  if (trace_file.empty()) return {law.empty() ? p.controller.attitude : law, seed, sim.run({}, events)};
  FILE* f = std::fopen(trace_file.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write trace '" + trace_file + "'");
  std::fprintf(f, "t,x,y,z,phi,theta,psi,xd,yd,zd,phid,thetad,psid,u1,uphi,utheta,upsi,"
                  "d_x,d_y,d_z,d_phi,d_theta,d_psi,dhat_x,dhat_y,dhat_z,dhat_phi,dhat_theta,dhat_psi,w1,w2,w3,w4,"
                  "u1_des,uphi_des,utheta_des,upsi_des,failsafe\n");
  long tick = 0;
  const long every = std::max(1L, std::lround(p.rates.plant_hz / trace_hz));
  auto result = sim.run([&](const sim::TickRecord& r) {
    if (tick++ % every) return;
    std::fprintf(f, "%.3f", r.t);
    auto put = [&](const auto& v, int n) { for (int i = 0; i < n; ++i) std::fprintf(f, ",%.6g", v[i]); };
    put(r.truth.state.position, 3); put(r.truth.state.attitude, 3); put(r.reference.position, 3); put(r.setpoint.attitude, 3);
    put(r.command.mix.achieved, 4); put(r.truth.environment.lumped, 6); put(r.disturbance_hat, 6); put(r.truth.rotor_speed, 4);
    put(r.command.desired, 4); std::fprintf(f, ",%d", static_cast<int>(r.truth.failsafe));
    std::fputc('\n', f);
  }, events);
  std::fclose(f);
  return {law.empty() ? p.controller.attitude : law, seed, result};
}

void print_summary(const Profile& p, const RunOutcome& r, bool quiet) {
  const auto& m = r.result.metrics;
  if (quiet) {
    std::printf("%s %s rmse_m %.4f %.4f %.4f verdict %s %.0fx\n", p.scenario.name.c_str(), r.law.c_str(), m.rmse_m[0],
                m.rmse_m[1], m.rmse_m[2], m.verdict.c_str(), r.result.realtime_factor);
    return;
  }
  std::printf("quadsim: %s / %s (%s, observer %s, noise %s), seed %lu\n", p.scenario.name.c_str(), r.law.c_str(),
              p.controller.form.c_str(), p.controller.observer ? "on" : "off", p.sensors.noise ? "on" : "off", r.seed);
  std::printf("  window            %.1f .. %.1f s (%ld samples)\n", m.window_s[0], m.window_s[1], m.samples);
  std::printf("  position RMSE     x %.4f  y %.4f  z %.4f m   (max %.4f %.4f %.4f)\n", m.rmse_m[0], m.rmse_m[1],
              m.rmse_m[2], m.max_m[0], m.max_m[1], m.max_m[2]);
  std::printf("  attitude RMSE     phi %.5f  theta %.5f  psi %.5f rad\n", m.rmse_rad[0], m.rmse_rad[1], m.rmse_rad[2]);
  std::printf("  observer RMSE     x %.3f y %.3f z %.3f  phi %.3f theta %.3f psi %.3f\n", m.observer_rmse[0],
              m.observer_rmse[1], m.observer_rmse[2], m.observer_rmse[3], m.observer_rmse[4], m.observer_rmse[5]);
  std::printf("  input TV /s       U1 %.3f N  Uphi %.4f  Utheta %.4f  Upsi %.5f N m   saturated %.1f %%\n",
              m.tv_per_s[0], m.tv_per_s[1], m.tv_per_s[2], m.tv_per_s[3], 100 * m.saturation_fraction);
  if (r.result.link_active)
    std::printf("  link              delay %.2f ms, jitter %.2f ms, loss %.2f %%: %llu samples sent, %llu lost\n",
                p.link.delay_ms, p.link.jitter_ms, p.link.loss_percent,
                static_cast<unsigned long long>(r.result.link_sent), static_cast<unsigned long long>(r.result.link_lost));
  if (r.result.estimator.kind != "none") {
    const auto& e = r.result.estimator;
    std::printf("  estimator         %s: RMSE position %.4f m, velocity %.4f m/s, attitude %.5f rad, gyro bias %.5f rad/s;"
                " NEES %.1f (15 if consistent); mocap fused %lu, gated %lu\n",
                e.kind.c_str(), e.rmse_position_m, e.rmse_velocity_mps, e.rmse_attitude_rad, e.rmse_gyro_bias_radps,
                e.nees_mean, e.counters.mocap_fused, e.counters.mocap_gated);
  }
  for (size_t i = 0; i < r.result.events.size() && i < 8; ++i)
    std::printf("  %s t=%.3f %s\n", i == 0 ? "events           " : "                 ", r.result.events[i].t_s,
                r.result.events[i].text.c_str());
  if (r.result.events.size() > 8) std::printf("                    ... %zu in all (summary.json)\n", r.result.events.size());
  std::printf("  speed             %.1f s simulated in %.3f s wall: %.0fx real time\n", r.result.sim_time_s,
              r.result.wall_time_s, r.result.realtime_factor);
  std::printf("  verdict           %s\n", m.verdict.c_str());
}

// The run folder's summary.json and profile.yaml of one vehicle's flight; a
// fleet's vehicle has no speed of its own (the fleet's threads flew them all).
void write_vehicle_outputs(const Options& o, const Profile& p, const RunOutcome& r, bool with_speed = true) {
  if (o.out_dir.empty()) return;
  summary::make_directories(o.out_dir);
  JsonWriter j;
  j.begin_object();
  summary::RunMeta meta{p.scenario.name, r.law, "inprocess", p.controller.form, p.controller.observer, p.sensors.noise,
                    r.seed, p.scenario.duration_s};
  summary::write_summary_fields(j, meta, r.result.metrics);
  if (with_speed)
    j.begin_object("speed").value("wall_time_s", r.result.wall_time_s).value("realtime_factor", r.result.realtime_factor).end_object();
  if (r.result.link_active) {
    j.begin_object("link").value("delay_ms", p.link.delay_ms).value("jitter_ms", p.link.jitter_ms)
        .value("loss_percent", p.link.loss_percent).value("sent", static_cast<unsigned long long>(r.result.link_sent))
        .value("lost", static_cast<unsigned long long>(r.result.link_lost)).end_object();
  }
  summary::write_estimator(j, r.result.estimator);
  j.begin_array("events");  // as the recorder's: what the stages reported
  char event[160];
  for (const sim::SimEvent& e : r.result.events) {
    std::snprintf(event, sizeof event, "t=%.3f %s", e.t_s, e.text.c_str());
    j.value(nullptr, event);
  }
  j.end_array();
  j.end_object();
  summary::write_text_file(o.out_dir + "/summary.json", j.str() + "\n");
  summary::write_text_file(o.out_dir + "/profile.yaml", profile_to_yaml(p));
}

void write_outputs(const Options& o, const Profile& p, const RunOutcome& r) {
  if (o.out_dir.empty()) return;
  write_vehicle_outputs(o, p, r);
  std::printf("  wrote             %s/summary.json\n", o.out_dir.c_str());
}

// Mid-flight swap of both controllers from law A to law B at t_swap: the step
// in the commanded wrench at the swap tick (against the tick before) and the
// position error excursion over the next 3 s beyond the no-swap flight's.
int swap_matrix(const Options& o, Profile p) {
  const double t_swap = 25.0;
  const auto& laws = kLawNames;
  auto fly = [&](const char* from, const char* to, double* du1, double* dtorque, double* max_err) {
    Profile q = p;
    q.controller.attitude = q.controller.position = from;
    sim::Simulation sim(q);
    Wrench before = Wrench::Zero();
    *du1 = *dtorque = *max_err = 0.0;
    sim::FlightEvents events;
    if (to) events.swaps = {{t_swap, "attitude", to}, {t_swap, "position", to}};
    const auto res = sim.run([&](const sim::TickRecord& r) {
      if (std::abs(r.t - (t_swap - 1e-3)) < 5e-4) before = r.command.desired;
      if (std::abs(r.t - t_swap) < 5e-4) {
        *du1 = std::abs(r.command.desired[0] - before[0]);
        *dtorque = (r.command.desired.tail<3>() - before.tail<3>()).cwiseAbs().maxCoeff();
      }
      if (r.t >= t_swap && r.t <= t_swap + 3.0) *max_err = std::max(*max_err, (r.truth.state.position - r.reference.position).norm());
    }, events);
    return res.metrics.verdict;
  };
  std::printf("quadsim: swap both controllers at t = %.0f s of figure8 (%s form, noise %s)\n", t_swap,
              p.controller.form.c_str(), p.sensors.noise ? "on" : "off");
  std::printf("%-8s -> %-8s | %10s %12s | %12s %12s | %s\n", "from", "to", "dU1_N", "dtorque_Nm", "typ_dtorque", "excursion_mm", "verdict");
  JsonWriter j;
  j.begin_object().value("t_swap_s", t_swap).begin_array("swaps");
  // No-swap flights of every law: their own error over the same 3 s.
  double base_tq[3], base_err[3], unused;
  for (int i = 0; i < 3; ++i) fly(laws[i], nullptr, &unused, &base_tq[i], &base_err[i]);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      if (a == b) continue;
      double du1, dtq, err;
      const std::string verdict = fly(laws[a], laws[b], &du1, &dtq, &err);
      // Excursion: beyond what either law shows on its own over that interval.
      const double excursion = std::max(0.0, err - std::max(base_err[a], base_err[b]));
      std::printf("%-8s -> %-8s | %10.4f %12.6f | %12.6f %12.2f | %s\n", laws[a], laws[b], du1, dtq, base_tq[a], 1e3 * excursion,
                  verdict.c_str());
      j.begin_object().value("from", laws[a]).value("to", laws[b]).value("du1_n", du1).value("dtorque_nm", dtq)
          .value("typical_dtorque_nm", base_tq[a]).value("excursion_m", excursion).value("verdict", verdict).end_object();
    }
  }
  j.end_array().end_object();
  if (!o.out_dir.empty()) {
    summary::make_directories(o.out_dir);
    summary::write_text_file(o.out_dir + "/swap_matrix.json", j.str() + "\n");
  }
  return 0;
}

// The robustness margins of each law on the vehicle-ground link (docs/hosts-and-links.md#the-link-in-quadsim): the largest one-way delay, jitter and loss at which the flight
// keeps verdict ok, each alone (jitter around a delay equal to it, so every
// sample's delay is uniform in [0, 2 J]). Found by doubling to the first
// failure, then bisection to `resolution` of the axis; assumes one
// threshold per axis (checked: the flights just below it are ok).
struct MarginAxis {
  const char* name;
  const char* unit;
  double first, resolution, limit;
  LinkParams (*link)(double);
};
int link_margins(const Options& o, const Profile& p) {
  const MarginAxis axes[] = {
      {"delay", "ms", 1.0, 0.25, 1000.0, [](double x) { return LinkParams{x, 0.0, 0.0}; }},
      {"jitter", "ms", 1.0, 0.25, 500.0, [](double x) { return LinkParams{x, x, 0.0}; }},
      {"loss", "%", 5.0, 0.5, 99.0, [](double x) { return LinkParams{0.0, 0.0, x}; }},
  };
  struct Flight { std::string verdict; double rmse_mm; };
  auto fly_once = [&](const char* law, const LinkParams& l) {
    Profile q = p;
    q.controller.attitude = q.controller.position = law;
    q.link = l;
    const sim::SimResult r = sim::Simulation(q).run();
    const MetricsSummary& m = r.metrics;
    // Behind a (nearly) cut link the ground never sees the clock move: nothing
    // flew, and a vehicle on the ground under a reference that never left it is no "ok".
    if (r.ground_clock_s < p.scenario.duration_s - 1.0) return Flight{"no_flight", 0.0};
    return Flight{m.verdict, 1e3 * std::sqrt(m.rmse_m[0] * m.rmse_m[0] + m.rmse_m[1] * m.rmse_m[1] + m.rmse_m[2] * m.rmse_m[2])};
  };
  // Every flight the search made, for the plot (tools/plot_link_margins.py).
  struct Visited { const char* law; std::string axis; double x; Flight flight; };
  std::vector<Visited> visited;
  std::string axis_now;
  auto fly = [&](const char* law, const LinkParams& l) {
    const Flight f = fly_once(law, l);
    const double x = axis_now == "loss" ? l.loss_percent : axis_now == "jitter" ? l.jitter_ms : l.delay_ms;
    visited.push_back({law, axis_now, x, f});
    return f;
  };
  std::printf("quadsim: link margins, %s, %s form, noise %s, seed %lu (largest setting with verdict ok)\n",
              p.scenario.name.c_str(), p.controller.form.c_str(), p.sensors.noise ? "on" : "off", p.seed);
  std::printf("%-8s | %-6s | %10s %12s | %12s %s\n", "law", "axis", "margin", "rmse_mm_at", "first_fail", "verdict_there");
  JsonWriter j;
  j.begin_object().value("scenario", p.scenario.name).value("form", p.controller.form).value("seed", p.seed).begin_array("margins");
  for (const char* law : kLawNames) {
    axis_now = "none";
    const Flight clean = fly(law, {});
    for (const MarginAxis& a : axes) {
      axis_now = a.name;
      double ok = 0.0, bad = a.first;
      Flight at_ok = clean, at_bad{"", 0.0};
      if (clean.verdict == "ok") {
        for (;; bad = std::min(2.0 * bad, a.limit)) {  // doubling to the first failure
          at_bad = fly(law, a.link(bad));
          if (at_bad.verdict != "ok") break;
          ok = bad, at_ok = at_bad;
          if (bad >= a.limit) break;
        }
        while (at_bad.verdict != "ok" && bad - ok > a.resolution) {  // bisection
          const double mid = 0.5 * (ok + bad);
          const Flight f = fly(law, a.link(mid));
          if (f.verdict == "ok") ok = mid, at_ok = f;
          else bad = mid, at_bad = f;
        }
      }
      const bool limited = at_bad.verdict == "ok";  // ok up to the axis' limit
      char first_fail[32] = "-";
      if (!limited) std::snprintf(first_fail, sizeof first_fail, "%.2f %s", bad, a.unit);
      std::printf("%-8s | %-6s | %8.2f %-2s %11.2f | %10s %s %s\n", law, a.name, ok, a.unit, at_ok.rmse_mm, first_fail,
                  limited ? "(ok up to the limit)" : at_bad.verdict.c_str(), clean.verdict == "ok" ? "" : "(no margin: not ok without the link)");
      j.begin_object().value("law", law).value("axis", a.name).value("unit", a.unit).value("margin", ok)
          .value("rmse_mm_at_margin", at_ok.rmse_mm).value("rmse_mm_clean", clean.rmse_mm)
          .value("first_failure", limited ? -1.0 : bad).value("verdict_at_failure", limited ? std::string("-") : at_bad.verdict)
          .end_object();
    }
  }
  j.end_array().begin_array("flights");
  for (const Visited& v : visited)
    j.begin_object().value("law", v.law).value("axis", v.axis).value("x", v.x).value("verdict", v.flight.verdict)
        .value("rmse_mm", v.flight.rmse_mm).end_object();
  j.end_array().end_object();
  if (!o.out_dir.empty()) {
    summary::make_directories(o.out_dir);
    summary::write_text_file(o.out_dir + "/link_margins.json", j.str() + "\n");
    std::printf("wrote %s/link_margins.json\n", o.out_dir.c_str());
  }
  return 0;
}

// --swap T:COMP:LAW
sim::SwapRequest parse_swap(const std::string& v) {
  const auto c1 = v.find(':'), c2 = v.find(':', c1 == std::string::npos ? 0 : c1 + 1);
  if (c1 == std::string::npos || c2 == std::string::npos) usage_error("--swap expects T:attitude|position:LAW, got '" + v + "'");
  sim::SwapRequest r;
  try { r.t_s = std::stod(v.substr(0, c1)); } catch (...) { usage_error("--swap: bad time in '" + v + "'"); }
  r.component = v.substr(c1 + 1, c2 - c1 - 1);
  r.law = v.substr(c2 + 1);
  if (r.component != "attitude" && r.component != "position") usage_error("--swap: no component '" + r.component + "' (attitude, position)");
  if (!is_law_name(r.law)) usage_error("--swap: unknown law '" + r.law + "' (" + law_names_text() + ")");
  return r;
}

// --stall T:COMP:MS
sim::StallRequest parse_stall(const std::string& v) {
  const auto c1 = v.find(':'), c2 = v.find(':', c1 == std::string::npos ? 0 : c1 + 1);
  if (c1 == std::string::npos || c2 == std::string::npos) usage_error("--stall expects T:COMPONENT:MS, got '" + v + "'");
  sim::StallRequest r;
  try { r.t_s = std::stod(v.substr(0, c1)); r.duration_ms = std::stod(v.substr(c2 + 1)); }
  catch (...) { usage_error("--stall: bad time or duration in '" + v + "'"); }
  r.component = v.substr(c1 + 1, c2 - c1 - 1);
  if (!sim::is_stallable(r.component)) usage_error("--stall: no component '" + r.component + "' (sensors, observer, trajectory, position, attitude)");
  if (!(r.t_s >= 0.0) || !(r.duration_ms >= 0.0) || r.duration_ms > 1e6) usage_error("--stall: time and duration must be >= 0 (duration <= 1e6 ms), got '" + v + "'");
  return r;
}

// --link-at T:SPEC
sim::LinkChange parse_link_at(const std::string& v) {
  const auto c = v.find(':');
  if (c == std::string::npos) usage_error("--link-at expects T:SPEC (netem syntax), got '" + v + "'");
  sim::LinkChange r;
  try { r.t_s = std::stod(v.substr(0, c)); } catch (...) { usage_error("--link-at: bad time in '" + v + "'"); }
  if (!(r.t_s >= 0.0)) usage_error("--link-at: the time must be >= 0, got '" + v + "'");
  try { r.link = parse_netem(v.substr(c + 1)); } catch (const std::invalid_argument& e) { usage_error(std::string("--link-at: ") + e.what()); }
  return r;
}

Options parse_args(int argc, char** argv) {
  cli::standard_flags(argc, argv, "quadsim", kUsage);
  Options o;
  std::vector<std::string>& set = o.overrides;  // every flag that is a profile key
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage_error("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--help-keys") { std::fputs(describe_keys().c_str(), stdout); std::exit(0); }
    else if (a == "--scenario") set.push_back("scenario.name=" + next());
    else if (a == "--controller") { const auto v = next(); set.push_back("controller.attitude=" + v); set.push_back("controller.position=" + v); }
    else if (a == "--controllers") o.controllers = next();
    else if (a == "--form") set.push_back("controller.form=" + next());
    else if (a == "--observer") set.push_back("controller.observer=" + onoff(a, next()));
    else if (a == "--noise") set.push_back("sensors.noise=" + onoff(a, next()));
    else if (a == "--estimator") set.push_back("estimator.kind=" + next());
    else if (a == "--att-hz") set.push_back("rates.attitude_hz=" + next());
    else if (a == "--pos-hz") set.push_back("rates.position_hz=" + next());
    else if (a == "--latency-ms") set.push_back("controller.latency_ms=" + next());
    else if (a == "--netem") {
      LinkParams l;
      try { l = parse_netem(next()); } catch (const std::invalid_argument& e) { usage_error(e.what()); }
      const auto exact = [](double v) { char b[32]; std::snprintf(b, sizeof b, "%.17g", v); return std::string(b); };
      set.push_back("link.delay_ms=" + exact(l.delay_ms));
      set.push_back("link.jitter_ms=" + exact(l.jitter_ms));
      set.push_back("link.loss_percent=" + exact(l.loss_percent));
    }
    else if (a == "--link-delay-ms") set.push_back("link.delay_ms=" + next());
    else if (a == "--jitter-ms") set.push_back("link.jitter_ms=" + next());
    else if (a == "--loss") set.push_back("link.loss_percent=" + next());
    else if (a == "--duration") set.push_back("scenario.duration_s=" + next());
    else if (a == "--seed") set.push_back("seed=" + next());
    else if (a == "--seeds") o.seeds = next();
    else if (a == "--jobs") {
      const std::string v = next();
      long j = 0;
      if (!cli::parse_count(v, 1, 1024, &j)) usage_error("--jobs expects a thread count 1-1024, got '" + v + "'");
      o.jobs = static_cast<int>(j);
    }
    else if (a == "--sweep") o.sweeps.push_back(next());
    else if (a == "--sample") {
      const std::string v = next();
      long n = 0;
      if (!cli::parse_count(v, 1, 1000000, &n)) usage_error("--sample expects a point count >= 1, got '" + v + "'");
      o.samples = n;
    }
    else if (a == "--points") o.point_range = next();
    else if (a == "--vehicles") {
      const std::string v = next();
      long n = 0;
      if (!cli::parse_count(v, 1, 10000, &n)) usage_error("--vehicles expects a count 1-10000, got '" + v + "'");
      o.vehicles = n;
    }
    else if (a == "--vehicle") set.push_back("vehicle.name=" + next());
    else if (a == "--list-vehicles") o.list_vehicles = true;
    else if (a == "--dump-vehicle") o.dump_vehicle = next();
    else if (a == "--count-points") o.count_points = true;
    else if (a == "--profile") o.profile_file = next();
    else if (a == "--set") set.push_back(next());
    else if (a == "--out") o.out_dir = next();
    else if (a == "--quiet") o.quiet = true;
    else if (a == "--dump-profile") o.dump = true;
    else if (a == "--swap-matrix") o.swap_matrix = true;
    else if (a == "--link-margins") o.link_margins = true;
    else if (a == "--swap") o.events.swaps.push_back(parse_swap(next()));
    else if (a == "--stall") o.events.stalls.push_back(parse_stall(next()));
    else if (a == "--link-at") {
      o.events.links.push_back(parse_link_at(next()));
      if (o.events.links.size() > 1 && o.events.links.back().t_s < o.events.links[o.events.links.size() - 2].t_s)
        usage_error("--link-at: changes must be given in time order");
    }
    else if (a == "--trace") o.trace = next();
    else if (a == "--trace-hz") { try { o.trace_hz = std::stod(next()); } catch (...) { usage_error("--trace-hz expects a number"); } if (!(o.trace_hz > 0)) usage_error("--trace-hz must be > 0"); }
    else usage_error("unknown option '" + a + "'");
  }
  return o;
}

Profile load(const Options& o) {
  try {
    Profile profile = load_profile(o.profile_file, o.overrides);
    // A scenario shorter than the metrics window: shrink the window to fit.
    if (profile.scenario.window_s[0] >= profile.scenario.duration_s) {
      profile.scenario.window_s[0] = 0.5 * profile.scenario.duration_s;
    }
    if (o.vehicles > 0) profile.fleet.vehicles = fleet::grid(static_cast<int>(o.vehicles), profile.fleet.spacing_m);
    validate(profile);
    return profile;
  } catch (const ConfigError& e) {  // a profile error, not a command-line one: the key's message alone
    std::fprintf(stderr, "quadsim: %s\n(quadsim --help-keys lists every key with its range)\n", e.what());
    std::exit(2);
  }
}

// --controllers A,B,..: the laws to compare ("" alone: the profile's).
std::vector<std::string> parse_laws(const std::string& controllers) {
  if (controllers.empty()) return {""};
  std::vector<std::string> laws;
  std::stringstream ss(controllers);
  std::string law;
  while (std::getline(ss, law, ',')) {
    if (!is_law_name(law)) usage_error("--controllers: unknown law '" + law + "' (" + law_names_text() + ")");
    laws.push_back(law);
  }
  return laws;
}

// --seeds A..B (empty: the profile's seed alone).
void parse_seeds(const std::string& seeds, unsigned long* lo, unsigned long* hi, const char* option = "--seeds") {
  if (seeds.empty()) return;
  unsigned long a = 0, b = 0;
  char dots[3] = {};
  if (std::sscanf(seeds.c_str(), "%lu%2[.]%lu", &a, dots, &b) != 3 || std::string(dots) != ".." || b < a || b - a > 100000)
    usage_error(std::string(option) + " expects A..B with A <= B, got '" + seeds + "'");
  *lo = a;
  *hi = b;
}

// One flight with --out and no trace: also recording.mcap (the recorder's
// layout; quad-report reads both modes).
int run_recorded(const Options& o, const Profile& profile, const std::string& law, unsigned long seed) {
  Profile p = profile;
  if (!law.empty()) p.controller.attitude = p.controller.position = law;
  p.seed = seed;
  summary::make_directories(o.out_dir);
  sim::McapSink sink;
  sink.open(o.out_dir + "/recording.mcap", p);
  sim::Simulation simulation(p);
  const RunOutcome r{p.controller.attitude, seed, simulation.run([&](const sim::TickRecord& t) { sink.write(t); }, o.events)};
  sink.close(r.result.metrics);
  print_summary(profile, r, o.quiet);
  write_outputs(o, profile, r);
  if (!o.quiet) std::printf("  wrote             %s/recording.mcap\n", o.out_dir.c_str());
  return r.result.metrics.verdict == "diverged" ? 1 : 0;
}

// A batch's progress line on stderr ("quadsim: 40 of 200 runs, 20.1 runs/s, 8 s left").
std::function<void(const sim::BatchProgress&)> progress_line(const char* unit) {
  return [unit](const sim::BatchProgress& b) {
    const double rate = b.done / std::max(b.elapsed_s, 1e-9);
    std::fprintf(stderr, "quadsim: %zu of %zu %s, %.1f %s/s, %.0f s left\n", b.done, b.total, unit, rate, unit,
                 rate > 0 ? (b.total - b.done) / rate : 0.0);
  };
}

// Comparison table and/or Monte Carlo: every law over every seed.
// job(i) for every run on `jobs` threads, with progress on stderr; Ctrl-C
// ends it after the runs in progress (said on stdout). Returns the runs done.
size_t run_all(size_t total, int jobs, const std::function<void(size_t)>& job, std::vector<char>* done) {
  std::signal(SIGINT, on_interrupt);
  const size_t ran = sim::run_batch(total, sim::batch_threads(jobs), job, g_interrupted, done, progress_line("runs"));
  std::signal(SIGINT, SIG_DFL);
  if (ran < total) std::printf("interrupted: %zu of %zu runs done; the rows below are of those\n", ran, total);
  return ran;
}

// Returns false when Ctrl-C ended it early (its table and file cover the runs done).
bool run_comparison(const Options& o, const Profile& profile, const std::vector<std::string>& laws, unsigned long seed_lo,
                    unsigned long seed_hi) {
  std::printf("quadsim: %s, form %s, observer %s, noise %s, seeds %lu..%lu\n", profile.scenario.name.c_str(),
              profile.controller.form.c_str(), profile.controller.observer ? "on" : "off",
              profile.sensors.noise ? "on" : "off", seed_lo, seed_hi);
  std::printf("%-8s %-5s | %9s %9s %9s | %9s %9s | %8s %8s %8s | %8s %8s | %s\n", "law", "stat", "rmse_x", "rmse_y",
              "rmse_z", "att_phi", "att_th", "obs_x", "obs_z", "obs_phi", "tv_u1", "tv_uphi", "verdict");
  // Every (law, seed) run on o.jobs threads, reduced below in law and seed order.
  const size_t seeds = seed_hi - seed_lo + 1, total = laws.size() * seeds;
  std::vector<RunOutcome> outcomes(total);
  std::vector<char> done;
  const auto job = [&](size_t i) { outcomes[i] = run_one(profile, laws[i / seeds], seed_lo + i % seeds); };
  const size_t ran = run_all(total, o.jobs, job, &done);
  JsonWriter j;
  j.begin_object().value("scenario", profile.scenario.name).value("form", profile.controller.form);
  j.begin_array("results");
  for (size_t l = 0; l < laws.size(); ++l) {
    const std::string& law = laws[l];
    std::vector<RunOutcome> runs;
    for (size_t s = 0; s < seeds; ++s)
      if (done[l * seeds + s]) runs.push_back(std::move(outcomes[l * seeds + s]));
    if (runs.empty()) continue;
    auto metric_row = [](const MetricsSummary& m) {
      return std::vector<double>{m.rmse_m[0], m.rmse_m[1], m.rmse_m[2], m.rmse_rad[0], m.rmse_rad[1],
                                 m.observer_rmse[0], m.observer_rmse[2], m.observer_rmse[3], m.tv_per_s[0], m.tv_per_s[1]};
    };
    const size_t k = metric_row(runs[0].result.metrics).size();
    std::vector<double> mean(k, 0), sq(k, 0), worst(k, 0);
    std::map<std::string, int> verdicts;
    for (const auto& r : runs) {
      const auto row = metric_row(r.result.metrics);
      for (size_t i = 0; i < k; ++i) { mean[i] += row[i]; sq[i] += row[i] * row[i]; worst[i] = std::max(worst[i], row[i]); }
      verdicts[r.result.metrics.verdict]++;
    }
    const double n = runs.size();
    std::vector<double> stdev(k);
    for (size_t i = 0; i < k; ++i) { mean[i] /= n; stdev[i] = std::sqrt(std::max(0.0, sq[i] / n - mean[i] * mean[i])); }
    std::string vtext;
    for (auto& [v, c] : verdicts) vtext += (vtext.empty() ? "" : " ") + v + (n > 1 ? "x" + std::to_string(c) : "");
    auto print_row = [&](const char* stat, const std::vector<double>& v) {
      std::printf("%-8s %-5s | %9.5f %9.5f %9.5f | %9.6f %9.6f | %8.4f %8.4f %8.4f | %8.3f %8.4f | %s\n",
                  law.c_str(), stat, v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8], v[9], vtext.c_str());
    };
    print_row(n > 1 ? "mean" : "", mean);
    if (n > 1) { print_row("std", stdev); print_row("worst", worst); }
    j.begin_object().value("controller", law).value("runs", static_cast<long>(n));
    static const char* names[] = {"rmse_x_m", "rmse_y_m", "rmse_z_m", "rmse_phi_rad", "rmse_theta_rad",
                                  "observer_rmse_x", "observer_rmse_z", "observer_rmse_phi", "tv_u1_per_s", "tv_uphi_per_s"};
    for (const auto& [label, vec] : {std::pair<const char*, std::vector<double>*>{"mean", &mean}, {"std", &stdev}, {"worst", &worst}}) {
      j.begin_object(label);
      for (size_t i = 0; i < k; ++i) j.value(names[i], (*vec)[i]);
      j.end_object();
    }
    j.begin_object("verdicts");
    for (auto& [v, c] : verdicts) j.value(v.c_str(), c);
    j.end_object().end_object();
  }
  j.end_array().end_object();
  if (!o.out_dir.empty()) {
    summary::make_directories(o.out_dir);
    summary::write_text_file(o.out_dir + "/comparison.json", j.str() + "\n");
    std::printf("wrote %s/comparison.json\n", o.out_dir.c_str());
  }
  return ran == total;
}

// --sweep / --sample: every point over every seed on o.jobs threads, in
// point and seed order. 0 ok, 130 interrupted (what ran is printed and written).
int run_sweep(const Options& o, const Profile& profile, unsigned long seed_lo, unsigned long seed_hi) {
  std::vector<sim::SweepAxis> axes;
  for (const std::string& spec : o.sweeps) axes.push_back(sim::parse_sweep_axis(spec, profile));
  const std::vector<std::vector<double>> all_points = sim::sweep_points(axes, o.samples, profile.seed);
  std::vector<Profile> profiles;  // every point checked before anything flies
  for (const auto& pt : all_points) profiles.push_back(sim::at_point(profile, axes, pt));
  if (o.count_points) {
    std::printf("%zu\n", all_points.size());
    return 0;
  }
  unsigned long first = 0, last = all_points.size() - 1;  // --points: this shard's
  if (!o.point_range.empty()) {
    parse_seeds(o.point_range, &first, &last, "--points");
    if (last >= all_points.size()) usage_error("--points " + o.point_range + ": the sweep has points 0.." + std::to_string(all_points.size() - 1));
  }
  const std::vector<std::vector<double>> points(all_points.begin() + first, all_points.begin() + last + 1);
  profiles = std::vector<Profile>(profiles.begin() + first, profiles.begin() + last + 1);
  const size_t seeds = seed_hi - seed_lo + 1, total = points.size() * seeds;
  std::printf("quadsim: sweep of %zu points (%s) x %zu seeds (%lu..%lu), %s / %s\n", points.size(),
              o.samples > 0 ? "Latin hypercube" : "grid", seeds, seed_lo, seed_hi, profile.scenario.name.c_str(),
              profile.controller.attitude.c_str());
  std::vector<MetricsSummary> results(total);
  std::vector<char> done;
  const auto job = [&](size_t i) {
    Profile q = profiles[i / seeds];
    q.seed = seed_lo + i % seeds;
    results[i] = sim::Simulation(q).run().metrics;
  };
  const size_t ran = run_all(total, o.jobs, job, &done);
  std::string rows = sim::sweep_csv_header(axes), per_point = "point";
  for (const auto& a : axes) per_point += "," + a.key;
  per_point += ",runs,rmse_x_mean_m,rmse_y_mean_m,rmse_z_mean_m,rmse_x_std_m,rmse_y_std_m,rmse_z_std_m,"
               "rmse_x_worst_m,rmse_y_worst_m,rmse_z_worst_m,max_error_worst_m,failure_rate\n";
  std::printf("%5s", "point");
  for (const auto& a : axes) std::printf(" %14s", a.key.substr(a.key.rfind('.') + 1).c_str());
  std::printf(" | %4s | %27s | %10s | %s\n", "runs", "mean RMSE x y z [mm]", "worst [mm]", "failed");
  for (size_t pt = 0; pt < points.size(); ++pt) {
    std::array<double, 3> sum{}, sq{}, worst{};
    double worst_max = 0.0;
    long n = 0, failed = 0;
    for (size_t s = 0; s < seeds; ++s) {
      const size_t i = pt * seeds + s;
      if (!done[i]) continue;
      const MetricsSummary& m = results[i];
      rows += sim::sweep_csv_row(first + pt, points[pt], seed_lo + s, m);
      ++n;
      failed += m.verdict != "ok";
      for (int k = 0; k < 3; ++k) {
        sum[k] += m.rmse_m[k];
        sq[k] += m.rmse_m[k] * m.rmse_m[k];
        worst[k] = std::max(worst[k], m.rmse_m[k]);
        worst_max = std::max(worst_max, m.max_m[k]);
      }
    }
    if (n == 0) continue;
    char line[512];
    std::string text = std::to_string(first + pt);
    for (double v : points[pt]) { std::snprintf(line, sizeof line, ",%.17g", v); text += line; }
    std::array<double, 3> mean{}, sd{};
    for (int k = 0; k < 3; ++k) {
      mean[k] = sum[k] / n;
      sd[k] = std::sqrt(std::max(0.0, sq[k] / n - mean[k] * mean[k]));
    }
    std::snprintf(line, sizeof line, ",%ld,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.6g\n", n, mean[0], mean[1],
                  mean[2], sd[0], sd[1], sd[2], worst[0], worst[1], worst[2], worst_max, static_cast<double>(failed) / n);
    per_point += text + line;
    std::printf("%5zu", first + pt);
    for (double v : points[pt]) std::printf(" %14.6g", v);
    std::printf(" | %4ld | %8.3f %8.3f %8.3f | %10.2f | %ld of %ld\n", n, 1e3 * mean[0], 1e3 * mean[1], 1e3 * mean[2],
                1e3 * worst_max, failed, n);
  }
  if (!o.out_dir.empty()) {
    summary::make_directories(o.out_dir);
    summary::write_text_file(o.out_dir + "/sweep.csv", rows);
    summary::write_text_file(o.out_dir + "/sweep_points.csv", per_point);
    summary::write_text_file(o.out_dir + "/profile.yaml", profile_to_yaml(profile));
    std::printf("wrote %s/sweep.csv, sweep_points.csv, profile.yaml\n", o.out_dir.c_str());
  }
  return ran == total ? 0 : 130;
}

}  // namespace

// quadsim --vehicles N (or a profile's fleet): each vehicle's row, the fleet's
// line, and with --out the fleet's run folder (docs/fleet.md#the-run-folder).
int run_fleet_mode(const Options& o, const Profile& profile) {
  const size_t n = profile.fleet.vehicles.size();
  std::printf("quadsim fleet: %zu vehicles, %s / %s (%s), seeds %lu..%lu\n", n, profile.scenario.name.c_str(),
              profile.controller.attitude.c_str(), profile.controller.form.c_str(), profile.seed, profile.seed + n - 1);
  std::signal(SIGINT, on_interrupt);
  const sim::FleetResult f = sim::run_fleet(profile, sim::batch_threads(o.jobs), g_interrupted, progress_line("vehicles"));
  std::signal(SIGINT, SIG_DFL);
  if (f.flown < n) {
    std::printf("interrupted: %zu of %zu vehicles flown; no fleet figures\n", f.flown, n);
    return 130;
  }
  std::printf("  %-10s %9s %9s %9s %9s  %s\n", "vehicle", "rmse_x", "rmse_y", "rmse_z", "max_xy", "verdict");
  for (size_t i = 0; i < n; ++i) {
    if (i == 20 && n > 21) {
      std::printf("  ... %zu more (summary.json)\n", n - 20);
      break;
    }
    const MetricsSummary& m = f.results[i].metrics;
    std::printf("  %-10s %9.4f %9.4f %9.4f %9.4f  %s\n", profile.fleet.vehicles[i].name.c_str(), m.rmse_m[0], m.rmse_m[1],
                m.rmse_m[2], std::max(m.max_m[0], m.max_m[1]), m.verdict.c_str());
  }
  const fleet::FleetSummary& s = f.fleet;
  if (n > 1)
    std::printf("  separation  min %.3f m (%s-%s at t=%.2f s; bound %.2f m, %zu events)\n", s.min_separation_m,
                s.closest_first.c_str(), s.closest_second.c_str(), s.min_separation_t_s, profile.fleet.min_separation_m,
                s.events.size());
  for (size_t i = 0; i < s.events.size() && i < 5; ++i)
    std::printf("  event       t=%.3f separation %s-%s %.3f m\n", s.events[i].t_s, s.events[i].first.c_str(),
                s.events[i].second.c_str(), s.events[i].distance_m);
  if (!s.events.empty())
    std::printf("  failsafe    %s: %zu vehicles held\n", profile.fleet.separation_action.c_str(), s.held.size());
  char assembled[64] = "never (tolerance not held to the end)";
  if (s.time_to_assemble_s >= 0) std::snprintf(assembled, sizeof assembled, "at t=%.3f s", s.time_to_assemble_s);
  std::printf("  formation   error RMS %.4f m, max %.4f m in the window; assembled %s\n", s.formation_error_m,
              s.formation_error_max_m, assembled);
  const double simulated = n * profile.scenario.duration_s;
  std::printf("  speed       %zu x %.1f s simulated in %.3f s wall on %d threads: %.0fx real time per vehicle-second\n", n,
              profile.scenario.duration_s, f.wall_time_s, sim::batch_threads(o.jobs), simulated / std::max(f.wall_time_s, 1e-9));
  std::printf("  verdict     %s\n", f.verdict.c_str());
  if (!o.out_dir.empty()) {
    std::vector<MetricsSummary> per_vehicle;
    for (size_t i = 0; i < n; ++i) {
      per_vehicle.push_back(f.results[i].metrics);
      Options vo = o;
      vo.out_dir = o.out_dir + "/vehicles/" + profile.fleet.vehicles[i].name;
      write_vehicle_outputs(vo, f.profiles[i], RunOutcome{f.profiles[i].controller.attitude, f.profiles[i].seed, f.results[i]}, false);
    }
    summary::write_text_file(o.out_dir + "/summary.json", summary::fleet_summary_json(profile, "inprocess", f.verdict, s, per_vehicle));
    summary::write_text_file(o.out_dir + "/profile.yaml", profile_to_yaml(profile));
    std::printf("  wrote       %s/summary.json and vehicles/*/summary.json\n", o.out_dir.c_str());
  }
  return f.verdict == "ok" ? 0 : 1;
}

int main(int argc, char** argv) {
  const Options o = parse_args(argc, argv);
  const Profile profile = load(o);
  if (o.dump) { std::fputs(profile_to_yaml(profile).c_str(), stdout); return 0; }
  if (o.list_vehicles) {
    for (const FleetVehicle& v : profile.fleet.vehicles) std::printf("%s\n", v.name.c_str());
    return 0;
  }
  if (!o.dump_vehicle.empty()) {
    for (size_t i = 0; i < profile.fleet.vehicles.size(); ++i)
      if (profile.fleet.vehicles[i].name == o.dump_vehicle) {
        std::fputs(profile_to_yaml(fleet::vehicle_profile(profile, i)).c_str(), stdout);
        return 0;
      }
    usage_error("--dump-vehicle: the fleet has no vehicle '" + o.dump_vehicle + "'");
  }
  if (o.swap_matrix) return swap_matrix(o, profile);
  if (o.link_margins) return link_margins(o, profile);
  const std::vector<std::string> laws = parse_laws(o.controllers);
  unsigned long seed_lo = profile.seed, seed_hi = profile.seed;
  parse_seeds(o.seeds, &seed_lo, &seed_hi);
  if (o.samples > 0 && o.sweeps.empty()) usage_error("--sample needs --sweep KEY=A:B ranges");
  if ((!o.point_range.empty() || o.count_points) && o.sweeps.empty()) usage_error("--points and --count-points need --sweep");
  if (!o.sweeps.empty() && laws.size() > 1) usage_error("--sweep flies one law pair (the profile's or --controller), not --controllers");
  if (!profile.fleet.vehicles.empty()) {
    if (!o.sweeps.empty() || laws.size() > 1 || seed_lo != seed_hi || !o.trace.empty() || !o.events.swaps.empty() ||
        !o.events.stalls.empty() || !o.events.links.empty())
      usage_error("a fleet (--vehicles, fleet.vehicles) flies one scenario: not with --sweep, --controllers, --seeds, --trace, --swap, --stall or --link-at");
    return run_fleet_mode(o, profile);
  }
  try {
    if (!o.sweeps.empty()) return run_sweep(o, profile, seed_lo, seed_hi);
    const bool single = laws.size() == 1 && seed_lo == seed_hi;
    if (single && !o.out_dir.empty() && o.trace.empty()) return run_recorded(o, profile, laws[0], seed_lo);
    if (single) {
      const RunOutcome r = run_one(profile, laws[0], seed_lo, o.trace, o.trace_hz, o.events);
      print_summary(profile, r, o.quiet);
      write_outputs(o, profile, r);
      return r.result.metrics.verdict == "diverged" ? 1 : 0;
    }
    if (!run_comparison(o, profile, laws, seed_lo, seed_hi)) return 130;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "quadsim: %s\n", e.what());
    return 2;
  }
  return 0;
}
