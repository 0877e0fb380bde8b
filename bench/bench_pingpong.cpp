// Latency benchmark pieces (driven by tools/bench_latency.sh):
//   bench_pingpong --role pong --mode raw|runtime --domain N --seconds S
//   bench_pingpong --role ping --mode raw|runtime --domain N --seconds S --json FILE
//   bench_pingpong --loop --seconds S [--realtime] --json FILE
// raw: plain Fast DDS API (same XML participant profile and QoS, echo from the
// listener); runtime: our Runtime/Writer/Reader, the pong echoing from its loop
// thread as the nodes do (input-triggered). One-way latency = round trip / 2.
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "common/json.hpp"
#include "common/cli.hpp"
#include "dds/periodic_loop.hpp"
#include "dds/runtime.hpp"

using namespace quad;
using namespace quad::dds;

namespace {
std::atomic<bool> g_done{false};

struct Args {
  std::string role, mode = "runtime", json;
  int domain = 77;
  double seconds = 10;
  bool loop = false, realtime = false;
};

void write_json(const std::string& file, const std::string& text) {
  if (file.empty()) return;
  FILE* f = std::fopen(file.c_str(), "w");
  if (!f) { std::fprintf(stderr, "bench: cannot write %s\n", file.c_str()); std::exit(1); }
  std::fputs(text.c_str(), f);
  std::fclose(f);
}

std::string stats_json(const HistogramStats& s) {
  JsonWriter j;
  j.begin_object().value("p50_us", s.p50_us).value("p99_us", s.p99_us).value("max_us", s.max_us)
      .value("mean_us", s.mean_us).value("count", static_cast<unsigned long long>(s.count)).end_object();
  return j.str();
}

// ---- raw Fast DDS -----------------------------------------------------------------
struct RawEndpoints : fdds::DataReaderListener {
  fdds::DomainParticipant* participant = nullptr;
  fdds::DataWriter* writer = nullptr;
  fdds::DataReader* reader = nullptr;
  bool is_pong = false;
  Ping in, out;
  std::mutex mutex;
  LatencyHistogram hist;
  uint64_t seq = 0;

  void on_data_available(fdds::DataReader* r) override {
    fdds::SampleInfo info;
    while (r->take_next_sample(&in, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (is_pong) {
        out.origin_ns(in.hdr().stamp_ns());
        out.hdr().seq(++seq);
        out.hdr().stamp_ns(monotonic_ns());
        writer->write(&out);
      } else {
        const int64_t now = monotonic_ns();
        std::lock_guard<std::mutex> l(mutex);
        hist.add((now - in.origin_ns()) * 0.5e-3);
      }
    }
  }
};

int run_raw(const Args& a) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  if (factory->load_XML_profiles_file(default_qos_file()) != ReturnCode_t::RETCODE_OK) return 2;
  RawEndpoints ep;
  ep.is_pong = a.role == "pong";
  ep.participant = factory->create_participant_with_profile(a.domain, "quad_participant");
  fdds::TypeSupport type(new PingPubSubType());
  type.register_type(ep.participant);
  auto* ping_topic = ep.participant->create_topic(topics::kBenchPing.name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  auto* pong_topic = ep.participant->create_topic(topics::kBenchPong.name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  auto* pub = ep.participant->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  auto* sub = ep.participant->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  ep.writer = pub->create_datawriter_with_profile(ep.is_pong ? pong_topic : ping_topic, topics::kBenchPing.writer_profile);
  ep.reader = sub->create_datareader_with_profile(ep.is_pong ? ping_topic : pong_topic, topics::kBenchPing.reader_profile, &ep);
  if (!ep.writer || !ep.reader) return 1;
  if (ep.is_pong) {
    std::this_thread::sleep_for(std::chrono::duration<double>(a.seconds + 4));
  } else {
    std::this_thread::sleep_for(std::chrono::seconds(2));  // discovery
    PeriodicLoop loop(1000.0);
    const int64_t end = monotonic_ns() + static_cast<int64_t>(a.seconds * 1e9);
    std::atomic<bool> stop{false};
    Ping p;
    uint64_t seq = 0;
    loop.run(stop, [&](int64_t now) {
      p.hdr().seq(++seq);
      p.hdr().stamp_ns(monotonic_ns());
      ep.writer->write(&p);
      if (now > end) stop = true;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::lock_guard<std::mutex> l(ep.mutex);
    write_json(a.json, stats_json(ep.hist.stats()));
  }
  ep.reader->set_listener(nullptr);
  ep.participant->delete_contained_entities();
  factory->delete_participant(ep.participant);
  return 0;
}

// ---- through our runtime ------------------------------------------------------------
int run_runtime(const Args& a) {
  RuntimeConfig rc;
  rc.domain_id = a.domain;
  Runtime rt(rc);
  const bool pong = a.role == "pong";
  auto writer = rt.make_writer<Ping>(pong ? topics::kBenchPong : topics::kBenchPing);
  auto reader = rt.make_reader<Ping>(pong ? topics::kBenchPing : topics::kBenchPong);
  if (pong) {
    PeriodicLoop loop(1000.0);
    std::atomic<bool> stop{false};
    const int64_t end = monotonic_ns() + static_cast<int64_t>((a.seconds + 4) * 1e9);
    Ping in, out;
    loop.run_triggered(stop, [&](int64_t deadline) { return reader->wait_fresh(deadline); }, [&](int64_t now) {
      bool fresh = false;
      int n = 0;
      if (reader->latest(in, &fresh) && fresh) {
        out.origin_ns(in.hdr().stamp_ns());
        writer->publish(out, 0.0);
        n = 1;
      }
      if (now > end) stop = true;
      return n;
    });
  } else {
    reader->enable_queue(1024);
    std::this_thread::sleep_for(std::chrono::seconds(2));
    PeriodicLoop loop(1000.0);
    std::atomic<bool> stop{false};
    const int64_t end = monotonic_ns() + static_cast<int64_t>(a.seconds * 1e9);
    LatencyHistogram hist;
    Ping p;
    loop.run(stop, [&](int64_t now) {
      writer->publish(p, 0.0);
      reader->drain([&](const Ping& echo, int64_t arrival) { hist.add((arrival - echo.origin_ns()) * 0.5e-3); });
      if (now > end) stop = true;
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    reader->drain([&](const Ping& echo, int64_t arrival) { hist.add((arrival - echo.origin_ns()) * 0.5e-3); });
    write_json(a.json, stats_json(hist.stats()));
  }
  rt.destroy(writer);
  rt.destroy(reader);
  return 0;
}

int run_loop(const Args& a) {
  const std::string warn = apply_realtime({a.realtime, 80});
  if (!warn.empty()) std::fprintf(stderr, "bench: %s\n", warn.c_str());
  PeriodicLoop loop(1000.0);
  std::atomic<bool> stop{false};
  const int64_t end = monotonic_ns() + static_cast<int64_t>(a.seconds * 1e9);
  loop.run(stop, [&](int64_t now) { if (now > end) stop = true; });
  const LoopStats s = loop.stats();
  JsonWriter j;
  j.begin_object().value("period_error_p50_us", s.period_error.p50_us).value("period_error_p99_us", s.period_error.p99_us)
      .value("max_us", s.period_error.max_us).value("ticks", static_cast<unsigned long long>(s.ticks))
      .value("overruns", static_cast<unsigned long long>(s.overruns)).value("realtime", a.realtime && warn.empty()).end_object();
  write_json(a.json, j.str());
  return 0;
}
}  // namespace

const char* kUsage =
    "usage: bench_pingpong --role ping|pong [--mode raw|runtime] [--domain N] [--seconds S] [--json FILE] [--realtime]\n"
    "       bench_pingpong --loop [--seconds S] [--json FILE] [--realtime]\n"
    "  one-way latency between two processes (tools/bench_latency.sh runs the pair), or the 1 kHz loop alone\n";

int main(int argc, char** argv) {
  quad::cli::standard_flags(argc, argv, "bench_pingpong", kUsage);
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&] { if (i + 1 >= argc) { std::fprintf(stderr, "bench: %s needs a value\n", s.c_str()); std::exit(2); } return std::string(argv[++i]); };
    if (s == "--role") a.role = next();
    else if (s == "--mode") a.mode = next();
    else if (s == "--domain") a.domain = std::atoi(next().c_str());
    else if (s == "--seconds") a.seconds = std::atof(next().c_str());
    else if (s == "--json") a.json = next();
    else if (s == "--loop") a.loop = true;
    else if (s == "--realtime") a.realtime = true;
    else quad::cli::usage_error("bench_pingpong", "unknown option " + s, kUsage);
  }
  if (a.realtime && !a.loop) apply_realtime({true, 80});
  if (a.loop) return run_loop(a);
  if (a.role != "ping" && a.role != "pong") { std::fprintf(stderr, "bench: --role ping|pong\n"); return 2; }
  return a.mode == "raw" ? run_raw(a) : run_runtime(a);
}
