// The topic table (common/topic_table.hpp) with each type's DDS type support.
#pragma once
#include "../common/topic_table.hpp"
#include <string>

#include "quadPubSubTypes.h"

namespace quad::dds {

using ::quad::TopicSpec;
namespace topics = ::quad::topics;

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

// The largest serialized sample of a topic's type [bytes] (a raw reader's buffers); 0 for an unknown type.
inline uint32_t max_serialized_size(const TopicSpec& spec) {
  const std::string type = spec.type_name;
#define QUAD_MAX_SIZE(T) if (type == "quad::" #T) return ::quad::T##PubSubType().m_typeSize;
  QUAD_MAX_SIZE(TrueState) QUAD_MAX_SIZE(Imu) QUAD_MAX_SIZE(MeasuredState) QUAD_MAX_SIZE(MocapPose)
  QUAD_MAX_SIZE(EstimatorStatus) QUAD_MAX_SIZE(DisturbanceEstimate) QUAD_MAX_SIZE(Reference)
  QUAD_MAX_SIZE(AttitudeSetpoint) QUAD_MAX_SIZE(ActuatorCmd) QUAD_MAX_SIZE(ControlSelect)
  QUAD_MAX_SIZE(ControlStatus) QUAD_MAX_SIZE(Health) QUAD_MAX_SIZE(Ping)
#undef QUAD_MAX_SIZE
  return 0;
}

}  // namespace quad::dds
