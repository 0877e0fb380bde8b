// An open-loop re-run of one controller against a recorded flight, in
// process (no DDS): the component's stage (the one its node and quadsim
// drive) is fed the recording's inputs tick by tick, and its outputs are
// compared with the recorded ones field by field. With the recorded profile
// and a quadsim recording the outputs are the recorded ones bit for bit; a
// changed gain or law (--set) shows by how much they move.
#pragma once
#include <algorithm>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "quad.h"

namespace quad::sim {

struct FieldComparison {
  std::string name;            // e.g. "rotor_speed[1]"
  double max_abs_diff = 0.0;   // largest |replayed - recorded|
  double rmse = 0.0;           // over the compared ticks
  long differing = 0;          // ticks where the two are not the same bits
};

struct OpenLoopResult {
  std::string component;
  long ticks = 0;       // recorded outputs compared
  long identical = 0;   // of them: every field the same bits
  std::vector<FieldComparison> fields;
  bool truncated = false;  // the recording ended without its footer
  bool bit_identical() const { return ticks > 0 && identical == ticks; }
};

// Compares a controller's outputs with the recorded ones, field by field
// (the same bits or not, largest difference, RMSE); csv_path (when not
// empty) gets a row per tick: t and each field recorded, replayed;
// record_path (when not empty) an MCAP with both as samples: the recorded
// ones on their topic, the re-run's on replay/<topic> (Foxglove plots them
// side by side), each at its tick's sim time.
class OutputComparer {
 public:
  OutputComparer(const std::string& component, const std::string& csv_path,  // attitude | position
                 const std::string& record_path = "");
  ~OutputComparer();
  void add(double t, const ActuatorCmd& recorded, const ActuatorCmd& replayed);
  void add(double t, const AttitudeSetpoint& recorded, const AttitudeSetpoint& replayed);
  // The figures; closes the files (throws std::runtime_error when the MCAP cannot be written).
  void finish(OpenLoopResult* r);

 private:
  struct Recording;
  void add(double t, const std::vector<double>& recorded, const std::vector<double>& replayed);
  std::vector<FieldComparison> fields_;
  std::vector<double> sum_sq_;
  long ticks_ = 0, identical_ = 0;
  std::ofstream csv_;
  std::unique_ptr<Recording> recording_;
};

// A recording's samples gathered into ticks by sim time: a recorder writes
// each topic's batch in turn, quadsim a tick at a time, so a tick is handed
// on (oldest first) once the file is `reorder_s` of sim time past it.
template <typename Tick> class TickWindow {
 public:
  explicit TickWindow(double reorder_s) : reorder_s_(reorder_s) {}
  // The tick of sim time t, after emit(tick) for every tick older than the window.
  template <typename Emit> Tick& at(double t, Emit&& emit) {
    newest_ = std::max(newest_, t);
    while (!pending_.empty() && pending_.begin()->first < newest_ - reorder_s_) {
      emit(pending_.begin()->second);
      pending_.erase(pending_.begin());
    }
    return pending_[t];  // a sample later than the window: a tick of its own, handed on late
  }
  template <typename Emit> void flush(Emit&& emit) {
    for (auto& entry : pending_) emit(entry.second);
    pending_.clear();
  }

 private:
  double reorder_s_, newest_ = -1e300;
  std::map<double, Tick> pending_;
};

// Throws std::invalid_argument on bad input: an unknown component, an
// unreadable or non-MCAP file, a recording without the component's topics or
// profile, a bad --set. csv_path and record_path: OutputComparer's.
OpenLoopResult run_open_loop(const std::string& mcap_path, const std::string& component,
                             const std::vector<std::string>& sets, const std::string& csv_path,
                             const std::string& record_path = "");

}  // namespace quad::sim
