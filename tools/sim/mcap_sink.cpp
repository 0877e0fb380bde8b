#include "mcap_sink.hpp"

#include <stdexcept>

#include "../../components/common/config.hpp"
#include "../../components/recorder/mcap_writer.hpp"
#include "idl_text.hpp"
#include "quadPubSubTypes.h"

namespace quad::sim {

namespace {
template <typename Dst, typename Src> void copy_into(Dst& dst, const Src& src) {
  for (size_t i = 0; i < dst.size(); ++i) dst[i] = src[static_cast<int>(i)];
}
}  // namespace

struct McapSink::Impl {
  recorder::McapWriter writer;
  Profile profile;
  uint16_t ch_truth = 0, ch_meas = 0, ch_est = 0, ch_ref = 0, ch_sp = 0, ch_cmd = 0;
  uint64_t seq[8] = {};
  eprosima::fastrtps::rtps::SerializedPayload_t payload{64 * 1024};
  TrueState truth;
  MeasuredState meas;
  DisturbanceEstimate est;
  Reference ref;
  AttitudeSetpoint sp;
  ActuatorCmd cmd;

  template <typename PubSub, typename T> void put(uint16_t ch, int slot, T& msg, double sim_time) {
    PubSub type;
    msg.hdr().seq(++seq[slot]);
    const auto ns = static_cast<int64_t>(sim_time * 1e9 + 0.5);
    msg.hdr().stamp_ns(ns);
    msg.hdr().sim_time(sim_time);
    payload.length = 0;
    payload.pos = 0;
    if (!type.serialize(&msg, &payload)) throw std::runtime_error("recording: cannot serialize a sample");
    if (!writer.write_message(ch, static_cast<uint32_t>(seq[slot]), static_cast<uint64_t>(ns) + 1, static_cast<uint64_t>(ns) + 1,
                              payload.data, payload.length))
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
  auto channel = [&](const char* topic, const char* type) {
    return m.writer.add_channel(m.writer.add_schema(type, "omgidl", kIdlText), topic, "cdr");
  };
  m.ch_truth = channel("quad/plant/true_state", "quad::TrueState");
  m.ch_meas = channel("quad/sensors/measured_state", "quad::MeasuredState");
  m.ch_est = channel("quad/observer/disturbance_estimate", "quad::DisturbanceEstimate");
  m.ch_ref = channel("quad/trajectory/reference", "quad::Reference");
  m.ch_sp = channel("quad/position/attitude_setpoint", "quad::AttitudeSetpoint");
  m.ch_cmd = channel("quad/attitude/actuator_cmd", "quad::ActuatorCmd");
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
    copy_into(m.ref.position(), r.reference.position);
    copy_into(m.ref.velocity(), r.reference.velocity);
    copy_into(m.ref.acceleration(), r.reference.acceleration);
    m.ref.yaw(r.reference.yaw);
    m.ref.yaw_rate(r.reference.yaw_rate);
    m.ref.yaw_acceleration(r.reference.yaw_acceleration);
    m.put<ReferencePubSubType>(m.ch_ref, 0, m.ref, r.reference.sim_time);
  }
  if (r.fresh_setpoint) {
    copy_into(m.sp.attitude(), r.setpoint.attitude);
    copy_into(m.sp.rate(), r.setpoint.rate);
    copy_into(m.sp.acceleration(), r.setpoint.acceleration);
    copy_into(m.sp.virtual_accel(), r.setpoint.virtual_accel);
    m.sp.thrust_u1(r.setpoint.thrust_u1);
    m.put<AttitudeSetpointPubSubType>(m.ch_sp, 1, m.sp, r.setpoint_time);
  }
  copy_into(m.cmd.rotor_speed(), r.command.mix.rotor_speed);
  copy_into(m.cmd.wrench_desired(), r.command.desired);
  copy_into(m.cmd.wrench_achieved(), r.command.mix.achieved);
  m.put<ActuatorCmdPubSubType>(m.ch_cmd, 2, m.cmd, r.t);
  copy_into(m.truth.position(), r.truth.position);
  copy_into(m.truth.velocity(), r.truth.velocity);
  copy_into(m.truth.attitude(), r.truth.attitude);
  copy_into(m.truth.euler_rates(), r.truth.euler_rates);
  copy_into(m.truth.body_rates(), body_rates_from_euler(r.truth.attitude, r.truth.euler_rates));
  copy_into(m.truth.rotor_speed(), r.rotor_speed);
  copy_into(m.truth.disturbance(), r.disturbance);
  copy_into(m.truth.disturbance_lumped(), r.disturbance_lumped);
  copy_into(m.truth.drag(), r.drag);
  m.put<TrueStatePubSubType>(m.ch_truth, 3, m.truth, r.t);
  if (r.fresh_estimate) {
    copy_into(m.est.estimate(), r.disturbance_hat);
    m.put<DisturbanceEstimatePubSubType>(m.ch_est, 4, m.est, r.t);
  }
  if (r.fresh_measurement) {
    copy_into(m.meas.position(), r.measured.state.position);
    copy_into(m.meas.velocity(), r.measured.state.velocity);
    copy_into(m.meas.attitude(), r.measured.state.attitude);
    copy_into(m.meas.euler_rates(), r.measured.state.euler_rates);
    m.put<MeasuredStatePubSubType>(m.ch_meas, 5, m.meas, r.t);
  }
}

void McapSink::close(const MetricsSummary&) {
  Impl& m = *impl_;
  m.writer.add_metadata("run", {{"scenario", m.profile.scenario.name}, {"controller", m.profile.controller.attitude},
                                {"form", m.profile.controller.form}, {"mode", "inprocess"}, {"profile", profile_to_yaml(m.profile)}});
  if (!m.writer.close()) throw std::runtime_error("recording: " + m.writer.error());
}

}  // namespace quad::sim
