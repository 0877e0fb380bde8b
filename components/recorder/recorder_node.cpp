// quad-recorder: subscribes to every topic, counts received/lost samples per
// topic (seq gaps), computes the flight's metrics live (printing a status
// line: sim time, tracking error, deadline misses, failsafe) and writes the
// run's summary.json (ARCHITECTURE.md section 7) at exit.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <map>
#include <set>

#include "../../tools/sim/run_io.hpp"
#include "dds/node.hpp"
#include "flight_metrics.hpp"

using namespace quad;
using namespace quad::dds;

namespace {
struct HealthView {
  ::quad::Health last;
  bool seen = false;
};

void write_stats(JsonWriter& j, const char* key, double p50, double p99, double max, unsigned long long count, bool with_count) {
  j.begin_object(key).value("p50", p50).value("p99", p99).value("max", max);
  if (with_count) j.value("count", count);
  j.end_object();
}
}  // namespace

int main(int argc, char** argv) {
  std::string out_dir = ".";
  // --out DIR is the recorder's own option; strip it before the common parser.
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    if (std::string(argv[i]) == "--out" && i + 1 < argc) { out_dir = argv[++i]; continue; }
    args.push_back(argv[i]);
  }
  const NodeOptions opts = parse_node_args(static_cast<int>(args.size()), args.data(), "quad-recorder",
      "  --out DIR        where summary.json goes (default: .)\n"
      "Subscribes to every topic, prints a live status line, writes DIR/summary.json at exit.");
  try {
    Node node("recorder", opts);
    const Profile& p = node.profile();
    Runtime& rt = node.runtime();
    auto truth = rt.make_reader<TrueState>(topics::kTrueState);
    auto meas = rt.make_reader<MeasuredState>(topics::kMeasuredState);
    auto imu = rt.make_reader<Imu>(topics::kImu);
    auto est = rt.make_reader<DisturbanceEstimate>(topics::kDisturbanceEstimate);
    auto ref = rt.make_reader<Reference>(topics::kReference);
    auto sp = rt.make_reader<AttitudeSetpoint>(topics::kAttitudeSetpoint);
    auto cmd = rt.make_reader<ActuatorCmd>(topics::kActuatorCmd);
    auto health = rt.make_reader<Health>(topics::kHealth);
    auto status = rt.make_reader<ControlStatus>(topics::kControlStatus);
    truth->enable_queue(4096);
    est->enable_queue(4096);
    ref->enable_queue(1024);
    sp->enable_queue(1024);
    cmd->enable_queue(4096);
    health->enable_queue(256);
    status->enable_queue(256);

    recorder::FlightMetrics metrics;
    VerdictThresholds th;
    th.torque_authority_nm = torque_authority(p.vehicle);
    metrics.configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s), th);
    std::map<std::string, HealthView> healths;
    std::vector<std::string> events;
    std::set<std::string> seen_events;
    double err_now = 0.0, sim_now = 0.0;
    int failsafe_mode = 0;

    PeriodicLoop loop(200.0);
    node.set_loop(&loop);
    node.set_status_line([&] {
      unsigned long long missed = 0;
      for (auto& [k, h] : healths) missed += h.last.deadline_requested_missed();
      const auto m = metrics.summary();
      char b[200];
      std::snprintf(b, sizeof b, "sim %6.2f s | pos error %7.2f mm | rmse x %.1f y %.1f z %.1f mm | deadline misses %llu | failsafe %d",
                    sim_now, 1e3 * err_now, 1e3 * m.rmse_m[0], 1e3 * m.rmse_m[1], 1e3 * m.rmse_m[2], missed, failsafe_mode);
      return std::string(b);
    });
    node.start();
    spdlog::info("recording; summary goes to {}/summary.json", out_dir);
    loop.run(g_stop, [&](int64_t) {
      ref->drain([&](const Reference& r, int64_t) {
        ReferenceData d;
        for (int i = 0; i < 3; ++i) { d.position[i] = r.position()[i]; d.velocity[i] = r.velocity()[i]; d.acceleration[i] = r.acceleration()[i]; }
        d.yaw = r.yaw();
        d.sim_time = r.hdr().sim_time();
        metrics.on_reference(d);
      });
      sp->drain([&](const AttitudeSetpoint& s, int64_t) {
        metrics.on_setpoint(s.hdr().sim_time(), {s.attitude()[0], s.attitude()[1], s.attitude()[2]},
                            {s.rate()[0], s.rate()[1], s.rate()[2]});
      });
      cmd->drain([&](const ActuatorCmd& c, int64_t) {
        Wrench a, d;
        for (int i = 0; i < 4; ++i) { a[i] = c.wrench_achieved()[i]; d[i] = c.wrench_desired()[i]; }
        metrics.on_command(a, (a - d).cwiseAbs().maxCoeff() > 1e-6 * (1.0 + d.cwiseAbs().maxCoeff()));
      });
      truth->drain([&](const TrueState& s, int64_t) {
        if (s.hdr().sim_time() <= 0.0) return;  // waiting on the ground
        Vector6 lumped;
        for (int i = 0; i < 6; ++i) lumped[i] = s.disturbance_lumped()[i];
        sim_now = s.hdr().sim_time();
        failsafe_mode = s.failsafe();
        err_now = metrics.on_true_state(sim_now, {s.position()[0], s.position()[1], s.position()[2]},
                                        {s.attitude()[0], s.attitude()[1], s.attitude()[2]}, lumped);
      });
      est->drain([&](const DisturbanceEstimate& e, int64_t) {
        Vector6 v;
        for (int i = 0; i < 6; ++i) v[i] = e.estimate()[i];
        metrics.on_estimate(e.hdr().sim_time(), v);
      });
      health->drain([&](const Health& h, int64_t) {
        auto& view = healths[h.instance().to_string()];
        view.last = h;
        view.seen = true;
        for (const auto& e : h.events()) {
          const std::string key = h.instance().to_string() + ": " + e.to_string();
          if (seen_events.insert(key).second) events.push_back(key);
        }
      });
      status->drain([](const ControlStatus&, int64_t) {});
      node.set_sim_time(sim_now);
    });
    node.finish();

    // ---- summary.json -------------------------------------------------------------
    const MetricsSummary m = metrics.summary();
    JsonWriter j;
    j.begin_object();
    sim::RunMeta meta{p.scenario.name, p.controller.attitude, "distributed", p.controller.form, p.controller.observer,
                      p.sensors.noise, p.seed, metrics.last_sim_time()};
    sim::write_summary_fields(j, meta, m);
    j.begin_object("timing");
    for (auto& [inst, v] : healths) {
      const auto& h = v.last;
      j.begin_object(inst.c_str()).value("rate_hz", h.rate_hz());
      write_stats(j, "period_error_us", h.period_error().p50_us(), h.period_error().p99_us(), h.period_error().max_us(), 0, false);
      j.value("overruns", static_cast<unsigned long long>(h.overruns()))
          .value("deadline_missed", static_cast<unsigned long long>(h.deadline_requested_missed()))
          .value("deadline_offered_missed", static_cast<unsigned long long>(h.deadline_offered_missed()))
          .end_object();
    }
    j.end_object();
    // Per topic, the worst consumer (highest p99) among the components reading it.
    std::map<std::string, ::quad::LatencyStats> per_topic;
    const ::quad::LatencyStats* e2e = nullptr;
    for (auto& [inst, v] : healths)
      for (const auto& l : v.last.latency()) {
        const std::string name = l.name().to_string();
        if (name == "e2e_sense_to_actuate") { e2e = &l; continue; }
        auto it = per_topic.find(name);
        if (it == per_topic.end() || l.p99_us() > it->second.p99_us()) per_topic[name] = l;
      }
    j.begin_object("latency_us");
    for (auto& [name, l] : per_topic) write_stats(j, name.c_str(), l.p50_us(), l.p99_us(), l.max_us(), l.count(), true);
    j.end_object();
    if (e2e) write_stats(j, "e2e_latency_us", e2e->p50_us(), e2e->p99_us(), e2e->max_us(), e2e->count(), true);
    j.begin_object("recorder");
    auto counts = [&](const char* name, uint64_t rec, uint64_t lost) {
      j.begin_object(name).value("received", static_cast<unsigned long long>(rec)).value("lost", static_cast<unsigned long long>(lost)).end_object();
    };
    counts(truth->topic_name(), truth->received(), truth->lost());
    counts(meas->topic_name(), meas->received(), meas->lost());
    counts(imu->topic_name(), imu->received(), imu->lost());
    counts(est->topic_name(), est->received(), est->lost());
    counts(ref->topic_name(), ref->received(), ref->lost());
    counts(sp->topic_name(), sp->received(), sp->lost());
    counts(cmd->topic_name(), cmd->received(), cmd->lost());
    counts(health->topic_name(), health->received(), health->lost());
    j.end_object();
    j.begin_array("events");
    for (const auto& e : events) j.value(nullptr, e);
    j.end_array();
    j.end_object();
    sim::make_directories(out_dir);
    sim::write_text_file(out_dir + "/summary.json", j.str() + "\n");
    spdlog::info("wrote {}/summary.json (verdict {})", out_dir, m.verdict);
    rt.destroy(truth); rt.destroy(meas); rt.destroy(imu); rt.destroy(est); rt.destroy(ref);
    rt.destroy(sp); rt.destroy(cmd); rt.destroy(health); rt.destroy(status);
  } catch (const RuntimeError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
  return 0;
}
