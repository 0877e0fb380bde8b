// The components that fly a vehicle: each runs as quad-<name> in a process
// of its own (node_main.cpp) or with the others on one participant in
// quad-vehicle (vehicle_node.cpp; docs/fleet.md#one-process-per-vehicle).
#pragma once
#include "dds/node.hpp"

namespace quad::nodes {

extern const dds::Component kPlant, kSensors, kEstimator, kObserver, kTrajectory, kPosition, kAttitude;

}  // namespace quad::nodes
