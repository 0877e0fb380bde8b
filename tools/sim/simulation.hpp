// The whole loop in one process on a simulated clock (docs/quadsim.md): the same cores the distributed nodes run, stepped at their
// configured rates. Deterministic for a seed. Read run() top to bottom:
// disturbance -> plant -> sensors -> observer -> trajectory -> position ->
// attitude (+mixer) -> latency line -> plant.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "../../components/attitude/attitude_stage.hpp"
#include "../../components/common/flight_metrics.hpp"
#include "../../components/common/metrics.hpp"
#include "../../components/common/params.hpp"
#include "../../components/estimator/estimator_score.hpp"
#include "../../components/estimator/estimator_stage.hpp"
#include "../../components/observer/observer_stage.hpp"
#include "../../components/plant/plant_stage.hpp"
#include "../../components/position/position_stage.hpp"
#include "../../components/sensors/sensors_stage.hpp"
#include "../../components/trajectory/trajectory_stage.hpp"

namespace quad::sim {

// The stages the nodes run, in loop order (each node's input rule is its
// stage's), configured from one profile.
struct Stages {
  plant::PlantStage plant;
  sensors::SensorsStage sensors;
  estimator::EstimatorStage estimator;
  observer::ObserverStage observer;
  trajectory::TrajectoryStage trajectory;
  position::PositionStage position;
  attitude::AttitudeStage attitude;

  explicit Stages(const Profile& p) {
    plant.configure(p);
    sensors.configure(p);
    estimator.configure(p);
    observer.configure(p);
    trajectory.configure(p);
    position.configure(p);
    attitude.configure(p);
  }
};

// Everything one plant tick produced (for recording and tests).
struct TickRecord {
  double t = 0.0;
  plant::TruthSample truth;  // what true_state carries (state, environment, failsafe)
  sensors::Measurement measured;
  ReferenceData reference;
  position::PositionOutput setpoint;
  double setpoint_time = 0.0;     // sim time the setpoint was computed [s]
  attitude::AttitudeOutput command;
  Vector6 disturbance_hat = Vector6::Zero();
  // Which topics would have published a new sample this tick (the rates).
  bool fresh_measurement = false, fresh_estimate = false, fresh_reference = false, fresh_setpoint = false;
  bool command_arrived = false;  // `command` reached the plant this tick (a new one, not held)
};

// An event a stage reported (a rejection, a failsafe mode, a recovery), as a node's health log has it.
struct SimEvent {
  double t_s;
  std::string text;
};

struct SimResult {
  static constexpr size_t kMaxEvents = 256;
  MetricsSummary metrics;
  std::vector<SimEvent> events;  // the first kMaxEvents, in order
  double sim_time_s = 0.0;
  double wall_time_s = 0.0;
  double realtime_factor = 0.0;
  // The vehicle-ground link (when active): samples sent across it, and lost.
  bool link_active = false;
  uint64_t link_sent = 0, link_lost = 0;
  double ground_clock_s = 0.0;  // the ground side's last sim time (behind a cut link it stops)
  // estimator.kind ekf: how its estimate followed the truth in the window.
  estimator::EstimatorSummary estimator;
};

struct SwapRequest {
  double t_s;
  std::string component;  // attitude | position
  std::string law;
};

// A component that stops for a while (a process stall, SIGSTOP, a VM pause),
// as a distributed node would: its last output stays published, and when it
// resumes it steps once over the gap (clamped as the nodes clamp it). When the
// attitude controller stalls, the plant's failsafe sees the commands stop;
// when the sensors stall, the input-triggered observer and attitude controller
// (runtime.trigger=input) wait with them.
struct StallRequest {
  double t_s;
  std::string component;  // sensors | observer | trajectory | position | attitude
  double duration_ms;
};
inline bool is_stallable(const std::string& c) {
  return c == "sensors" || c == "observer" || c == "trajectory" || c == "position" || c == "attitude";
}

// The vehicle-ground link changes at t_s (degrade, cut with loss 100 %,
// restore with all zero): quadsim --link-at, docs/hosts-and-links.md#the-link-in-quadsim. Samples already
// in flight keep the delay they were sent with.
struct LinkChange {
  double t_s;
  LinkParams link;
};

// What happens during a flight besides the scenario itself.
struct FlightEvents {
  std::vector<SwapRequest> swaps;
  std::vector<StallRequest> stalls;
  std::vector<LinkChange> links;  // in time order
  // The trajectory holds from this plant time on (a fleet's separation failsafe); negative: never.
  double hold_at_s = -1.0;
};

class Simulation {
 public:
  // Throws ConfigError / std::invalid_argument on an inconsistent profile.
  explicit Simulation(const Profile& profile);
  // on_tick (optional) sees every plant tick; swaps and stalls happen at their times.
  SimResult run(const std::function<void(const TickRecord&)>& on_tick = {}, const FlightEvents& events = {});

 private:
  Profile profile_;
};

}  // namespace quad::sim
