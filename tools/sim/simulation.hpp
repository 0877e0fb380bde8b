// The whole loop in one process on a simulated clock (ARCHITECTURE.md
// section 9): the same cores the distributed nodes run, stepped at their
// configured rates. Deterministic for a seed. Read run() top to bottom:
// disturbance -> plant -> sensors -> observer -> trajectory -> position ->
// attitude (+mixer) -> latency line -> plant.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "../../components/attitude/attitude_laws.hpp"
#include "../../components/common/flight_metrics.hpp"
#include "../../components/common/metrics.hpp"
#include "../../components/common/params.hpp"
#include "../../components/observer/disturbance_observer.hpp"
#include "../../components/plant/disturbance.hpp"
#include "../../components/plant/vehicle_model.hpp"
#include "../../components/position/position_laws.hpp"
#include "../../components/sensors/sensors.hpp"
#include "../../components/trajectory/trajectory.hpp"

namespace quad::sim {

// Everything one plant tick produced (for recording and tests).
struct TickRecord {
  double t = 0.0;
  RigidState truth;
  sensors::Measurement measured;
  ReferenceData reference;
  position::PositionOutput setpoint;
  double setpoint_time = 0.0;     // sim time the setpoint was computed [s]
  attitude::AttitudeOutput command;
  Vector6 disturbance, disturbance_lumped, disturbance_hat, drag;
  Vector4 rotor_speed;
  // Which topics would have published a new sample this tick (the rates).
  bool fresh_measurement = false, fresh_estimate = false, fresh_reference = false, fresh_setpoint = false;
};

struct SimResult {
  MetricsSummary metrics;
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double realtime_factor = 0.0;
};

struct SwapRequest {
  double t_s;
  std::string component;  // attitude | position
  std::string law;
};

class Simulation {
 public:
  // Throws ConfigError / std::invalid_argument on an inconsistent profile.
  explicit Simulation(const Profile& profile);
  // on_tick (optional) sees every plant tick; swaps are applied at their times.
  SimResult run(const std::function<void(const TickRecord&)>& on_tick = {},
                const std::vector<SwapRequest>& swaps = {});

 private:
  Profile profile_;
};

}  // namespace quad::sim
