// The one table of topics (docs/architecture.md#topics-and-qos, contract):
// name, IDL type, the XML QoS profile of each side, ownership and the
// documented deadline. No DDS header: the nodes (through dds/topics.hpp), the
// recorder, quadsim's recording sink, quad-report and quadctl take them from here.
#pragma once
#include <cstdint>
#include <cstring>
#include <string>

#include "owner_arbiter.hpp"

namespace quad {

struct TopicSpec {
  const char* name;
  const char* type_name;       // the IDL type (idl/quad.idl), as MCAP schemas and DDS name it
  const char* writer_profile;  // <data_writer profile_name=...> in deploy/qos/quad_qos.xml
  const char* reader_profile;  // <data_reader profile_name=...>
  // One owner at a time among the writers, chosen by each typed reader
  // (common/owner_arbiter.hpp, docs/fault-tolerance.md#hot-standby); the samples carry the
  // writer's strength.
  bool exclusive = false;
  int64_t handover_ns = 0;  // exclusive: the owner's silence that hands over
  // The documented deadline our gap check holds every reader and writer of
  // the topic to, to the microsecond [ns]; 0: none. Where the QoS profile also
  // has a DDS deadline it must stand for this one (whole-ms re-arm: configured
  // = documented + 0.9 ms, dds/runtime.hpp). The 1 kHz streams have no DDS
  // deadline: Fast DDS 2.9.1 re-arms it per sample by waking its event thread
  // (docs/timing.md#deadlines).
  int64_t deadline_ns = 0;
};

namespace topics {
// Documented deadlines [ns] (docs/architecture.md#topics-and-qos).
inline constexpr int64_t kStreamDeadlineNs = 3'000'000;      // 1 kHz streams, actuator_cmd
inline constexpr int64_t kSetpointDeadlineNs = 10'000'000;   // attitude_setpoint, 200 Hz
inline constexpr int64_t kReferenceDeadlineNs = 20'000'000;  // reference and mocap, 100 Hz

inline constexpr TopicSpec kTrueState{"quad/plant/true_state", "quad::TrueState", "stream_writer", "stream_reader", false, 0,
                                      kStreamDeadlineNs};
inline constexpr TopicSpec kImu{"quad/sensors/imu", "quad::Imu", "stream_writer", "stream_reader", false, 0, kStreamDeadlineNs};
inline constexpr TopicSpec kMeasuredState{"quad/sensors/measured_state", "quad::MeasuredState", "stream_writer", "stream_reader",
                                          false, 0, kStreamDeadlineNs};
// estimator.kind ekf: quad-sensors publishes the motion capture (100 Hz: the
// reference's 20 ms deadline), quad-estimator publishes measured_state and its status.
inline constexpr TopicSpec kMocap{"quad/sensors/mocap", "quad::MocapPose", "reference_writer", "reference_reader", false, 0,
                                  kReferenceDeadlineNs};
inline constexpr TopicSpec kEstimatorStatus{"quad/estimator/status", "quad::EstimatorStatus", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kDisturbanceEstimate{"quad/observer/disturbance_estimate", "quad::DisturbanceEstimate",
                                                "stream_writer", "stream_reader", false, 0, kStreamDeadlineNs};
inline constexpr TopicSpec kReference{"quad/trajectory/reference", "quad::Reference", "reference_writer", "reference_reader",
                                      false, 0, kReferenceDeadlineNs};
inline constexpr TopicSpec kAttitudeSetpoint{"quad/position/attitude_setpoint", "quad::AttitudeSetpoint", "setpoint_writer",
                                             "setpoint_reader", true, kAttitudeSetpointHandoverNs, kSetpointDeadlineNs};
inline constexpr TopicSpec kActuatorCmd{"quad/attitude/actuator_cmd", "quad::ActuatorCmd", "actuator_writer", "actuator_reader",
                                        true, kActuatorCmdHandoverNs, kStreamDeadlineNs};
// Every controller instance also publishes its output here (SHARED), so the
// recorder sees standby laws too.
inline constexpr TopicSpec kActuatorCmdDiag{"quad/attitude/actuator_cmd_all", "quad::ActuatorCmd", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kAttitudeSetpointDiag{"quad/position/attitude_setpoint_all", "quad::AttitudeSetpoint", "diag_writer",
                                                 "diag_reader"};
inline constexpr TopicSpec kControlSelect{"quad/control/select", "quad::ControlSelect", "command_writer", "command_reader"};
inline constexpr TopicSpec kControlStatus{"quad/control/status", "quad::ControlStatus", "status_writer", "status_reader"};
inline constexpr TopicSpec kHealth{"quad/health", "quad::Health", "health_writer", "health_reader"};
// Benchmark topics (best effort streams without deadline).
inline constexpr TopicSpec kBenchPing{"quad/bench/ping", "quad::Ping", "diag_writer", "diag_reader"};
inline constexpr TopicSpec kBenchPong{"quad/bench/pong", "quad::Ping", "diag_writer", "diag_reader"};

// The flight's topics in the order a tick's samples are aligned in (the
// flight metrics: reference, setpoint, command, true state, estimate, the
// estimator's output), then the rest; the recorder records them in this order.
inline constexpr const TopicSpec* kFlight[] = {&kReference, &kAttitudeSetpoint, &kActuatorCmd, &kTrueState,
                                               &kDisturbanceEstimate, &kMeasuredState, &kHealth, &kImu,
                                               &kAttitudeSetpointDiag, &kActuatorCmdDiag, &kControlSelect,
                                               &kControlStatus, &kMocap, &kEstimatorStatus};

// The first segments of the table's names: no vehicle may be called so
// (a vehicle's names would read as another topic's).
inline constexpr const char* kReservedSegments[] = {"plant",    "sensors", "estimator", "observer", "trajectory",
                                                    "position", "attitude", "control",  "health",   "bench"};

// A vehicle's name (fleet, docs/fleet.md): 1-24 of [a-z0-9_], starting with a
// letter, not a reserved segment. nullptr when valid, else why not.
inline const char* vehicle_name_fault(const std::string& name) {
  if (name.empty() || name.size() > 24) return "must be 1-24 characters";
  if (name[0] < 'a' || name[0] > 'z') return "must start with a lower-case letter";
  for (char c : name)
    if (!((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_')) return "may hold only a-z, 0-9 and _";
  for (const char* r : kReservedSegments)
    if (name == r) return "is a segment of the topic names (plant, sensors, ..., health, bench)";
  return nullptr;
}

// The DDS name of a topic for a vehicle: "quad/<vehicle>/plant/true_state";
// the table's own name for the single vehicle (an empty name).
inline std::string vehicle_topic(const char* name, const std::string& vehicle) {
  if (vehicle.empty() || std::strncmp(name, "quad/", 5) != 0) return name;
  return "quad/" + vehicle + "/" + (name + 5);
}

// The topic of this name among kFlight, a vehicle's name included
// ("quad/<vehicle>/..."); nullptr when none. `vehicle` (optional) gets the
// vehicle's name, empty for the single vehicle.
inline const TopicSpec* find(const char* name, std::string* vehicle = nullptr) {
  for (const TopicSpec* t : kFlight)
    if (std::strcmp(t->name, name) == 0) {
      if (vehicle) vehicle->clear();
      return t;
    }
  if (std::strncmp(name, "quad/", 5) != 0) return nullptr;
  const char* slash = std::strchr(name + 5, '/');
  if (!slash) return nullptr;
  const std::string v(name + 5, slash);
  if (vehicle_name_fault(v)) return nullptr;
  const std::string base = "quad" + std::string(slash);
  for (const TopicSpec* t : kFlight)
    if (base == t->name) {
      if (vehicle) *vehicle = v;
      return t;
    }
  return nullptr;
}
}  // namespace topics

}  // namespace quad
