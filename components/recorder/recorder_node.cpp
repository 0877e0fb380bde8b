// quad-recorder: subscribes to every topic, counts received/lost samples per
// topic (seq gaps), computes the flight's metrics live (printing a status
// line: sim time, tracking error, deadline misses, failsafe) and writes the
// run's summary.json (docs/recording.md#summaryjson) at exit.
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>

#include "dds/node.hpp"
#include "dds/raw_reader.hpp"
#include "flight_collector.hpp"
#include "idl_text.hpp"
#include "mcap/mcap_writer.hpp"
#include "cdr/cdr.hpp"
#include "summary/summary_io.hpp"

using namespace quad;
using namespace quad::dds;
using quad::cdr::decode_cdr;

// What the recorder stores: every topic of docs/architecture.md#topics-and-qos plus the
// controllers' SHARED diagnostic copies. The order is the drain order within
// a recorder tick: first what the live metrics align against (reference,
// setpoint, command, true state, estimate, health), then the rest.
struct RecordedTopic {
  const TopicSpec* spec;
  std::string type_name;
  uint32_t max_size;
};

template <typename PubSub> RecordedTopic recorded(const TopicSpec& spec) {
  PubSub t;
  return {&spec, t.getName(), t.m_typeSize};
}

// with_estimator: estimator.kind ekf adds the motion capture and the estimator's status.
std::vector<RecordedTopic> all_topics(bool with_estimator) {
  std::vector<RecordedTopic> all{recorded<ReferencePubSubType>(topics::kReference),
          recorded<AttitudeSetpointPubSubType>(topics::kAttitudeSetpoint),
          recorded<ActuatorCmdPubSubType>(topics::kActuatorCmd),
          recorded<TrueStatePubSubType>(topics::kTrueState),
          recorded<DisturbanceEstimatePubSubType>(topics::kDisturbanceEstimate),
          recorded<HealthPubSubType>(topics::kHealth),
          recorded<ImuPubSubType>(topics::kImu),
          recorded<MeasuredStatePubSubType>(topics::kMeasuredState),
          recorded<AttitudeSetpointPubSubType>(topics::kAttitudeSetpointDiag),
          recorded<ActuatorCmdPubSubType>(topics::kActuatorCmdDiag),
          recorded<ControlSelectPubSubType>(topics::kControlSelect),
          recorded<ControlStatusPubSubType>(topics::kControlStatus)};
  if (with_estimator) {
    all.push_back(recorded<MocapPosePubSubType>(topics::kMocap));
    all.push_back(recorded<EstimatorStatusPubSubType>(topics::kEstimatorStatus));
  }
  return all;
}

// Per topic: samples received and lost (seq gaps, per writer), and those a
// writer sent before the recorder matched it (its first seq - 1).
struct TopicCount {
  uint64_t received = 0, lost = 0, missed_at_start = 0;
  std::map<uint64_t, uint64_t> last_seq;  // writer -> seq
  uint16_t channel = 0;

  // One sample of `writer` with sequence number `seq`.
  void count(uint64_t writer, uint64_t seq) {
    ++received;
    auto [it, first] = last_seq.emplace(writer, seq);
    if (first) {
      missed_at_start += seq > 1 ? seq - 1 : 0;
    } else {
      if (seq > it->second + 1) lost += seq - it->second - 1;
      it->second = seq;
    }
  }
};

// --topics A,B: the chosen subset of all_topics(); exits 2 on an unknown name.
std::vector<RecordedTopic> choose_topics(const std::string& topic_list, bool with_estimator) {
  std::vector<RecordedTopic> all = all_topics(with_estimator);
  if (topic_list.empty()) return all;
  std::vector<RecordedTopic> chosen;
  std::stringstream ss(topic_list);
  std::string name;
  while (std::getline(ss, name, ',')) {
    auto it = std::find_if(all.begin(), all.end(), [&](const RecordedTopic& t) { return name == t.spec->name; });
    if (it == all.end()) {
      std::fprintf(stderr, "quad-recorder: --topics: unknown topic '%s'\n", name.c_str());
      std::exit(2);
    }
    chosen.push_back(*it);
  }
  return chosen;
}

// Decodes the topics the flight collector aligns into it (the live metrics);
// false on a sample that does not decode.
bool feed_live(recorder::FlightCollector& flight, const TopicSpec* spec, const uint8_t* bytes, uint32_t size) {
  bool ok = true;
  if (spec == &topics::kReference) { Reference x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  else if (spec == &topics::kAttitudeSetpoint) { AttitudeSetpoint x; if ((ok = decode_cdr(bytes, size, &x)) && flight.owner_sample(x)) flight.on(x); }
  else if (spec == &topics::kActuatorCmd) { ActuatorCmd x; if ((ok = decode_cdr(bytes, size, &x)) && flight.owner_sample(x)) flight.on(x); }
  else if (spec == &topics::kTrueState) { TrueState x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  else if (spec == &topics::kDisturbanceEstimate) { DisturbanceEstimate x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  else if (spec == &topics::kHealth) { Health x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  else if (spec == &topics::kMeasuredState && flight.estimated()) { MeasuredState x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  else if (spec == &topics::kEstimatorStatus) { EstimatorStatus x; if ((ok = decode_cdr(bytes, size, &x))) flight.on(x); }
  return ok;
}

// DIR/recording.mcap opened for writing; false (logged) when it cannot be.
bool open_writer(mcap::McapWriter* writer, const std::string& out_dir) {
  std::string error;
  try {
    summary::make_directories(out_dir);
  } catch (const std::exception& e) {
    spdlog::error("recording: {}", e.what());
    return false;
  }
  if (!writer->open(out_dir + "/recording.mcap", "zstd", 1 << 20, &error)) {
    spdlog::error("recording: {}", error);
    return false;
  }
  return true;
}

// A topic's channel (its omgidl schema added once per type).
uint16_t add_channel(mcap::McapWriter* writer, std::map<std::string, uint16_t>* schema_ids, const RecordedTopic& t) {
  if (!schema_ids->count(t.type_name)) (*schema_ids)[t.type_name] = writer->add_schema(t.type_name, "omgidl", kIdlText);
  return writer->add_channel(schema_ids->at(t.type_name), t.spec->name, "cdr", {{"qos_profile", t.spec->reader_profile}});
}

// The recording's metadata (counts per topic, the run's profile) and its close.
void close_recording(mcap::McapWriter& writer, const Profile& p, const std::vector<RecordedTopic>& topics_all,
                     const std::vector<TopicCount>& counts, const std::vector<bool>& recorded_here,
                     const std::vector<std::unique_ptr<RawReader>>& raw_readers, const std::string& out_dir) {
  std::map<std::string, std::string> md;
  for (size_t i = 0; i < topics_all.size(); ++i) {
    if (!recorded_here[i]) continue;
    const std::string name = topics_all[i].spec->name;
    md[name + ".received"] = std::to_string(counts[i].received);
    md[name + ".lost"] = std::to_string(counts[i].lost);
    md[name + ".missed_at_start"] = std::to_string(counts[i].missed_at_start);
    md[name + ".dropped_by_recorder"] = std::to_string(raw_readers[i]->dropped());
  }
  writer.add_metadata("recorder_counts", md);
  writer.add_metadata("run", {{"scenario", p.scenario.name}, {"controller", p.controller.attitude},
                              {"form", p.controller.form}, {"mode", "distributed"},
                              {"profile", profile_to_yaml(p)}});
  if (!writer.close()) spdlog::error("recording.mcap: {}", writer.error());
  else spdlog::info("wrote {}/recording.mcap: {} messages, {:.1f} MB", out_dir, writer.message_count(), writer.bytes_written() / 1e6);
}

int main(int argc, char** argv) {
  std::string out_dir = ".", topic_list;
  bool mcap = true;
  // The recorder's own options; stripped before the common parser.
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) { out_dir = argv[++i]; continue; }
    if (a == "--topics" && i + 1 < argc) { topic_list = argv[++i]; continue; }
    if (a == "--no-mcap") { mcap = false; continue; }
    args.push_back(argv[i]);
  }
  const NodeOptions opts = parse_node_args(static_cast<int>(args.size()), args.data(), "quad-recorder",
      "  --out DIR        run folder: DIR/recording.mcap and DIR/summary.json (default: .)\n"
      "  --topics A,B     record only these topics (default: all of them)\n"
      "  --no-mcap        metrics and summary only\n"
      "Records every topic's CDR payload as received into MCAP (omgidl schemas, zstd chunks,\n"
      "index, summary), prints a live status line, writes DIR/summary.json at exit.");
  choose_topics(topic_list, true);  // an unknown name exits 2 before anything starts
  return run_guarded([&]() -> int {
    Node node("recorder", opts);
    const std::vector<RecordedTopic> wanted = choose_topics(topic_list, node.profile().estimator.kind == "ekf");
    const Profile& p = node.profile();
    // One raw subscription per topic (on a participant of its own: the raw
    // types carry the IDL type names, which this process's typed participant
    // has registered for its health writer). The live metrics decode the same
    // bytes the file gets, so every sample reaches this process once.
    RuntimeConfig raw_config;
    raw_config.qos_file = p.runtime.qos_file;
    raw_config.participant_profile = p.runtime.participant_profile;
    raw_config.domain_id = p.runtime.domain_id;
    raw_config.participant_name = "recorder_raw";
    raw_config.security = node.security_config();  // the recorder's identity for both participants
    auto raw_rt = std::make_unique<Runtime>(raw_config);
    ReceiveBatching batching(static_cast<int64_t>(p.runtime.recorder_batch_ms * 1e6));
    const std::vector<RecordedTopic> topics_all = all_topics(p.estimator.kind == "ekf");
    std::vector<std::unique_ptr<RawReader>> raw_readers;
    std::vector<TopicCount> counts(topics_all.size());
    std::vector<bool> recorded_here(topics_all.size(), false);
    mcap::McapWriter writer;
    bool writer_failed = false;
    if (mcap && !open_writer(&writer, out_dir)) return 2;
    std::map<std::string, uint16_t> schema_ids;
    for (size_t i = 0; i < topics_all.size(); ++i) {
      const auto& t = topics_all[i];
      recorded_here[i] = mcap && std::any_of(wanted.begin(), wanted.end(), [&](const RecordedTopic& w) { return w.spec == t.spec; });
      if (recorded_here[i]) counts[i].channel = add_channel(&writer, &schema_ids, t);
      raw_readers.push_back(std::make_unique<RawReader>(*raw_rt, t.spec->name, t.type_name,
                                                        t.max_size, raw_rt->reader_qos(t.spec->reader_profile), 8192,
                                                        // the 1 kHz topics pace the batches (never a local writer's thread)
                                                        t.spec->deadline_ns == topics::kStreamDeadlineNs ? &batching : nullptr));
    }
    if (mcap) spdlog::info("recording {} topics to {}/recording.mcap", wanted.size(), out_dir);

    recorder::FlightCollector flight;
    flight.configure(p);
    uint64_t undecodable = 0;
    auto drain_raw = [&] {
      for (size_t i = 0; i < raw_readers.size(); ++i) {
        raw_readers[i]->drain([&](const RawReader::Entry& e) {
          TopicCount& c = counts[i];
          cdr::RawHeader h;
          if (cdr::parse_header(e.sample.bytes.data(), e.sample.size, &h)) c.count(e.writer, h.seq);
          else ++c.received;
          if (!feed_live(flight, topics_all[i].spec, e.sample.bytes.data(), e.sample.size)) ++undecodable;
          if (recorded_here[i] && !writer_failed &&
              !writer.write_message(c.channel, static_cast<uint32_t>(h.seq), e.receive_ns, e.source_ns, e.sample.bytes.data(),
                                    e.sample.size)) {
            writer_failed = true;
            spdlog::error("recording stopped: {} (metrics and summary continue)", writer.error());
          }
        });
      }
    };

    PeriodicLoop loop(200.0);
    // runtime.recorder_release_us after the plant's release (params.hpp: why it matters); -1: its start's phase.
    if (p.runtime.recorder_release_us >= 0)
      loop.set_release_offset(after_plant_release_ns(p, p.runtime.recorder_release_us));
    node.set_loop(&loop);
    node.set_status_line([&] {
      const auto m = flight.metrics();
      char b[200];
      std::snprintf(b, sizeof b, "sim %6.2f s | pos error %7.2f mm | rmse x %.1f y %.1f z %.1f mm | deadline misses %llu | failsafe %d",
                    flight.sim_time(), 1e3 * flight.position_error(), 1e3 * m.rmse_m[0], 1e3 * m.rmse_m[1], 1e3 * m.rmse_m[2],
                    flight.deadline_misses(), flight.failsafe_mode());
      return std::string(b);
    });
    node.start();
    spdlog::info("recording; summary goes to {}/summary.json", out_dir);
    loop.run(g_stop, [&](int64_t) {
      drain_raw();
      node.set_sim_time(flight.sim_time());
    });
    node.finish();
    drain_raw();
    if (batching.sleeps() > 0)
      spdlog::info("received in batches: {} pauses of {:.1f} ms (runtime.recorder_batch_ms)", batching.sleeps(),
                   p.runtime.recorder_batch_ms);
    if (mcap) close_recording(writer, p, topics_all, counts, recorded_here, raw_readers, out_dir);

    // ---- summary.json -------------------------------------------------------------
    std::map<std::string, recorder::TopicCounts> topic_counts;
    for (size_t i = 0; i < topics_all.size(); ++i) topic_counts[topics_all[i].spec->name] = {counts[i].received, counts[i].lost, counts[i].missed_at_start};
    if (undecodable) spdlog::warn("{} samples could not be decoded for the live metrics", undecodable);
    raw_readers.clear();
    summary::make_directories(out_dir);
    // With the netns deployment's hosts, placement, transport and link (deploy/up.sh --netns).
    const std::string summary = summary::with_deployment(flight.summary_json("distributed", topic_counts), out_dir);
    summary::write_text_file(out_dir + "/summary.json", summary);
    spdlog::info("wrote {}/summary.json (verdict {})", out_dir, flight.metrics().verdict);
    return 0;
  });
}
