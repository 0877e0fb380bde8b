// quad-recorder: subscribes to every topic as raw CDR, records the chosen
// ones into MCAP (omgidl schemas, zstd chunks), counts received and lost
// samples per topic (recording.hpp), computes the flight's metrics live from
// the same bytes (flight_collector.hpp; a status line: sim time, tracking
// error, deadline misses, failsafe) and writes the run's summary.json
// (docs/recording.md#summaryjson) at exit.
#include <spdlog/spdlog.h>

#include <cstdio>
#include <map>

#include "cdr/cdr.hpp"
#include "dds/node.hpp"
#include "dds/raw_reader.hpp"
#include "flight_collector.hpp"
#include "mcap/mcap_writer.hpp"
#include "recording.hpp"
#include "summary/summary_io.hpp"

using namespace quad;
using namespace quad::dds;

int main(int argc, char** argv) {
  std::string out_dir = ".", topic_list;
  bool mcap = true;
  std::vector<char*> args;  // the recorder's own options, stripped before the common parser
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
  std::vector<const TopicSpec*> chosen;
  try {
    chosen = recorder::choose_topics(topic_list);  // an unknown name exits 2 before anything starts
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "quad-recorder: %s\n", e.what());
    return 2;
  }
  return run_guarded([&]() -> int {
    Node node("recorder", opts);
    const Profile& p = node.profile();
    // One raw subscription per topic, on a participant of its own (the raw
    // types carry the IDL type names, which this process's typed participant
    // has registered for its health writer).
    // The recorder's identity for both participants.
    const RuntimeConfig raw_config{p.runtime.qos_file, p.runtime.participant_profile, p.runtime.domain_id, "recorder_raw",
                                   node.security_config(), p.vehicle.name};
    auto raw_rt = std::make_unique<Runtime>(raw_config);
    ReceiveBatching batching(static_cast<int64_t>(p.runtime.recorder_batch_ms * 1e6));
    const std::vector<const TopicSpec*> topics_all = recorder::flight_topics(p.estimator.kind == "ekf");
    std::vector<std::unique_ptr<RawReader>> raw_readers;
    std::vector<recorder::TopicCount> counts(topics_all.size());
    std::vector<int> channels;  // per topic: its MCAP channel, -1 when not recorded
    mcap::McapWriter writer;
    bool writer_failed = !mcap;
    std::string error;
    if (mcap && !recorder::open_recording(&writer, out_dir, p, topics_all, chosen, &channels, &error)) {
      spdlog::error("recording: {}", error);
      return 2;
    }
    for (const TopicSpec* t : topics_all)  // the 1 kHz topics pace the batches (never a local writer's thread)
      raw_readers.push_back(std::make_unique<RawReader>(*raw_rt, raw_rt->topic_name(t->name), t->type_name, max_serialized_size(*t),
                                                        raw_rt->reader_qos(t->reader_profile), 8192,
                                                        t->deadline_ns == topics::kStreamDeadlineNs ? &batching : nullptr));
    if (mcap) spdlog::info("recording {} topics to {}/recording.mcap", chosen.size(), out_dir);
    recorder::FlightCollector flight;
    flight.configure(p);
    uint64_t undecodable = 0;
    auto drain_raw = [&] {
      for (size_t i = 0; i < raw_readers.size(); ++i) {
        raw_readers[i]->drain([&](const RawReader::Entry& e) {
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
    node.finish();
    drain_raw();
    if (batching.sleeps() > 0)
      spdlog::info("received in batches: {} pauses of {:.1f} ms (runtime.recorder_batch_ms)", batching.sleeps(), p.runtime.recorder_batch_ms);
    std::map<std::string, recorder::TopicCounts> topic_counts;
    for (size_t i = 0; i < topics_all.size(); ++i) {
      counts[i].dropped_by_recorder = raw_readers[i]->dropped();
      topic_counts[topics_all[i]->name] = {counts[i].received, counts[i].lost, counts[i].missed_at_start};
    }
    if (mcap && !recorder::close_recording(&writer, p, topics_all, counts, channels))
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
  });
}
