// Topic names (docs/architecture.md#topics-and-qos, contract), their types, and the XML
// QoS profile each side uses. The one place that names topics: nodes, tests,
// the recorder and quadctl take them from here.
#pragma once
#include "quadPubSubTypes.h"
#include "../common/owner_arbiter.hpp"

namespace quad::dds {

struct TopicSpec {
  const char* name;
  const char* writer_profile;  // <data_writer profile_name=...> in deploy/qos/quad_qos.xml
  const char* reader_profile;  // <data_reader profile_name=...>
  // One owner at a time among the writers, chosen by each typed reader
  // (common/owner_arbiter.hpp, docs/fault-tolerance.md#hot-standby); the samples carry the
  // writer's strength.
  bool exclusive = false;
  int64_t handover_ns = 0;  // exclusive: the owner's silence that hands over
  // The documented deadline (docs/architecture.md#topics-and-qos) our gap check holds
  // every reader and writer of the topic to, to the microsecond [ns]; 0: none.
  // Where the QoS profile also has a DDS deadline it must stand for this one
  // (whole-ms re-arm: configured = documented + 0.9 ms, runtime.hpp). The
  // 1 kHz streams have no DDS deadline: Fast DDS 2.9.1 re-arms it per sample
  // by waking its event thread (docs/timing.md#deadlines).
  int64_t deadline_ns = 0;
};

namespace topics {
// Documented deadlines [ns] (docs/architecture.md#topics-and-qos).
inline constexpr int64_t kStreamDeadlineNs = 3'000'000;      // 1 kHz streams, actuator_cmd
inline constexpr int64_t kSetpointDeadlineNs = 10'000'000;   // attitude_setpoint, 200 Hz
inline constexpr int64_t kReferenceDeadlineNs = 20'000'000;  // reference and mocap, 100 Hz
inline constexpr TopicSpec kTrueState{"quad/plant/true_state", "stream_writer", "stream_reader", false, 0, kStreamDeadlineNs};
inline constexpr TopicSpec kImu{"quad/sensors/imu", "stream_writer", "stream_reader", false, 0, kStreamDeadlineNs};
inline constexpr TopicSpec kMeasuredState{"quad/sensors/measured_state", "stream_writer", "stream_reader", false, 0,
                                         kStreamDeadlineNs};
// estimator.kind ekf: quad-sensors publishes the motion capture (100 Hz: the
// reference's 20 ms deadline), quad-estimator publishes measured_state and its status.
inline constexpr TopicSpec kMocap{"quad/sensors/mocap", "reference_writer", "reference_reader", false, 0, kReferenceDeadlineNs};
inline constexpr TopicSpec kEstimatorStatus{"quad/estimator/status", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kDisturbanceEstimate{"quad/observer/disturbance_estimate", "stream_writer", "stream_reader",
                                               false, 0, kStreamDeadlineNs};
inline constexpr TopicSpec kReference{"quad/trajectory/reference", "reference_writer", "reference_reader", false, 0,
                                     kReferenceDeadlineNs};
inline constexpr TopicSpec kAttitudeSetpoint{"quad/position/attitude_setpoint", "setpoint_writer", "setpoint_reader", true,
                                            kAttitudeSetpointHandoverNs, kSetpointDeadlineNs};
inline constexpr TopicSpec kActuatorCmd{"quad/attitude/actuator_cmd", "actuator_writer", "actuator_reader", true,
                                       kActuatorCmdHandoverNs, kStreamDeadlineNs};
// Every controller instance also publishes its output here (SHARED), so the
// recorder sees standby laws too.
inline constexpr TopicSpec kActuatorCmdDiag{"quad/attitude/actuator_cmd_all", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kAttitudeSetpointDiag{"quad/position/attitude_setpoint_all", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kControlSelect{"quad/control/select", "command_writer", "command_reader"};
inline constexpr TopicSpec kControlStatus{"quad/control/status", "status_writer", "status_reader"};
inline constexpr TopicSpec kHealth{"quad/health", "health_writer", "health_reader"};
// Benchmark topics (best effort streams without deadline).
inline constexpr TopicSpec kBenchPing{"quad/bench/ping", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kBenchPong{"quad/bench/pong", "diag_writer", "diag_reader"};
}  // namespace topics

// Type -> generated TopicDataType.
template <typename T> struct TypeSupportOf;
#define QUAD_TYPE_SUPPORT(T) \
  template <> struct TypeSupportOf<::quad::T> { using type = ::quad::T##PubSubType; };
QUAD_TYPE_SUPPORT(TrueState)
QUAD_TYPE_SUPPORT(Imu)
QUAD_TYPE_SUPPORT(MeasuredState)
QUAD_TYPE_SUPPORT(MocapPose)
QUAD_TYPE_SUPPORT(EstimatorStatus)
QUAD_TYPE_SUPPORT(DisturbanceEstimate)
QUAD_TYPE_SUPPORT(Reference)
QUAD_TYPE_SUPPORT(AttitudeSetpoint)
QUAD_TYPE_SUPPORT(ActuatorCmd)
QUAD_TYPE_SUPPORT(ControlSelect)
QUAD_TYPE_SUPPORT(ControlStatus)
QUAD_TYPE_SUPPORT(Health)
QUAD_TYPE_SUPPORT(Ping)
#undef QUAD_TYPE_SUPPORT

}  // namespace quad::dds
