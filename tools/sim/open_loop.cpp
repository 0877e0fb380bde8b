#include "open_loop.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <stdexcept>

#include "attitude/attitude_stage.hpp"
#include "cdr/cdr.hpp"
#include "common/config.hpp"
#include "common/topic_table.hpp"
#include "idl_text.hpp"
#include "mcap/mcap_reader.hpp"
#include "mcap/mcap_writer.hpp"
#include "msgs/convert.hpp"
#include "position/position_stage.hpp"

namespace quad::sim {

namespace {

constexpr double kReorderS = 0.5;  // sim time a recording's batches may lag each other [s]

// A tick's recorded samples: quadsim writes them with the tick's sim time,
// inputs and outputs mixed; a tick is judged once all its samples are in.
struct Tick {
  double t = NAN;
  bool meas = false, est = false, ref = false, sp = false, cmd = false;
  MeasuredState measured;
  DisturbanceEstimate estimate;
  Reference reference;
  AttitudeSetpoint setpoint;
  ActuatorCmd command;
};

// What each of a node's readers holds: the newest sample of its topic.
struct Held {
  AttitudeSetpoint sp;
  DisturbanceEstimate est;
  Reference ref;
  bool has_sp = false, has_est = false, has_ref = false;
  void take(const Tick& k) {
    if (k.sp) { sp = k.setpoint; has_sp = true; }
    if (k.est) { est = k.estimate; has_est = true; }
    if (k.ref) { ref = k.reference; has_ref = true; }
  }
};

std::vector<std::string> indexed(const char* name, int n) {
  std::vector<std::string> out;
  for (int i = 0; i < n; ++i) out.push_back(std::string(name) + "[" + std::to_string(i) + "]");
  return out;
}
std::vector<std::string> concat(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}
template <int N, typename V> void append(std::vector<double>* out, const V& v) {
  for (int i = 0; i < N; ++i) out->push_back(v[i]);
}

// The compared fields of each output, in the Comparer's order.
std::vector<double> fields_of(const ActuatorCmd& c) {
  std::vector<double> v;
  append<4>(&v, c.rotor_speed());
  append<4>(&v, c.wrench_desired());
  append<4>(&v, c.wrench_achieved());
  return v;
}
std::vector<double> fields_of(const AttitudeSetpoint& s) {
  std::vector<double> v;
  append<3>(&v, s.attitude());
  append<3>(&v, s.rate());
  append<3>(&v, s.acceleration());
  v.push_back(s.thrust_u1());
  append<3>(&v, s.virtual_accel());
  return v;
}

}  // namespace

// The recorded and the re-run outputs as an MCAP recording.
struct OutputComparer::Recording {
  mcap::McapWriter writer;
  uint16_t recorded = 0, replayed = 0;
  uint32_t seq = 0;
  std::vector<uint8_t> payload = std::vector<uint8_t>(4096);
  // The re-run's sample carries its tick's sim time (an in-process step stamps none).
  template <typename T> void put_pair(const T& recorded_msg, T replayed_msg, double t) {
    put(recorded, recorded_msg, t);
    replayed_msg.hdr().sim_time(t);
    put(replayed, replayed_msg, t);
  }
  template <typename T> void put(uint16_t channel, const T& msg, double t) {
    const size_t n = cdr::encode_cdr(msg, payload.data(), payload.size());
    const auto ns = static_cast<uint64_t>(std::max(0.0, t) * 1e9 + 0.5) + 1;
    if (n == 0 || !writer.write_message(channel, ++seq, ns, ns, payload.data(), n))
      throw std::runtime_error("--record: " + (n == 0 ? std::string("cannot serialize a sample") : writer.error()));
  }
};

OutputComparer::~OutputComparer() = default;

OutputComparer::OutputComparer(const std::string& component, const std::string& csv_path, const std::string& record_path) {
  if (!record_path.empty()) {
    recording_ = std::make_unique<Recording>();
    std::string error;
    if (!recording_->writer.open(record_path, "zstd", 1 << 20, &error)) throw std::invalid_argument("--record: " + error);
    const TopicSpec& out = component == "attitude" ? topics::kActuatorCmd : topics::kAttitudeSetpoint;
    const uint16_t schema = recording_->writer.add_schema(out.type_name, "omgidl", kIdlText);
    recording_->recorded = recording_->writer.add_channel(schema, out.name, "cdr");
    recording_->replayed = recording_->writer.add_channel(schema, std::string("replay/") + out.name, "cdr");
  }
  const std::vector<std::string> names =
      component == "attitude"
          ? concat(concat(indexed("rotor_speed", 4), indexed("wrench_desired", 4)), indexed("wrench_achieved", 4))
          : concat(concat(concat(indexed("attitude", 3), indexed("rate", 3)), indexed("acceleration", 3)),
                   concat({"thrust_u1"}, indexed("virtual_accel", 3)));
  for (const auto& n : names) fields_.push_back({n, 0.0, 0.0, 0});
  sum_sq_.assign(fields_.size(), 0.0);
  if (!csv_path.empty()) {
    csv_.open(csv_path);
    if (!csv_) throw std::invalid_argument("cannot write '" + csv_path + "'");
    csv_ << "t";
    for (auto& f : fields_) csv_ << "," << f.name << "_recorded," << f.name << "_replayed";
    csv_ << "\n";
    csv_.precision(17);
  }
}

void OutputComparer::add(double t, const ActuatorCmd& recorded, const ActuatorCmd& replayed) {
  add(t, fields_of(recorded), fields_of(replayed));
  if (recording_) recording_->put_pair(recorded, replayed, t);
}
void OutputComparer::add(double t, const AttitudeSetpoint& recorded, const AttitudeSetpoint& replayed) {
  add(t, fields_of(recorded), fields_of(replayed));
  if (recording_) recording_->put_pair(recorded, replayed, t);
}

void OutputComparer::add(double t, const std::vector<double>& recorded, const std::vector<double>& replayed) {
  bool same = true;
  if (csv_.is_open()) csv_ << t;
  for (size_t i = 0; i < fields_.size(); ++i) {
    const double d = replayed[i] - recorded[i];
    if (std::memcmp(&recorded[i], &replayed[i], sizeof(double)) != 0) { ++fields_[i].differing; same = false; }
    fields_[i].max_abs_diff = std::max(fields_[i].max_abs_diff, std::isfinite(d) ? std::abs(d) : INFINITY);
    sum_sq_[i] += d * d;
    if (csv_.is_open()) csv_ << "," << recorded[i] << "," << replayed[i];
  }
  if (csv_.is_open()) csv_ << "\n";
  ++ticks_;
  if (same) ++identical_;
}

void OutputComparer::finish(OpenLoopResult* r) {
  if (recording_ && !recording_->writer.close()) throw std::runtime_error("--record: " + recording_->writer.error());
  recording_.reset();
  if (csv_.is_open()) csv_.close();
  r->fields = fields_;
  for (size_t i = 0; i < fields_.size(); ++i) r->fields[i].rmse = ticks_ ? std::sqrt(sum_sq_[i] / ticks_) : 0.0;
  r->ticks = ticks_;
  r->identical = identical_;
}

namespace {

// The component's stage on the recorded inputs, with its node's input rule.
class Rerun {
 public:
  Rerun(const std::string& component, const Profile& p, const std::string& csv, const std::string& record)
      : attitude_(component == "attitude"), cmp_(component, csv, record) {
    if (attitude_) attitude_stage_.configure(p); else position_stage_.configure(p);
  }
  void tick(const Tick& k, const Held& held) {
    if (attitude_) attitude(k, held); else position(k, held);
  }
  OutputComparer& comparer() { return cmp_; }

 private:
  // attitude_node.cpp: per measurement, the newest setpoint (fresh when it
  // came since the last step) and estimate.
  void attitude(const Tick& k, const Held& held) {
    if (!(k.meas && k.cmd && held.has_sp && held.has_est)) return;
    const bool sp_fresh = held.sp.hdr().sim_time() != sp_seen_;
    sp_seen_ = held.sp.hdr().sim_time();
    ActuatorCmd out;
    msgs::to_msg(attitude_stage_.step(k.t, msgs::rigid_state_of(k.measured), msgs::setpoint_of(held.sp), sp_fresh,
                                      msgs::estimate_of(held.est).tail<3>()), &out);
    cmp_.add(k.t, k.command, out);
  }
  // position_node.cpp: the newest reference, a step per setpoint tick on the
  // newest measurement and estimate.
  void position(const Tick& k, const Held& held) {
    if (!(k.meas && k.sp && held.has_ref && held.has_est)) return;
    position_stage_.offer_reference(k.t, msgs::reference_of(held.ref));
    AttitudeSetpoint out;
    msgs::to_msg(position_stage_.step(k.t, msgs::rigid_state_of(k.measured), msgs::estimate_of(held.est).head<3>()), &out);
    cmp_.add(k.t, k.setpoint, out);
  }

  bool attitude_;
  attitude::AttitudeStage attitude_stage_;
  position::PositionStage position_stage_;
  OutputComparer cmp_;
  double sp_seen_ = -1.0;
};

template <typename T> void decode(const mcap::McapMessage& m, T* out, const char* topic) {
  if (!cdr::decode_cdr(m.data, m.size, out)) throw std::invalid_argument(std::string("undecodable sample on ") + topic);
}

}  // namespace

OpenLoopResult run_open_loop(const std::string& mcap_path, const std::string& component,
                             const std::vector<std::string>& sets, const std::string& csv_path,
                             const std::string& record_path) {
  if (component != "attitude" && component != "position")
    throw std::invalid_argument("--component '" + component + "': attitude or position");
  // The flight's own profile (its run metadata), then the overrides.
  std::map<uint16_t, mcap::McapChannel> channels;
  const mcap::McapReadResult meta = mcap::read_mcap(mcap_path, &channels, [](const mcap::McapChannel&, const mcap::McapMessage&) {});
  if (!meta.ok) throw std::invalid_argument(meta.error);
  auto run_md = meta.metadata.find("run");
  if (run_md == meta.metadata.end() || !run_md->second.count("profile"))
    throw std::invalid_argument("'" + mcap_path + "' carries no run profile (record it with quad-recorder or quadsim --out)");
  Profile p;
  try {
    p = load_profile_text(run_md->second.at("profile"), mcap_path + " (run profile)");
    for (const std::string& s : sets) apply_override(p, s);
    validate(p);
  } catch (const std::exception& e) {
    throw std::invalid_argument(e.what());
  }
  Rerun rerun(component, p, csv_path, record_path);
  Held held;
  auto judge = [&](const Tick& k) {
    held.take(k);
    rerun.tick(k, held);
  };
  TickWindow<Tick> window(kReorderS);
  channels.clear();
  const mcap::McapReadResult r = mcap::read_mcap(mcap_path, &channels, [&](const mcap::McapChannel& ch, const mcap::McapMessage& m) {
    cdr::RawHeader h;
    if (!cdr::parse_header(m.data, m.size, &h) || !std::isfinite(h.sim_time)) return;
    Tick& tick = window.at(h.sim_time, judge);
    tick.t = h.sim_time;
    const std::string& name = ch.topic;
    if (name == topics::kMeasuredState.name) { decode(m, &tick.measured, topics::kMeasuredState.name); tick.meas = true; }
    else if (name == topics::kDisturbanceEstimate.name) { decode(m, &tick.estimate, topics::kDisturbanceEstimate.name); tick.est = true; }
    else if (name == topics::kReference.name) { decode(m, &tick.reference, topics::kReference.name); tick.ref = true; }
    else if (name == topics::kAttitudeSetpoint.name) { decode(m, &tick.setpoint, topics::kAttitudeSetpoint.name); tick.sp = true; }
    else if (name == topics::kActuatorCmd.name) { decode(m, &tick.command, topics::kActuatorCmd.name); tick.cmd = true; }
  });
  if (!r.ok) throw std::invalid_argument(r.error);
  window.flush(judge);
  OpenLoopResult out;
  out.component = component;
  out.truncated = r.truncated;
  rerun.comparer().finish(&out);
  if (out.ticks == 0)
    throw std::invalid_argument("'" + mcap_path + "' has no tick with the " + component + " controller's inputs and output");
  return out;
}

}  // namespace quad::sim
