// quad-report: a recording (or a run folder) -> summary.json, report.md and
// plots/*.png (via tools/plot_report.py), and per-topic CSV (--csv DIR).
//   quad-report runs/<id> | runs/<id>/recording.mcap [--out DIR] [--csv DIR] [--no-plots]
// A fleet's run folder (deploy/up.sh --vehicles): each vehicle's report, and
// the fleet's summary.json from their true states on the common clock.
// Truncated or corrupt files give a clear error (exit 2), never a crash.
#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <vector>
#include <string>

#include "common/cli.hpp"
#include "common/config.hpp"
#include "mcap/mcap_reader.hpp"
#include "cdr/cdr.hpp"
#include "common/topic_table.hpp"
#include "recorder/flight_collector.hpp"
#include "summary/summary_io.hpp"

using namespace quad;
using namespace quad::recorder;
using namespace quad::mcap;

namespace {

[[noreturn]] void die(const std::string& m, int code = 2) {
  std::fprintf(stderr, "quad-report: %s\n", m.c_str());
  std::exit(code);
}

template <typename T> bool decode(const McapMessage& m, T* out) { return cdr::decode_cdr(m.data, m.size, out); }

// One CSV per topic with the columns plots and users need.
class CsvSet {
 public:
  explicit CsvSet(const std::string& dir) : dir_(dir) { summary::make_directories(dir); }
  ~CsvSet() { for (auto& [k, f] : files_) std::fclose(f); }
  FILE* get(const std::string& name, const char* header) {
    auto it = files_.find(name);
    if (it != files_.end()) return it->second;
    FILE* f = std::fopen((dir_ + "/" + name + ".csv").c_str(), "w");
    if (!f) die("cannot write " + dir_ + "/" + name + ".csv");
    std::fputs(header, f);
    files_[name] = f;
    return f;
  }

 private:
  std::string dir_;
  std::map<std::string, FILE*> files_;
};

struct Options {
  std::string mcap, out_dir, data_dir;
  bool plots = true;
  std::string fleet_dir;  // a fleet's run folder: every vehicle's report and the fleet's
};

const char* kUsage =
    "usage: quad-report RUN_DIR|recording.mcap [--out DIR] [--csv DIR] [--no-plots] [--vehicle NAME]\n"
    "  rebuilds summary.json (and report.md, plots/, CSVs) from a recording; a fleet's RUN_DIR\n"
    "  (deploy/up.sh --vehicles): every vehicle's and the fleet's summary.json, or --vehicle NAME's alone\n"
    "exit codes: 0 ok (also verdict no_data: no state in the window), 1 no readable message, 2 bad arguments or file\n";

Options parse_args(int argc, char** argv) {
  cli::standard_flags(argc, argv, "quad-report", kUsage);
  Options o;
  std::string input, csv_dir, vehicle;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "--out" || a == "--csv" || a == "--vehicle") && i + 1 >= argc) cli::usage_error("quad-report", a + " needs a value", kUsage);
    if (a == "--out") o.out_dir = argv[++i];
    else if (a == "--csv") csv_dir = argv[++i];
    else if (a == "--no-plots") o.plots = false;
    else if (a == "--vehicle") vehicle = argv[++i];
    else if (!a.empty() && a[0] == '-') cli::usage_error("quad-report", "unknown option '" + a + "'", kUsage);
    else input = a;
  }
  if (input.empty()) cli::usage_error("quad-report", "which recording? (a run folder or a .mcap file)", kUsage);
  if (!vehicle.empty()) {
    if (!std::filesystem::exists(input + "/fleet")) cli::usage_error("quad-report", "--vehicle needs a fleet's run folder", kUsage);
    input += "/vehicles/" + vehicle;
    if (!std::filesystem::is_directory(input)) die("the fleet has no vehicle '" + vehicle + "' ('" + input + "' not found)");
  } else if (std::filesystem::exists(input + "/fleet")) {
    if (!csv_dir.empty()) cli::usage_error("quad-report", "--csv is per vehicle: report a vehicle's folder (RUN/vehicles/NAME)", kUsage);
    o.fleet_dir = input;
    o.out_dir = o.out_dir.empty() ? input : o.out_dir;
    return o;
  }
  o.mcap = std::filesystem::is_directory(input) ? input + "/recording.mcap" : input;
  if (!std::filesystem::exists(o.mcap)) die("'" + o.mcap + "' not found");
  if (o.out_dir.empty()) o.out_dir = std::filesystem::path(o.mcap).parent_path().string();
  if (o.out_dir.empty()) o.out_dir = ".";
  o.data_dir = csv_dir.empty() ? o.out_dir + "/data" : csv_dir;
  return o;
}

// First pass: the metadata, and the profile the flight ran with (the
// defaults for a recording without one).
Profile recording_profile(const std::string& mcap, McapReadResult* meta) {
  std::map<uint16_t, McapChannel> channels;
  *meta = read_mcap(mcap, &channels, [](const McapChannel&, const McapMessage&) {});
  if (!meta->ok) die(meta->error);
  try {
    auto it = meta->metadata.find("run");
    return it != meta->metadata.end() && it->second.count("profile")
               ? load_profile_text(it->second.at("profile"), mcap + " (run metadata)")
               : load_profile("", {});
  } catch (const ConfigError& e) {
    die(e.what());
  }
}

// The flight's samples as recorded (the owner's setpoints and commands only:
// every writer is recorded), fed to the flight collector by (sim_time, the
// topic's place in the topic table), not in file order: the live recorder
// writes in arrival order, which depends on the machine; this order is the
// one quadsim feeds its own metrics in (reference, setpoint, command, true
// state, estimate), so quad-report reproduces quadsim exactly.
// A vehicle's true positions: publish time (CLOCK_MONOTONIC, one clock on one
// machine) [ns], its plant's sim time [s], position [m].
struct Track {
  std::vector<int64_t> stamp_ns;
  std::vector<double> sim_time;
  std::vector<Vector3> position;
};

struct Recording {
  struct Item { double t; int priority; const TopicSpec* topic; size_t offset, size; };
  std::vector<Item> order;
  std::vector<uint8_t> bytes;  // every kept sample's CDR bytes, back to back
  std::map<std::string, TopicCounts> counts;

  void keep(const TopicSpec& topic, const McapMessage& m, double t) {
    const auto* first = std::begin(topics::kFlight);
    const int priority = static_cast<int>(std::find(first, std::end(topics::kFlight), &topic) - first);
    order.push_back({t, priority, &topic, bytes.size(), m.size});
    bytes.insert(bytes.end(), m.data, m.data + m.size);
  }
  void feed_in_order(FlightCollector& flight) {
    std::stable_sort(order.begin(), order.end(), [](const Item& a, const Item& b) {
      return a.t != b.t ? a.t < b.t : a.priority < b.priority;
    });
    for (const Item& it : order) flight.feed(*it.topic, bytes.data() + it.offset, it.size, true);
  }
};

// Second pass: keeps the flight's samples in `rec` (health and the
// estimator's status straight into `flight`) and writes one CSV per topic into data_dir.
// `track` (optional, a fleet's vehicle): every true state's stamp, sim time and position.
McapReadResult read_recording(const std::string& mcap, const std::string& data_dir, FlightCollector& flight, Recording* rec,
                              Track* track = nullptr) {
  auto& counts = rec->counts;
  FlightCollector owners;  // which setpoints and commands the flight used
  CsvSet csv(data_dir);    // flushed and closed on return, before anyone reads them
  std::map<uint16_t, McapChannel> channels;
  return read_mcap(mcap, &channels, [&](const McapChannel& ch, const McapMessage& m) {
    auto& c = counts[ch.topic];
    ++c.received;
    const TopicSpec* spec = topics::find(ch.topic.c_str());
    if (!spec) return;
    if (spec == &topics::kTrueState) {
      TrueState s;
      if (!decode(m, &s)) return;
      rec->keep(*spec, m, s.hdr().sim_time());
      if (track) {
        track->stamp_ns.push_back(s.hdr().stamp_ns());
        track->sim_time.push_back(s.hdr().sim_time());
        track->position.emplace_back(s.position()[0], s.position()[1], s.position()[2]);
      }
      FILE* f = csv.get("true_state", "sim_time,x,y,z,phi,theta,psi,vx,vy,vz,w1,w2,w3,w4,d_x,d_y,d_z,d_phi,d_theta,d_psi,kx,kphi,failsafe\n");
      std::fprintf(f, "%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%d\n",
                   s.hdr().sim_time(), s.position()[0], s.position()[1], s.position()[2], s.attitude()[0], s.attitude()[1], s.attitude()[2],
                   s.velocity()[0], s.velocity()[1], s.velocity()[2], s.rotor_speed()[0], s.rotor_speed()[1], s.rotor_speed()[2], s.rotor_speed()[3],
                   s.disturbance_lumped()[0], s.disturbance_lumped()[1], s.disturbance_lumped()[2], s.disturbance_lumped()[3],
                   s.disturbance_lumped()[4], s.disturbance_lumped()[5], s.drag()[0], s.drag()[3], s.failsafe());
    } else if (spec == &topics::kReference) {
      Reference x;
      if (!decode(m, &x)) return;
      rec->keep(*spec, m, x.hdr().sim_time());
      std::fprintf(csv.get("reference", "sim_time,x,y,z,vx,vy,vz,yaw\n"), "%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n", x.hdr().sim_time(),
                   x.position()[0], x.position()[1], x.position()[2], x.velocity()[0], x.velocity()[1], x.velocity()[2], x.yaw());
    } else if (spec == &topics::kAttitudeSetpoint) {
      AttitudeSetpoint x;
      if (!decode(m, &x) || !owners.owner_sample(x)) return;
      rec->keep(*spec, m, x.hdr().sim_time());
      std::fprintf(csv.get("attitude_setpoint", "sim_time,phi_d,theta_d,psi_d,u1,law,instance\n"), "%.4f,%.6g,%.6g,%.6g,%.6g,%s,%s\n",
                   x.hdr().sim_time(), x.attitude()[0], x.attitude()[1], x.attitude()[2], x.thrust_u1(), x.law().c_str(), x.instance().c_str());
    } else if (spec == &topics::kActuatorCmd) {
      ActuatorCmd x;
      if (!decode(m, &x) || !owners.owner_sample(x)) return;
      rec->keep(*spec, m, x.hdr().sim_time());
      std::fprintf(csv.get("actuator_cmd", "sim_time,u1,uphi,utheta,upsi,w1,w2,w3,w4,law,instance\n"),
                   "%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%s,%s\n", x.hdr().sim_time(), x.wrench_achieved()[0], x.wrench_achieved()[1],
                   x.wrench_achieved()[2], x.wrench_achieved()[3], x.rotor_speed()[0], x.rotor_speed()[1], x.rotor_speed()[2],
                   x.rotor_speed()[3], x.law().c_str(), x.instance().c_str());
    } else if (spec == &topics::kDisturbanceEstimate) {
      DisturbanceEstimate x;
      if (!decode(m, &x)) return;
      rec->keep(*spec, m, x.hdr().sim_time());
      std::fprintf(csv.get("disturbance_estimate", "sim_time,x,y,z,phi,theta,psi\n"), "%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
                   x.hdr().sim_time(), x.estimate()[0], x.estimate()[1], x.estimate()[2], x.estimate()[3], x.estimate()[4], x.estimate()[5]);
    } else if (spec == &topics::kMeasuredState && flight.estimated()) {
      MeasuredState x;
      if (!decode(m, &x)) return;
      rec->keep(*spec, m, x.hdr().sim_time());
      std::fprintf(csv.get("estimate", "sim_time,x,y,z,vx,vy,vz,phi,theta,psi\n"), "%.4f,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g\n",
                   x.hdr().sim_time(), x.position()[0], x.position()[1], x.position()[2], x.velocity()[0], x.velocity()[1],
                   x.velocity()[2], x.attitude()[0], x.attitude()[1], x.attitude()[2]);
    } else if (spec == &topics::kEstimatorStatus) {
      EstimatorStatus x;
      if (!decode(m, &x)) return;
      flight.feed(*spec, m.data, m.size);
      // The filter at its horizon with its 1-sigma (the report's 3-sigma band).
      const auto& c = x.covariance_diag();
      std::fprintf(csv.get("estimator_status", "sim_time,horizon_time,x,y,z,sx,sy,sz,phi,theta,psi,sphi,stheta,spsi,nis,fused,gated,too_old,rejected\n"),
                   "%.4f,%.4f,%.6g,%.6g,%.6g,%.4g,%.4g,%.4g,%.6g,%.6g,%.6g,%.4g,%.4g,%.4g,%.4g,%llu,%llu,%llu,%llu\n", x.hdr().sim_time(),
                   x.horizon_time(), x.position()[0], x.position()[1], x.position()[2], std::sqrt(c[0]), std::sqrt(c[1]), std::sqrt(c[2]),
                   x.attitude()[0], x.attitude()[1], x.attitude()[2], std::sqrt(c[6]), std::sqrt(c[7]), std::sqrt(c[8]), x.nis(),
                   static_cast<unsigned long long>(x.mocap_fused()), static_cast<unsigned long long>(x.mocap_gated()),
                   static_cast<unsigned long long>(x.mocap_too_old()), static_cast<unsigned long long>(x.rejected()));
    } else if (spec == &topics::kHealth) {
      Health h;
      if (!decode(m, &h)) return;
      flight.feed(*spec, m.data, m.size);
      if (h.instance() == "probe") return;  // no sim clock: summary.json `machine` has it
      FILE* f = csv.get("health", "sim_time,instance,rate_hz,period_error_p50_us,period_error_p99_us,period_error_max_us,"
                                  "deadline_missed,deadline_missed_software,deadline_missed_machine,overruns,overruns_machine,"
                                  "excess_ms_software,excess_ms_machine\n");
      std::fprintf(f, "%.3f,%s,%.2f,%.1f,%.1f,%.1f,%llu,%llu,%llu,%llu,%llu,%.3f,%.3f\n", h.hdr().sim_time(), h.instance().c_str(),
                   h.rate_hz(), h.period_error().p50_us(), h.period_error().p99_us(), h.period_error().max_us(),
                   static_cast<unsigned long long>(h.deadline_requested_missed()),
                   static_cast<unsigned long long>(h.deadline_missed_gap() - h.deadline_missed_gap_machine()),
                   static_cast<unsigned long long>(h.deadline_missed_gap_machine()),
                   static_cast<unsigned long long>(h.overruns()), static_cast<unsigned long long>(h.overruns_machine()),
                   h.excess_ms_software(), h.excess_ms_machine());
    }
  });
}

// The recorder's own counts when present (loss from seq gaps at record time).
void apply_recorder_counts(const McapReadResult& meta, std::map<std::string, TopicCounts>* counts) {
  auto it = meta.metadata.find("recorder_counts");
  if (it == meta.metadata.end()) return;
  for (auto& [topic, c] : *counts) {
    auto lost = it->second.find(topic + ".lost");
    if (lost != it->second.end()) c.lost = std::strtoull(lost->second.c_str(), nullptr, 10);
    auto missed = it->second.find(topic + ".missed_at_start");
    if (missed != it->second.end()) c.missed_at_start = std::strtoull(missed->second.c_str(), nullptr, 10);
  }
}

void write_events(const std::string& data_dir, const FlightCollector& flight) {
  FILE* f = std::fopen((data_dir + "/events.csv").c_str(), "w");
  if (!f) return;
  std::fputs("event\n", f);
  for (const auto& e : flight.events()) std::fprintf(f, "\"%s\"\n", e.c_str());
  std::fclose(f);
}

}  // namespace

struct VehicleReport {
  int rc = 0;
  MetricsSummary metrics;
  bool held = false;  // its trajectory held (an event of its hold)
};

VehicleReport report_one(const Options& o, Track* track = nullptr) {
  const std::string& mcap = o.mcap;
  McapReadResult meta;
  FlightCollector flight;
  flight.configure(recording_profile(mcap, &meta));
  Recording rec;
  const McapReadResult r = read_recording(mcap, o.data_dir, flight, &rec, track);
  if (!r.ok) die(r.error);
  rec.feed_in_order(flight);
  apply_recorder_counts(meta, &rec.counts);
  std::string mode = "distributed";
  if (auto it = meta.metadata.find("run"); it != meta.metadata.end() && it->second.count("mode")) mode = it->second.at("mode");
  summary::make_directories(o.out_dir);
  // The deployment section lives next to the recording (a netns run's folder), not in it.
  const std::string run_dir = std::filesystem::path(mcap).parent_path().string();
  summary::write_text_file(o.out_dir + "/summary.json",
                           summary::with_deployment(flight.summary_json(mode, rec.counts), run_dir.empty() ? "." : run_dir));
  write_events(o.data_dir, flight);
  const auto m = flight.metrics();
  const bool held = std::any_of(flight.events().begin(), flight.events().end(),
                                [](const std::string& e) { return e.rfind("trajectory: ", 0) == 0 && e.find(": holding at") != std::string::npos; });
  std::printf("quad-report: %s: %llu messages%s; verdict %s, position RMSE x %.2f y %.2f z %.2f mm\n", mcap.c_str(),
              static_cast<unsigned long long>(r.messages), r.truncated ? " (file truncated: the recorder did not finish; read up to the last complete chunk)" : "",
              m.verdict.c_str(), 1e3 * m.rmse_m[0], 1e3 * m.rmse_m[1], 1e3 * m.rmse_m[2]);
  if (m.verdict == "no_data")
    std::fprintf(stderr, "quad-report: %s: no data to judge: no true_state sample in the window %.1f-%.1f s "
                 "(summary.json verdict no_data)\n", mcap.c_str(), m.window_s[0], m.window_s[1]);
  if (r.messages == 0) {
    std::fprintf(stderr, "quad-report: %s: no readable messages (summary.json written, verdict no_data)\n", mcap.c_str());
    return {1, m, held};
  }
  if (o.plots) {
    const char* py = std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";  // Debian's, with matplotlib
    const std::string cmd = std::string(py) + " '" + std::string(QUAD_SOURCE_DIR) + "/tools/plot_report.py' '" + o.out_dir + "' '" + o.data_dir + "'";
    if (std::system(cmd.c_str()) != 0) die("plotting failed (python3-matplotlib installed? tools/setup.sh installs it)", 1);
  }
  return {0, m, held};
}

// The fleet: each vehicle's report, then the fleet's figures over 10 ms bins
// of the common clock in which every vehicle has a sample (the first
// vehicle's sim time names the bin; each plant's clock starts with its own flight).
int report_fleet(const Options& o) {
  Profile fp;
  try {
    fp = load_profile(o.fleet_dir + "/profile.yaml", {});
  } catch (const ConfigError& e) {
    die(std::string("fleet profile: ") + e.what());
  }
  if (fp.fleet.vehicles.empty()) die(o.fleet_dir + "/profile.yaml lists no fleet.vehicles");
  const size_t n = fp.fleet.vehicles.size();
  std::vector<VehicleReport> reports(n);
  std::vector<Track> tracks(n);
  int rc = 0;
  for (size_t i = 0; i < n; ++i) {
    const std::string name = fp.fleet.vehicles[i].name;
    Options vo = o;
    vo.fleet_dir.clear();
    vo.mcap = o.fleet_dir + "/vehicles/" + name + "/recording.mcap";
    if (!std::filesystem::exists(vo.mcap)) die("vehicle '" + name + "': '" + vo.mcap + "' not found");
    vo.out_dir = o.out_dir + "/vehicles/" + name;
    vo.data_dir = vo.out_dir + "/data";
    reports[i] = report_one(vo, &tracks[i]);
    rc = std::max(rc, reports[i].rc);
  }
  constexpr int64_t kBinNs = 10'000'000;
  int64_t first = INT64_MAX, last = INT64_MIN;
  for (const Track& t : tracks)
    if (!t.stamp_ns.empty()) { first = std::min(first, t.stamp_ns.front()); last = std::max(last, t.stamp_ns.back()); }
  fleet::FleetMetrics metrics(fp.fleet.vehicles, fp.fleet, fp.scenario.window_s[0], fp.scenario.window_s[1]);
  if (first < last) {
    const size_t bins = static_cast<size_t>((last - first) / kBinNs) + 1;
    std::vector<std::vector<Vector3>> at(bins, std::vector<Vector3>(n, Vector3::Constant(NAN)));
    std::vector<double> t0(bins, NAN);
    for (size_t i = 0; i < n; ++i)
      for (size_t k = 0; k < tracks[i].stamp_ns.size(); ++k) {
        const size_t b = static_cast<size_t>((tracks[i].stamp_ns[k] - first) / kBinNs);
        at[b][i] = tracks[i].position[k];  // the newest in the bin
        if (i == 0) t0[b] = tracks[i].sim_time[k];
      }
    for (size_t b = 0; b < bins; ++b)
      if (std::isfinite(t0[b])) metrics.add(t0[b], at[b]);  // skips a bin where a vehicle has none
  }
  fleet::FleetSummary s = metrics.summary();
  for (size_t i = 0; i < n; ++i)
    if (reports[i].held) s.held.push_back(fp.fleet.vehicles[i].name);
  std::vector<MetricsSummary> per_vehicle;
  std::vector<std::string> verdicts;
  for (const VehicleReport& r : reports) {
    per_vehicle.push_back(r.metrics);
    verdicts.push_back(r.metrics.verdict);
  }
  const std::string verdict = fleet::verdict(s, fp.fleet.vehicles, verdicts);
  summary::make_directories(o.out_dir);
  summary::write_text_file(o.out_dir + "/summary.json", summary::fleet_summary_json(fp, "distributed", verdict, s, per_vehicle));
  if (s.samples == 0) {
    std::printf("quad-report: fleet of %zu: no instant with every vehicle's true state; verdict %s\n", n, verdict.c_str());
    return rc;
  }
  std::printf("quad-report: fleet of %zu: min separation %.3f m (%s-%s), formation error RMS %.4f m max %.4f m, "
              "%zu separation events over %ld samples, %zu vehicles held; verdict %s\n", n, s.min_separation_m, s.closest_first.c_str(),
              s.closest_second.c_str(), s.formation_error_m, s.formation_error_max_m, s.events.size(), s.samples, s.held.size(),
              verdict.c_str());
  return rc;
}

int main(int argc, char** argv) {
  const Options o = parse_args(argc, argv);
  if (!o.fleet_dir.empty()) return report_fleet(o);
  return report_one(o).rc;
}
