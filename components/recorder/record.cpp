#include "record.hpp"

#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>

#include "cdr/cdr.hpp"
#include "common/config.hpp"
#include "dds/raw_reader.hpp"
#include "flight_collector.hpp"
#include "mcap/mcap_writer.hpp"
#include "recording.hpp"
#include "summary/summary_io.hpp"

namespace quad::recorder {

using namespace quad::dds;

std::vector<char*> take_record_args(int argc, char** argv, const char* out_option, RecordOptions* o) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == out_option && i + 1 < argc) { o->out_dir = argv[++i]; continue; }
    if (a == "--topics" && i + 1 < argc) { o->topic_list = argv[++i]; continue; }
    if (a == "--no-mcap") { o->mcap = false; continue; }
    rest.push_back(argv[i]);
  }
  return rest;
}

std::string check_topics(const RecordOptions& o) {
  try {
    choose_topics(o.topic_list);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

std::vector<char*> take_beside_args(int argc, char** argv, BesideOptions* o) {
  std::vector<char*> rest;
  for (int i = 0; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--record" && i + 1 < argc) o->enabled = true;
    if (a == "--record-set" && i + 1 < argc) { o->overrides.push_back(argv[++i]); continue; }
    rest.push_back(argv[i]);
  }
  return take_record_args(static_cast<int>(rest.size()), rest.data(), "--record", &o->record);
}

std::string check_beside(const BesideOptions& o, const Profile& vehicle_profile) {
  if (!o.enabled && (!o.overrides.empty() || !o.record.topic_list.empty() || !o.record.mcap))
    return "--record-set, --topics and --no-mcap need --record DIR";
  if (std::string bad = check_topics(o.record); !bad.empty()) return bad;
  // One priority per secure process (dds::thread_priorities): the recorder's
  // sit below the vehicle's, and OpenSSL's process-wide lock spun a vehicle
  // thread on a recorder thread that held it (docs/security.md).
  if (o.enabled && vehicle_profile.runtime.security_enabled)
    return "--record under DDS-Security: a secure process runs every thread at one priority and the "
           "recorder's are below the vehicle's; run quad-recorder as a process of its own (docs/security.md)";
  Profile p = vehicle_profile;
  try {
    for (const std::string& kv : o.overrides) apply_override(p, kv);
  } catch (const std::exception& e) {
    return std::string("--record-set: ") + e.what();
  }
  return "";
}

std::thread record_beside(const NodeOptions& vehicle, const BesideOptions& o, std::shared_ptr<Runtime> runtime, int* exit_code) {
  NodeOptions own = vehicle;
  own.profile.runtime.instance = "recorder";
  for (const std::string& kv : o.overrides) apply_override(own.profile, kv);
  RecordOptions ro = o.record;
  ro.beside_writers = true;
  auto ready = std::make_shared<std::atomic<bool>>(false);
  std::thread t = vehicle_component_thread("recorder", [own, ro, runtime, ready] {
    // Its raw participant's threads inherit this thread's priority.
    if (own.profile.runtime.realtime) {
      const std::string w = set_thread_priority(thread_priorities(own.profile.runtime).dds);
      if (!w.empty()) spdlog::warn("{}", w);
    }
    Node node("recorder", own, runtime);
    return record(node, ro, [&] { ready->store(true); });
  }, exit_code, [ready] { ready->store(true); });
  while (!ready->load() && !g_stop.load()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  return t;
}

int record(Node& node, const RecordOptions& o, const std::function<void()>& on_ready) {
  const Profile& p = node.profile();
  const std::vector<const TopicSpec*> chosen = choose_topics(o.topic_list);
  const bool mcap = o.mcap;
  const std::string& out_dir = o.out_dir;
  // One raw subscription per topic, on a participant of its own (the raw
  // types carry the IDL type names, which the typed participant has
  // registered for the health writer), with the recorder's identity.
  const RuntimeConfig raw_config{p.runtime.qos_file, p.runtime.participant_profile, p.runtime.domain_id, "recorder_raw",
                                 node.security_config(), p.vehicle.name};
  auto raw_rt = std::make_unique<Runtime>(raw_config);
  ReceiveBatching batching(o.beside_writers ? 0 : static_cast<int64_t>(p.runtime.recorder_batch_ms * 1e6));
  const std::vector<const TopicSpec*> topics_all = flight_topics(p.estimator.kind == "ekf");
  std::vector<std::unique_ptr<RawReader>> raw_readers;
  std::vector<TopicCount> counts(topics_all.size());
  std::vector<int> channels;  // per topic: its MCAP channel, -1 when not recorded
  mcap::McapWriter writer;
  bool writer_failed = !mcap;
  std::string error;
  if (mcap && !open_recording(&writer, out_dir, p, topics_all, chosen, &channels, &error)) {
    spdlog::error("recording: {}", error);
    return 2;
  }
  for (const TopicSpec* t : topics_all)  // the 1 kHz topics pace the batches (never a local writer's thread)
    raw_readers.push_back(std::make_unique<RawReader>(*raw_rt, raw_rt->topic_name(t->name), t->type_name, max_serialized_size(*t),
                                                      raw_rt->reader_qos(t->reader_profile), ring_capacity(max_serialized_size(*t)),
                                                      t->deadline_ns == topics::kStreamDeadlineNs ? &batching : nullptr));
  if (mcap) spdlog::info("recording {} topics to {}/recording.mcap", chosen.size(), out_dir);
  if (on_ready) on_ready();
  FlightCollector flight;
  flight.configure(p);
  uint64_t undecodable = 0, after_stop = 0;
  int64_t until_ns = INT64_MAX;  // receive time (wall clock) of the last sample that is the flight's
  auto drain_raw = [&] {
    for (size_t i = 0; i < raw_readers.size(); ++i) {
      raw_readers[i]->drain([&](const RawReader::Entry& e) {
        if (e.receive_ns > until_ns) { ++after_stop; return; }
        cdr::RawHeader h;
        if (cdr::parse_header(e.sample.bytes.data(), e.sample.size, &h)) counts[i].count(e.writer, h.seq);
        else ++counts[i].received;
        if (!flight.feed(*topics_all[i], e.sample.bytes.data(), e.sample.size)) ++undecodable;
        if (channels.empty() || channels[i] < 0 || writer_failed) return;
        if (!writer.write_message(static_cast<uint16_t>(channels[i]), static_cast<uint32_t>(h.seq), e.receive_ns,
                                  e.source_ns, e.sample.bytes.data(), e.sample.size)) {
          writer_failed = true;
          spdlog::error("recording stopped: {} (metrics and summary continue)", writer.error());
        }
      });
    }
  };
  PeriodicLoop& loop = node.make_loop(200.0);
  // runtime.recorder_release_us after the plant's release (params.hpp: why it matters); -1: its start's phase.
  if (p.runtime.recorder_release_us >= 0) loop.set_release_offset(after_plant_release_ns(p, p.runtime.recorder_release_us));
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
  // Beside its writers the recorder stops with them: what they send as they
  // go (their inputs' gaps, their last health) is the shutdown's, not the flight's.
  if (o.beside_writers) until_ns = wall_ns();
  node.finish();
  drain_raw();
  if (after_stop) spdlog::info("{} samples after the stop request left out", after_stop);
  if (batching.sleeps() > 0)
    spdlog::info("received in batches: {} pauses of {:.1f} ms (runtime.recorder_batch_ms)", batching.sleeps(), p.runtime.recorder_batch_ms);
  std::map<std::string, TopicCounts> topic_counts;
  for (size_t i = 0; i < topics_all.size(); ++i) {
    counts[i].dropped_by_recorder = raw_readers[i]->dropped();
    topic_counts[topics_all[i]->name] = {counts[i].received, counts[i].lost, counts[i].missed_at_start};
  }
  if (mcap && !close_recording(&writer, p, topics_all, counts, channels))
    spdlog::error("recording.mcap: {}", writer.error());
  else if (mcap)
    spdlog::info("wrote {}/recording.mcap: {} messages, {:.1f} MB", out_dir, writer.message_count(), writer.bytes_written() / 1e6);
  if (undecodable) spdlog::warn("{} samples could not be decoded for the live metrics", undecodable);
  raw_readers.clear();
  summary::make_directories(out_dir);
  // With the netns deployment's hosts, placement, transport and link (deploy/up.sh --netns).
  const std::string summary = summary::with_deployment(flight.summary_json("distributed", topic_counts), out_dir);
  summary::write_text_file(out_dir + "/summary.json", summary);
  spdlog::info("wrote {}/summary.json (verdict {})", out_dir, flight.metrics().verdict);
  return 0;
}

}  // namespace quad::recorder
