#include "mcap_sink.hpp"

#include <stdexcept>

#include "../../components/common/config.hpp"
#include "../../components/common/topic_table.hpp"
#include "../../components/mcap/mcap_writer.hpp"
#include "../../components/cdr/cdr.hpp"
#include "../../components/msgs/convert.hpp"
#include "../../components/summary/summary_io.hpp"
#include "idl_text.hpp"

namespace quad::sim {

struct McapSink::Impl {
  mcap::McapWriter writer;
  Profile profile;
  uint16_t ch_truth = 0, ch_meas = 0, ch_est = 0, ch_ref = 0, ch_sp = 0, ch_cmd = 0;
  uint64_t seq[8] = {};
  std::vector<uint8_t> payload = std::vector<uint8_t>(64 * 1024);
  TrueState truth;
  MeasuredState meas;
  DisturbanceEstimate est;
  Reference ref;
  AttitudeSetpoint sp;
  ActuatorCmd cmd;

  template <typename T> void put(uint16_t ch, int slot, T& msg, double sim_time) {
    msg.hdr().seq(++seq[slot]);
    const auto ns = static_cast<int64_t>(sim_time * 1e9 + 0.5);
    msg.hdr().stamp_ns(ns);
    msg.hdr().sim_time(sim_time);
    const size_t length = cdr::encode_cdr(msg, payload.data(), payload.size());
    if (length == 0) throw std::runtime_error("recording: cannot serialize a sample");
    if (!writer.write_message(ch, static_cast<uint32_t>(seq[slot]), static_cast<uint64_t>(ns) + 1, static_cast<uint64_t>(ns) + 1,
                              payload.data(), static_cast<uint32_t>(length)))
      throw std::runtime_error("recording: " + writer.error());
  }
};

McapSink::McapSink() : impl_(std::make_unique<Impl>()) {}
McapSink::~McapSink() = default;

void McapSink::open(const std::string& path, const Profile& profile) {
  Impl& m = *impl_;
  m.profile = profile;
  std::string error;
  if (!m.writer.open(path, "zstd", 1 << 20, &error)) throw std::runtime_error("recording: " + error);
  m.writer.add_metadata("run", summary::run_metadata(m.profile, "inprocess"));  // first: a recording cut short keeps its profile
  auto channel = [&](const TopicSpec& t) {
    return m.writer.add_channel(m.writer.add_schema(t.type_name, "omgidl", kIdlText), t.name, "cdr");
  };
  m.ch_truth = channel(topics::kTrueState);
  m.ch_meas = channel(topics::kMeasuredState);
  m.ch_est = channel(topics::kDisturbanceEstimate);
  m.ch_ref = channel(topics::kReference);
  m.ch_sp = channel(topics::kAttitudeSetpoint);
  m.ch_cmd = channel(topics::kActuatorCmd);
  m.cmd.law(profile.controller.attitude);
  m.cmd.instance("quadsim");
  m.sp.law(profile.controller.position);
  m.sp.instance("quadsim");
}

void McapSink::write(const TickRecord& r) {
  Impl& m = *impl_;
  // The order the metrics are fed in (Simulation::run): reference, setpoint,
  // command, true state, estimate; then the measurement.
  if (r.fresh_reference) {
    msgs::to_msg(r.reference, &m.ref);
    m.put(m.ch_ref, 0, m.ref, r.reference.sim_time);
  }
  if (r.fresh_setpoint) {
    msgs::to_msg(r.setpoint, &m.sp);
    m.put(m.ch_sp, 1, m.sp, r.setpoint_time);
  }
  msgs::to_msg(r.command, &m.cmd);
  m.put(m.ch_cmd, 2, m.cmd, r.t);
  msgs::to_msg(r.truth, &m.truth);
  m.put(m.ch_truth, 3, m.truth, r.t);
  if (r.fresh_estimate) {
    msgs::to_msg(r.disturbance_hat, &m.est);
    m.put(m.ch_est, 4, m.est, r.t);
  }
  if (r.fresh_measurement) {
    msgs::to_msg(r.measured, &m.meas);
    m.put(m.ch_meas, 5, m.meas, r.t);
  }
}

void McapSink::close(const MetricsSummary&) {
  Impl& m = *impl_;
  if (!m.writer.close()) throw std::runtime_error("recording: " + m.writer.error());
}

}  // namespace quad::sim
