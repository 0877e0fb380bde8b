// Writing a run folder's summary (docs/recording.md#summaryjson, contract keys).
#pragma once
#include <map>
#include <string>

#include "../common/fleet.hpp"
#include "../common/json.hpp"
#include "../common/params.hpp"
#include "../common/metrics.hpp"
#include "../estimator/estimator_score.hpp"

namespace quad::summary {

struct RunMeta {
  std::string scenario, controller, mode = "inprocess", form;
  bool observer = true, noise = true;
  unsigned long seed = 1;
  double duration_s = 0.0;
};

// Writes scenario/controller/mode/duration/window, tracking, observer, effort
// and verdict into an open JSON object (the caller may add timing keys).
void write_summary_fields(JsonWriter& json, const RunMeta& meta, const MetricsSummary& m);

// summary.json `estimator` (docs/estimation.md): nothing for kind none.
void write_estimator(JsonWriter& json, const estimator::EstimatorSummary& e);

// summary.json `fleet` (docs/fleet.md#summaryjson): vehicles, min_separation_m
// (null for one vehicle), formation error, time to assemble, separation events.
void write_fleet(JsonWriter& json, const std::vector<FleetVehicle>& vehicles, const fleet::FleetSummary& s);
// A fleet's whole summary.json (docs/fleet.md#summaryjson): scenario, controller,
// deployment, verdict, `fleet`, and per vehicle its name, seed, verdict, RMSE
// and its own summary's path (vehicles/NAME/summary.json).
std::string fleet_summary_json(const Profile& fleet_profile, const std::string& deployment, const std::string& verdict,
                               const fleet::FleetSummary& s, const std::vector<MetricsSummary>& vehicles);

// Writes `text` to `path`; throws std::runtime_error with the path on failure.
void write_text_file(const std::string& path, const std::string& text);
void make_directories(const std::string& path);
// `object` (a JSON object's text) with `key: value_json` added as its last
// member; `object` unchanged when it does not end in '}' or value_json is empty.
std::string with_member(const std::string& object, const std::string& key, const std::string& value_json);
// summary.json with the netns deployment's section (deploy/up.sh --netns
// writes RUN/deployment.json): the recorder and quad-report both add it.
std::string with_deployment(const std::string& summary, const std::string& run_dir);

// A recording's "run" metadata (scenario, laws, form, mode, the whole
// profile): the recorder's and quadsim's recordings carry the same.
std::map<std::string, std::string> run_metadata(const Profile& p, const std::string& mode);

}  // namespace quad::summary
