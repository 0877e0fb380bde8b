#include "flight_collector.hpp"

#include <cstring>

#include "../cdr/cdr.hpp"
#include "../msgs/convert.hpp"

namespace quad::recorder {

void FlightCollector::configure(const Profile& p) {
  profile_ = p;
  VerdictThresholds th;
  th.torque_authority_nm = torque_authority(p.vehicle);
  metrics_.configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s), th);
  estimated_ = p.estimator.kind == "ekf";
  estimator_score_.configure(p.scenario.window_s[0], std::min(p.scenario.window_s[1], p.scenario.duration_s));
}

void FlightCollector::on(const ::quad::Reference& r) { metrics_.on_reference(msgs::reference_of(r)); }

bool FlightCollector::feed(const TopicSpec& topic, const uint8_t* bytes, size_t size, bool owners_checked) {
  const auto take = [&](auto msg) {
    if (!cdr::decode_cdr(bytes, size, &msg)) return false;
    if constexpr (std::is_same_v<decltype(msg), ::quad::AttitudeSetpoint> || std::is_same_v<decltype(msg), ::quad::ActuatorCmd>)
      if (!owners_checked && !owner_sample(msg)) return true;
    on(msg);
    return true;
  };
  const TopicSpec* t = &topic;
  if (t == &topics::kReference) return take(::quad::Reference{});
  if (t == &topics::kAttitudeSetpoint) return take(::quad::AttitudeSetpoint{});
  if (t == &topics::kActuatorCmd) return take(::quad::ActuatorCmd{});
  if (t == &topics::kTrueState) return take(::quad::TrueState{});
  if (t == &topics::kDisturbanceEstimate) return take(::quad::DisturbanceEstimate{});
  if (t == &topics::kHealth) return take(::quad::Health{});
  if (t == &topics::kMeasuredState && estimated_) return take(::quad::MeasuredState{});
  if (t == &topics::kEstimatorStatus) return take(::quad::EstimatorStatus{});
  return true;  // a topic the flight metrics do not use
}

namespace {
uint64_t instance_id(const char* name) {  // a writer's identity in a recording is its instance name
  return writer_key(reinterpret_cast<const uint8_t*>(name), std::strlen(name));
}
int64_t no_probe(int64_t, int64_t) { return 0; }
}  // namespace

bool FlightCollector::owner_sample(const ::quad::AttitudeSetpoint& s) {
  return setpoint_owner_.offer(instance_id(s.instance().c_str()), s.ownership_strength(), s.hdr().stamp_ns(), no_probe);
}

bool FlightCollector::owner_sample(const ::quad::ActuatorCmd& c) {
  return command_owner_.offer(instance_id(c.instance().c_str()), c.ownership_strength(), c.hdr().stamp_ns(), no_probe);
}

void FlightCollector::on(const ::quad::AttitudeSetpoint& s) {
  const attitude::AttitudeSetpointData sp = msgs::setpoint_of(s);
  metrics_.on_setpoint(sp.sim_time, sp.attitude, sp.rate);
}

void FlightCollector::on(const ::quad::ActuatorCmd& c) {
  const Wrench a = msgs::achieved_wrench_of(c), d = msgs::desired_wrench_of(c);
  metrics_.on_command(a, (a - d).cwiseAbs().maxCoeff() > 1e-6 * (1.0 + d.cwiseAbs().maxCoeff()));
}

void FlightCollector::on(const ::quad::TrueState& s) {
  if (s.hdr().sim_time() <= 0.0) return;  // waiting on the ground
  const RigidState state = msgs::rigid_state_of(s);
  sim_now_ = s.hdr().sim_time();
  failsafe_mode_ = s.failsafe();
  err_now_ = metrics_.on_true_state(sim_now_, state.position, state.attitude, msgs::vector_of<6>(s.disturbance_lumped()));
  if (estimated_) recent_truth_[recent_truth_next_++ % recent_truth_.size()] = {sim_now_, state};
}

void FlightCollector::on(const ::quad::MeasuredState& m) {
  if (!estimated_) return;
  const double t = m.hdr().sim_time();
  for (const auto& [truth_t, truth] : recent_truth_)
    if (std::abs(truth_t - t) < 2.5e-4) {  // the true_state of the same plant tick
      estimator_score_.add_output(t, msgs::rigid_state_of(m), truth);
      return;
    }
}

void FlightCollector::on(const ::quad::EstimatorStatus& s) {
  estimator_counters_.mocap_fused = s.mocap_fused();
  estimator_counters_.mocap_gated = s.mocap_gated();
  estimator_counters_.mocap_too_old = s.mocap_too_old();
  estimator_counters_.mocap_nonfinite = s.rejected();  // the status carries IMU and pose rejections as one count
}

void FlightCollector::on(const ::quad::DisturbanceEstimate& e) {
  metrics_.on_estimate(e.hdr().sim_time(), msgs::estimate_of(e));
}

void FlightCollector::on(const ::quad::Health& h) {
  // The flight's figures are the scenario's: health published after its end
  // (while the stack is being stopped, docs/recording.md#summaryjson) is not
  // counted; its events still are.
  const auto it = healths_.find(h.instance().to_string());
  if (it == healths_.end()) healths_.emplace(h.instance().to_string(), h);
  else if (h.hdr().sim_time() <= profile_.scenario.duration_s) it->second = h;
  else after_end_ = true;
  for (const auto& e : h.events()) {
    const std::string key = h.instance().to_string() + ": " + e.to_string();
    if (seen_events_.insert(key).second) events_.push_back(key);
  }
}

unsigned long long FlightCollector::deadline_misses() const {
  unsigned long long n = 0;
  for (const auto& [k, h] : healths_) n += h.deadline_requested_missed();
  return n;
}

namespace {
void write_stats(JsonWriter& j, const char* key, double p50, double p99, double max, unsigned long long count, bool with_count) {
  j.begin_object(key).value("p50", p50).value("p99", p99).value("max", max);
  if (with_count) j.value("count", count);
  j.end_object();
}

// Per component: loop timing, deadline misses by Fast DDS and by our gap check (split machine / software).
void write_timing(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  j.begin_object("timing");
  for (const auto& [inst, h] : healths) {
    if (inst == "probe") continue;  // no loop of the stack: the `machine` section below
    j.begin_object(inst.c_str()).value("rate_hz", h.rate_hz());
    write_stats(j, "period_error_us", h.period_error().p50_us(), h.period_error().p99_us(), h.period_error().max_us(), 0, false);
    j.value("overruns", static_cast<unsigned long long>(h.overruns()))
        .value("deadline_missed", static_cast<unsigned long long>(h.deadline_requested_missed()))
        .value("deadline_offered_missed", static_cast<unsigned long long>(h.deadline_offered_missed()))
        // Our gap check's misses and the loop's overruns, split by the machine-stall probe (docs/timing.md#attribution).
        .value("deadline_missed_software", static_cast<unsigned long long>(h.deadline_missed_gap() - h.deadline_missed_gap_machine()))
        .value("deadline_missed_machine", static_cast<unsigned long long>(h.deadline_missed_gap_machine()))
        .value("overruns_software", static_cast<unsigned long long>(h.overruns() - h.overruns_machine()))
        .value("overruns_machine", static_cast<unsigned long long>(h.overruns_machine()))
        // runtime.trigger=phased: releases whose input came after them, taken on arrival.
        .value("late_inputs", static_cast<unsigned long long>(h.late_inputs()))
        // ... and releases moved to follow the input (their interval's period error is against the moved release).
        .value("release_retimes", static_cast<unsigned long long>(h.release_retimes()))
        .value("deadline_excess_ms_software", h.excess_ms_software())
        .value("deadline_excess_ms_machine", h.excess_ms_machine())
        .end_object();
  }
  j.end_object();
}

// The machine itself, from quad-probe's lateness per CPU.
void write_machine(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  if (const auto probe = healths.find("probe"); probe != healths.end()) {
    double p50 = 0, p99 = 0, max = 0, slow_p99 = 0, slow_max = 0, pass_p99 = 0, pass_max = 0;
    double period_p50 = 0, period_p99 = 0, period_max = 0, period_p99_200hz = 0, period_p99_100hz = 0;
    unsigned long long over_2ms = 0, samples = 0, slowdowns = 0, passes = 0;
    for (const auto& l : probe->second.latency()) {
      const std::string name = l.name().to_string();
      if (name.rfind("probe_lateness_cpu", 0) == 0) {
        p50 = std::max(p50, l.p50_us());
        p99 = std::max(p99, l.p99_us());
        max = std::max(max, l.max_us());
        samples += l.count();
      } else if (name.rfind("probe_stalls_cpu", 0) == 0) {
        over_2ms += l.count();
      } else if (name.rfind("probe_slow_cpu", 0) == 0) {  // lost time while on time (a slowed vCPU)
        slowdowns += l.count();
        slow_p99 = std::max(slow_p99, l.p99_us());
        slow_max = std::max(slow_max, l.max_us());
      } else if (name == "probe_period_error_5ms") {  // every 5th interval (the worse CPU): as a 200 Hz loop's
        period_p99_200hz = l.p99_us();
      } else if (name == "probe_period_error_10ms") {  // every 10th: as a 100 Hz loop's
        period_p99_100hz = l.p99_us();
      } else if (name.rfind("probe_period_error_cpu", 0) == 0) {  // measured as the loops' period error
        period_p50 = std::max(period_p50, l.p50_us());
        period_p99 = std::max(period_p99, l.p99_us());
        period_max = std::max(period_max, l.max_us());
      } else if (name == "probe_kdamond_passes") {  // the kernel's DAMON passes (machine time)
        passes = l.count();
        pass_p99 = l.p99_us();
        pass_max = l.max_us();
      }
    }
    j.begin_object("machine")
        .value("stall_p50_us", p50)
        .value("stall_p99_us", p99)
        .value("stall_max_us", max)
        .value("stalls_over_2ms", over_2ms)
        .value("probe_samples", samples)
        .value("period_error_p50_us", period_p50)
        .value("period_error_p99_us", period_p99)
        .value("period_error_max_us", period_max)
        // The p99 a loop at that rate would see at the probe's priority (every 5th / 10th interval of the probe).
        .value("period_error_p99_us_200hz", period_p99_200hz)
        .value("period_error_p99_us_100hz", period_p99_100hz)
        .value("slowdowns", slowdowns)
        .value("slowdown_lost_p99_us", slow_p99)
        .value("slowdown_lost_max_us", slow_max)
        .value("kdamond_passes", passes)
        .value("kdamond_pass_p99_us", pass_p99)
        .value("kdamond_pass_max_us", pass_max)
        .begin_object("per_cpu");
    for (const auto& l : probe->second.latency()) {
      const std::string name = l.name().to_string();
      if (name.rfind("probe_lateness_", 0) == 0)
        write_stats(j, name.substr(15).c_str(), l.p50_us(), l.p99_us(), l.max_us(), l.count(), true);
    }
    j.end_object().end_object();
  }
}

// A health latency entry that is a topic's one-way latency (not the plant's
// sense -> actuate, not the probe's lateness, which have sections of their own).
bool is_topic_latency(const std::string& name) { return name != "e2e_sense_to_actuate" && name.rfind("probe_", 0) != 0; }

// Per reader instance and topic: what each consumer saw, so a report can
// group it by link (the writer's host to the reader's, docs/hosts-and-links.md#two-hosts-in-network-namespaces).
void write_latency_by_reader(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  j.begin_object("latency_by_reader_us");
  for (const auto& [inst, h] : healths) {
    bool any = false;
    for (const auto& l : h.latency()) {
      const std::string name = l.name().to_string();
      if (!is_topic_latency(name)) continue;
      if (!any) j.begin_object(inst.c_str());
      any = true;
      write_stats(j, name.c_str(), l.p50_us(), l.p99_us(), l.max_us(), l.count(), true);
    }
    if (any) j.end_object();
  }
  j.end_object();
}

// Per topic, the worst consumer (highest p99); and sense -> actuate.
void write_latency(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  std::map<std::string, ::quad::LatencyStats> per_topic;
  const ::quad::LatencyStats* e2e = nullptr;
  for (const auto& [inst, h] : healths)
    for (const auto& l : h.latency()) {
      const std::string name = l.name().to_string();
      if (name == "e2e_sense_to_actuate") { e2e = &l; continue; }
      if (!is_topic_latency(name)) continue;  // the probe's: the machine section's
      auto it = per_topic.find(name);
      if (it == per_topic.end() || l.p99_us() > it->second.p99_us()) per_topic[name] = l;
    }
  j.begin_object("latency_us");
  for (const auto& [name, l] : per_topic) write_stats(j, name.c_str(), l.p50_us(), l.p99_us(), l.max_us(), l.count(), true);
  j.end_object();
  if (e2e) write_stats(j, "e2e_latency_us", e2e->p50_us(), e2e->p99_us(), e2e->max_us(), e2e->count(), true);
}

// Inputs rejected as invalid, per component instance and checked input topic.
void write_rejected(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  j.begin_object("rejected");
  for (const auto& [inst, h] : healths) {
    bool any = false;
    for (const auto& r : h.inputs()) any = any || r.rejected() >= 0;
    if (!any) continue;
    j.begin_object(inst.c_str());
    for (const auto& r : h.inputs())
      if (r.rejected() >= 0) j.value(r.topic().c_str(), static_cast<unsigned long long>(r.rejected()));
    j.end_object();
  }
  j.end_object();
}

// Per input: our gap check against the documented deadline, and Fast DDS's count.
void write_inputs(JsonWriter& j, const std::map<std::string, ::quad::Health>& healths) {
  j.begin_object("inputs");
  for (const auto& [inst, h] : healths) {
    if (h.inputs().empty()) continue;
    j.begin_object(inst.c_str());
    for (const auto& r : h.inputs()) {
      j.begin_object(r.topic().c_str())
          .value("deadline_us", r.deadline_us())
          .value("gap_p99_us", r.gap_p99_us())
          .value("gap_max_us", r.gap_max_us())
          .value("deadline_missed_gap", static_cast<unsigned long long>(r.deadline_missed_gap()))
          .value("deadline_missed_machine", static_cast<unsigned long long>(r.deadline_missed_gap_machine()));
      // null: Fast DDS does not monitor this input's deadline (the 1 kHz streams; our gap check does)
      if (r.dds_deadline()) j.value("deadline_missed_dds", static_cast<unsigned long long>(r.deadline_missed_dds()));
      else j.null_value("deadline_missed_dds");
      j.end_object();
    }
    j.end_object();
  }
  j.end_object();
}

}  // namespace

std::string FlightCollector::summary_json(const std::string& mode, const std::map<std::string, TopicCounts>& counts) const {
  const Profile& p = profile_;
  const MetricsSummary m = metrics_.summary();
  JsonWriter j;
  j.begin_object();
  summary::RunMeta meta{p.scenario.name, p.controller.attitude, mode, p.controller.form, p.controller.observer,
                    p.sensors.noise, p.seed, metrics_.last_sim_time()};
  summary::write_summary_fields(j, meta, m);
  j.begin_object("counted").value("until_sim_s", p.scenario.duration_s)
      .value("health_after_end_excluded", after_end_).end_object();
  write_timing(j, healths_);
  write_machine(j, healths_);
  write_latency(j, healths_);
  write_latency_by_reader(j, healths_);
  j.begin_object("recorder");
  for (const auto& [topic, c] : counts)
    j.begin_object(topic.c_str()).value("received", static_cast<unsigned long long>(c.received))
        .value("lost", static_cast<unsigned long long>(c.lost))
        .value("missed_at_start", static_cast<unsigned long long>(c.missed_at_start)).end_object();
  j.end_object();
  write_rejected(j, healths_);
  write_inputs(j, healths_);
  if (estimated_) summary::write_estimator(j, estimator_score_.summary(estimator_counters_));
  j.begin_array("events");
  for (const auto& e : events_) j.value(nullptr, e);
  j.end_array();
  j.end_object();
  return j.str() + "\n";
}

}  // namespace quad::recorder
