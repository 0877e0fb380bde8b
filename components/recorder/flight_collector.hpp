// Turns the topic samples of a flight (live from DDS in quad-recorder, or
// decoded from recording.mcap in quad-report) into the run's summary.json
// (docs/recording.md#summaryjson). One place for both paths.
#pragma once
#include <array>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "../summary/summary_io.hpp"
#include "../common/flight_metrics.hpp"
#include "../common/topic_table.hpp"
#include "../common/owner_arbiter.hpp"
#include "../estimator/estimator_score.hpp"
#include "quad.h"

namespace quad::recorder {

// Per topic: received, lost in gaps, and sent before the recorder matched the writer.
struct TopicCounts { uint64_t received = 0, lost = 0, missed_at_start = 0; };

class FlightCollector {
 public:
  void configure(const Profile& profile);
  void on(const ::quad::Reference& r);
  void on(const ::quad::AttitudeSetpoint& s);
  void on(const ::quad::ActuatorCmd& c);
  void on(const ::quad::TrueState& s);
  void on(const ::quad::DisturbanceEstimate& e);
  void on(const ::quad::Health& h);
  // estimator.kind ekf: the estimate (measured_state) against the truth of its
  // tick, and the estimator's counters (summary.json `estimator`).
  void on(const ::quad::MeasuredState& m);
  void on(const ::quad::EstimatorStatus& s);
  bool estimated() const { return estimated_; }
  // A recording (or a raw subscription) holds every writer of the exclusive
  // topics (standby pairs, injectors): true for the owner's samples, the ones
  // the flight used. The readers' arbiter (docs/fault-tolerance.md#hot-standby) replayed on the
  // writers' send stamps; a silence all writers share (a machine stall) is
  // excused. Call once per sample, in arrival order.
  bool owner_sample(const ::quad::AttitudeSetpoint& s);
  bool owner_sample(const ::quad::ActuatorCmd& c);

  // The one way a sample reaches the flight's metrics: its CDR bytes on
  // `topic`, decoded and fed to on(); on the exclusive topics only the
  // owner's (owners_checked: the caller has arbitrated already). False when
  // the bytes do not decode; a topic the flight does not use is ignored.
  bool feed(const TopicSpec& topic, const uint8_t* bytes, size_t size, bool owners_checked = false);

  double sim_time() const { return sim_now_; }
  double position_error() const { return err_now_; }
  int failsafe_mode() const { return failsafe_mode_; }
  unsigned long long deadline_misses() const;
  MetricsSummary metrics() const { return metrics_.summary(); }
  const std::vector<std::string>& events() const { return events_; }
  // summary.json text; counts: per topic received/lost.
  std::string summary_json(const std::string& mode, const std::map<std::string, TopicCounts>& counts) const;

 private:
  Profile profile_;
  FlightMetrics metrics_;
  std::map<std::string, ::quad::Health> healths_;
  std::vector<std::string> events_;
  std::set<std::string> seen_events_;
  double sim_now_ = 0.0, err_now_ = 0.0;
  int failsafe_mode_ = 0;
  OwnerArbiter setpoint_owner_{kAttitudeSetpointHandoverNs}, command_owner_{kActuatorCmdHandoverNs};
  bool estimated_ = false;
  bool after_end_ = false;  // health after the scenario's end came and was left out
  std::array<std::pair<double, RigidState>, 64> recent_truth_{};  // by sim time; the estimate comes after its truth
  size_t recent_truth_next_ = 0;
  estimator::EstimatorScore estimator_score_;
  estimator::EkfCounters estimator_counters_;
};

}  // namespace quad::recorder
