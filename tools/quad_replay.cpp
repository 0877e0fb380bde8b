// quad-replay: plays a recording's CDR payloads back onto their topics, as
// recorded (no decode, no re-encode), each topic with its writer QoS from the
// topic table. Paced: every sample at its recorded publish-time offset over
// the rate, on absolute-time sleeps; the timing error of each sample (sent
// minus scheduled) is measured and reported. The file is read one chunk at a
// time, so memory does not grow with the recording.
#include <signal.h>
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <memory>
#include <queue>
#include <mutex>
#include <thread>
#include <atomic>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "cdr/cdr.hpp"
#include "common/cli.hpp"
#include "common/histogram.hpp"
#include "dds/node.hpp"
#include "dds/raw_reader.hpp"
#include "dds/topics.hpp"
#include "mcap/mcap_reader.hpp"
#include "sim/open_loop.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

constexpr const char* kUsage =
    "  RECORDING.mcap   a recording (quad-recorder's or quadsim --out's recording.mcap)\n"
    "  --rate X         playback speed over the recorded timing (default 1; > 0)\n"
    "  --start S --end S  play only samples whose sim_time is in [S, E] [s]\n"
    "  --topics A,B     play only these topics; --exclude A,B: all but these\n"
    "  --loop           play the selection again and again (until Ctrl-C)\n"
    "  --paused         start paused (quadctl replay resume|step)\n"
    "While it plays: quadctl replay pause | resume | step [N] | seek SIM_TIME | rate X\n"
    "  --wait-match S   before playing, wait up to S seconds until every writer has a reader\n"
    "  --strength N     ownership strength on exclusive topics (default 0: a live controller wins)\n"
    "  --force          play even when a live plant publishes on the domain\n"
    "  --secure         DDS-Security as identity runtime.security.identity (default: replay) from\n"
    "                   runtime.security.dir (deploy/security/make_certs.sh; also --set runtime.security.*)\n"
    "  --json FILE      also write the summary's figures (samples, timing error) as JSON\n"
    "  --list           print each topic's samples, sim-time span and payload hash, and exit\n"
    "  --lockstep --component attitude|position [--compare] [--csv FILE] [--record FILE.mcap]\n"
    "                   feed a running quad-attitude or quad-position (runtime.lockstep=true) one\n"
    "                   recorded tick at a time and compare its output with the recorded one\n"
    "                   (exit 0: the same bits)\n"
    "  --in-process --component attitude|position [--set key=value]... [--csv FILE] [--record FILE.mcap]\n"
    "                   re-run that controller's stage open loop on the recorded inputs (no DDS,\n"
    "                   as fast as it computes) with the recording's profile and the overrides;\n"
    "                   compare its outputs with the recorded ones (exit 0: every output the same\n"
    "                   bits, 1: some differ; --csv: both per tick; --record: both as an MCAP,\n"
    "                   the re-run's on replay/TOPIC)\n"
    "Exit codes: 0 played (or listed), 1 DDS refused samples, 2 bad input or a live plant.";

struct Options {
  std::string file;
  double rate = 1.0, start_s = -INFINITY, end_s = INFINITY, wait_match_s = 0.0;
  std::set<std::string> topics, exclude;
  bool loop = false, force = false, list = false, in_process = false, paused = false, lockstep = false, secure = false;
  std::string component, csv, json, record;
  std::vector<std::string> sets;  // --in-process: overrides of the recorded profile
  int strength = 0;
};

std::set<std::string> split_names(const std::string& list) {
  std::set<std::string> out;
  std::stringstream ss(list);
  std::string name;
  while (std::getline(ss, name, ','))
    if (!name.empty()) out.insert(name);
  return out;
}

[[noreturn]] void bad(const std::string& msg) {
  std::fprintf(stderr, "quad-replay: %s\n", msg.c_str());
  std::exit(2);
}

double number(const std::string& opt, const std::string& v) {
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end || !std::isfinite(d)) bad(opt + " expects a number, got '" + v + "'");
  return d;
}

// The replay's own options; the rest (--profile, --set, --domain) go to the common parser.
Options parse_own(int argc, char** argv, std::vector<char*>* rest) {
  Options o;
  rest->push_back(argv[0]);
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) bad("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--rate") o.rate = number(a, value());
    else if (a == "--start") o.start_s = number(a, value());
    else if (a == "--end") o.end_s = number(a, value());
    else if (a == "--topics") o.topics = split_names(value());
    else if (a == "--exclude") o.exclude = split_names(value());
    else if (a == "--wait-match") o.wait_match_s = number(a, value());
    else if (a == "--strength") o.strength = static_cast<int>(number(a, value()));
    else if (a == "--loop") o.loop = true;
    else if (a == "--paused") o.paused = true;
    else if (a == "--secure") o.secure = true;
    else if (a == "--force") o.force = true;
    else if (a == "--list") o.list = true;
    else if (a == "--in-process") o.in_process = true;
    else if (a == "--lockstep") o.lockstep = true;
    else if (a == "--compare") {}  // a lockstep or open-loop run always compares (accepted for scripts that say so)
    else if (a == "--component") o.component = value();
    else if (a == "--csv") o.csv = value();
    else if (a == "--record") o.record = value();
    else if (a == "--json") o.json = value();
    else if (a == "--set" && std::find(argv, argv + argc, std::string("--in-process")) != argv + argc) o.sets.push_back(value());
    else if (!a.empty() && a[0] != '-' && o.file.empty()) o.file = a;
    else {
      rest->push_back(argv[i]);
      if ((a == "--profile" || a == "--set" || a == "--domain" || a == "--instance") && i + 1 < argc) rest->push_back(argv[++i]);
    }
  }
  return o;
}

void check(const Options& o) {
  if (!(o.rate > 0.0)) bad("--rate must be > 0");
  if (o.start_s > o.end_s) bad("--start is after --end");
  if (o.wait_match_s < 0.0 || o.strength < 0) bad("--wait-match and --strength must be >= 0");
  for (const auto* set : {&o.topics, &o.exclude})
    for (const std::string& name : *set)
      if (!topics::find(name.c_str())) bad("unknown topic '" + name + "' (the flight's topics: docs/architecture.md#topics-and-qos)");
}

struct TopicFigures {
  uint64_t samples = 0, played = 0, refused = 0;
  double first_sim = NAN, last_sim = NAN;
  uint64_t hash = 1469598103934665603ull;  // FNV-1a 64 over the payloads in order
  void add(const uint8_t* data, size_t size, double sim) {
    ++samples;
    if (std::isnan(first_sim)) first_sim = sim;
    last_sim = sim;
    for (size_t i = 0; i < size; ++i) hash = (hash ^ data[i]) * 1099511628211ull;
  }
};

double sim_time_of(const mcap::McapMessage& m) {
  cdr::RawHeader h;
  return cdr::parse_header(m.data, m.size, &h) ? h.sim_time : NAN;
}

bool selected(const Options& o, const std::string& topic, double sim) {
  if (!o.topics.empty() && !o.topics.count(topic)) return false;
  if (o.exclude.count(topic)) return false;
  return sim >= o.start_s && sim <= o.end_s;
}

// One pass over the file: the figures of every selected topic (for --list,
// and to check the selection before anything is published).
mcap::McapReadResult scan(const Options& o, std::map<std::string, TopicFigures>* figures) {
  std::map<uint16_t, mcap::McapChannel> channels;
  return mcap::read_mcap(o.file, &channels, [&](const mcap::McapChannel& ch, const mcap::McapMessage& m) {
    const double sim = sim_time_of(m);
    if (selected(o, ch.topic, sim)) (*figures)[ch.topic].add(m.data, m.size, sim);
  });
}

// A sample held in the reorder window: the recorder writes each topic's
// batch in turn, so the file is in time order only within a few ms. Its
// bytes are in a buffer the reader thread reuses.
struct Pending {
  uint64_t publish_ns, order;
  int writer, buffer;
  bool operator>(const Pending& b) const { return publish_ns != b.publish_ns ? publish_ns > b.publish_ns : order > b.order; }
};
constexpr uint64_t kReorderWindowNs = 100'000'000;

int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1'000'000'000LL + ts.tv_nsec;
}

void sleep_until(int64_t t_ns) {
  timespec ts{static_cast<time_t>(t_ns / 1'000'000'000LL), static_cast<long>(t_ns % 1'000'000'000LL)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR && !cli::stop_requested()) {}
}

// What quadctl replay asks (quad/control/select with target "replay"): set
// by the control thread, taken by the sending thread between samples.
struct Control {
  std::atomic<bool> paused{false};
  std::atomic<int> steps{0};            // samples to send at once while paused
  std::atomic<double> rate{1.0};
  std::atomic<double> seek_s{NAN};      // sim time to jump to; NaN: none
};

// Plays one pass on two threads: a reader (SCHED_OTHER) decompresses the
// file, passes the samples through the reorder window and queues them in a
// fixed ring; the calling thread (real-time with --realtime) only sleeps to
// each sample's time and writes it, so reading a chunk never delays a send.
class Player {
 public:
  static constexpr size_t kRingSlots = 16384;

  Player(const Options& o, std::vector<std::unique_ptr<RawWriter>>* writers, std::map<std::string, int>* writer_of,
         Control* control)
      : o_(o), writers_(*writers), writer_of_(*writer_of), control_(*control), slots_(kRingSlots) {
    for (const auto& w : writers_) slot_bytes_ = std::max(slot_bytes_, w->capacity());
    bytes_.resize(kRingSlots * slot_bytes_);
  }

  // One pass over the selection; false when stopped.
  bool play(double total_sim_s) {
    head_ = tail_ = 0;
    eof_ = false;
    finished_ = false;
    origin_set_ = false;
    generation_ = 0;
    std::thread reader([this] { feed(); });
    std::thread progress([this, total_sim_s] { report_progress(total_sim_s); });
    while (!cli::stop_requested()) {
      const double seek = control_.seek_s.exchange(NAN);
      if (!std::isnan(seek)) {  // the reader starts again at `seek`; what it queued before is dropped
        std::lock_guard<std::mutex> lock(pass_mutex_);  // with the reader's end of a pass: one or the other
        seek_from_s_.store(seek);
        eof_ = false;
        generation_.fetch_add(1);
        origin_set_ = false;
      }
      const uint64_t tail = tail_.load(std::memory_order_relaxed);
      if (tail == head_.load(std::memory_order_acquire)) {
        if (eof_.load(std::memory_order_acquire) && tail == head_.load(std::memory_order_acquire)) break;
        if (origin_set_) ++underruns_;  // the reader is behind: a late sample, counted in the timing error
        sleep_until(now_ns() + 200'000);
        continue;
      }
      const Slot& slot = slots_[tail % kRingSlots];
      if (slot.generation == generation_.load()) send(slot, &bytes_[(tail % kRingSlots) * slot_bytes_]);
      tail_.store(tail + 1, std::memory_order_release);
    }
    finished_ = true;
    reader.join();
    progress.join();
    if (!read_error_.empty()) std::fprintf(stderr, "quad-replay: %s\n", read_error_.c_str());
    return !cli::stop_requested();
  }
  const LatencyHistogram& error() const { return error_us_; }
  const LatencyHistogram& wake() const { return wake_us_; }
  uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }
  uint64_t underruns() const { return underruns_; }

 public:
  std::vector<TopicFigures*> figures_of_;  // per writer: its topic's figures

 private:
  struct Slot { uint64_t publish_ns; int writer; uint32_t size; uint64_t generation; };

  // The reader thread: file -> reorder window -> ring.
  void feed() {
    set_thread_priority(0);  // below the sending thread whatever it inherited
    uint64_t generation = generation_.load();
    double from_s = -INFINITY;
    while (!cli::stop_requested() && !finished_.load()) {
      if (!feed_pass(generation, from_s)) {  // read to the end: the sender may still seek until it has sent it all
        {
          std::lock_guard<std::mutex> lock(pass_mutex_);
          if (generation_.load() == generation) eof_.store(true, std::memory_order_release);
        }
        while (generation_.load() == generation && !finished_.load() && !cli::stop_requested()) sleep_until(now_ns() + 5'000'000);
      }
      generation = generation_.load();  // a seek: again from its time
      from_s = seek_from_s_.load();
    }
  }

  // One read of the file into the ring; true when a seek cut it short.
  bool feed_pass(uint64_t generation, double from_s) {
    std::map<uint16_t, mcap::McapChannel> channels;
    std::priority_queue<Pending, std::vector<Pending>, std::greater<Pending>> window;
    std::vector<std::vector<uint8_t>> buffers;
    std::vector<int> free;
    uint64_t newest_ns = 0, order = 0;
    auto superseded = [&] { return generation_.load() != generation; };
    auto enqueue_oldest = [&] {
      const Pending& p = window.top();
      while (head_.load(std::memory_order_relaxed) - tail_.load(std::memory_order_acquire) >= kRingSlots) {
        if (cli::stop_requested() || superseded()) { window.pop(); return; }
        sleep_until(now_ns() + 1'000'000);
      }
      const uint64_t head = head_.load(std::memory_order_relaxed);
      const std::vector<uint8_t>& b = buffers[p.buffer];
      const size_t n = std::min(b.size(), slot_bytes_);
      std::memcpy(&bytes_[(head % kRingSlots) * slot_bytes_], b.data(), n);
      slots_[head % kRingSlots] = Slot{p.publish_ns, p.writer, static_cast<uint32_t>(n), generation};
      head_.store(head + 1, std::memory_order_release);
      free.push_back(p.buffer);
      window.pop();
    };
    const auto result = mcap::read_mcap(o_.file, &channels, [&](const mcap::McapChannel& ch, const mcap::McapMessage& m) {
      if (cli::stop_requested() || superseded()) return;
      const double sim = sim_time_of(m);
      auto w = writer_of_.find(ch.topic);
      if (w == writer_of_.end() || !selected(o_, ch.topic, sim) || sim < from_s) return;
      int buffer;
      if (free.empty()) {
        buffer = static_cast<int>(buffers.size());
        buffers.emplace_back();
      } else {
        buffer = free.back();
        free.pop_back();
      }
      buffers[buffer].assign(m.data, m.data + m.size);
      window.push(Pending{m.publish_time, order++, w->second, buffer});
      newest_ns = std::max(newest_ns, m.publish_time);
      while (!window.empty() && window.top().publish_ns + kReorderWindowNs < newest_ns && !cli::stop_requested() && !superseded())
        enqueue_oldest();
    });
    while (!window.empty() && !cli::stop_requested() && !superseded()) enqueue_oldest();
    if (!result.ok) read_error_ = result.error;
    return superseded();
  }

  void send(const Slot& p, const uint8_t* bytes) {
    const double rate = control_.rate.load();
    if (!origin_set_ || rate != rate_) {  // the schedule starts here (first sample, new rate, after a seek)
      origin_publish_ns_ = p.publish_ns;
      origin_wall_ns_ = now_ns() + 1'000'000;  // 1 ms from now: the first sample is on time too
      origin_set_ = true;
      rate_ = rate;
    }
    bool stepped = false;
    if (control_.paused.load()) {  // hold until resumed or a step; the schedule moves by the pause
      const int64_t paused_at = now_ns();
      while (control_.paused.load() && !cli::stop_requested()) {
        int steps = control_.steps.load();
        if (steps > 0 && control_.steps.compare_exchange_strong(steps, steps - 1)) {
          stepped = true;
          origin_set_ = false;  // the stepped samples took no wall time: the next one starts the schedule again
          break;
        }
        sleep_until(now_ns() + 2'000'000);
      }
      origin_wall_ns_ += now_ns() - paused_at;
    }
    const int64_t due = origin_wall_ns_ + static_cast<int64_t>(static_cast<double>(p.publish_ns - origin_publish_ns_) / rate_);
    if (!stepped) {
      const bool waits = now_ns() < due;
      sleep_until(due);
      const double late_us = (now_ns() - due) * 1e-3;
      error_us_.add(late_us);  // sent (the write's start) minus scheduled
      if (waits) wake_us_.add(late_us);  // the first of the samples due at once: the sleep's own lateness
    }
    const bool ok = writers_[p.writer]->write(bytes, p.size);
    sent_.store(sent_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    played_ns_.store(p.publish_ns - origin_publish_ns_, std::memory_order_relaxed);
    TopicFigures& f = *figures_of_[p.writer];
    if (ok) ++f.played; else ++f.refused;
  }

  // The progress line once a second, on a thread of its own below the
  // sending one (a write to the terminal can block).
  void report_progress(double total_sim_s) {
    set_thread_priority(0);
    int64_t next = now_ns() + 1'000'000'000LL;
    while (!finished_.load() && !cli::stop_requested()) {
      sleep_until(now_ns() + 50'000'000);
      if (now_ns() < next) continue;
      next += 1'000'000'000LL;
      std::fprintf(stderr, "quad-replay: %.1f of %.1f s of the recording, %llu samples\n", played_ns_.load(std::memory_order_relaxed) * 1e-9,
                   total_sim_s, static_cast<unsigned long long>(sent_.load(std::memory_order_relaxed)));
    }
  }

  const Options& o_;
  std::vector<std::unique_ptr<RawWriter>>& writers_;
  std::map<std::string, int>& writer_of_;
  Control& control_;
  std::vector<Slot> slots_;
  std::vector<uint8_t> bytes_;
  size_t slot_bytes_ = 64;
  std::atomic<uint64_t> head_{0}, tail_{0};
  std::atomic<bool> eof_{false}, finished_{false};
  std::mutex pass_mutex_;
  std::string read_error_;
  uint64_t origin_publish_ns_ = 0, underruns_ = 0;
  std::atomic<uint64_t> sent_{0}, played_ns_{0};  // the sender's, read by the progress thread
  int64_t origin_wall_ns_ = 0;
  bool origin_set_ = false;
  double rate_ = 1.0;
  std::atomic<uint64_t> generation_{0};
  std::atomic<double> seek_from_s_{-INFINITY};
  LatencyHistogram error_us_, wake_us_;
};

// quadctl replay ACTION [VALUE]: requests on quad/control/select with target
// "replay", the action in `law` and its value as the first parameter;
// answered on quad/control/status as quadctl expects. Its own participant
// (typed), and a thread of its own below the sending one.
class ControlLink {
 public:
  ControlLink(const RuntimeConfig& base, Control* control, double first_s, double last_s)
      : control_(*control), first_s_(first_s), last_s_(last_s) {
    RuntimeConfig c = base;
    c.participant_name = "replay_ctl";
    rt_ = std::make_unique<Runtime>(c);
    select_ = rt_->make_reader<ControlSelect>(topics::kControlSelect);
    select_->enable_queue(32);
    status_ = rt_->make_writer<ControlStatus>(topics::kControlStatus);
    thread_ = std::thread([this] {
      set_thread_priority(0);
      while (!done_.load()) {
        select_->drain([&](const ControlSelect& r, int64_t) { if (r.target() == "replay") answer(r); });
        sleep_until(now_ns() + 20'000'000);
      }
    });
  }
  ~ControlLink() {
    done_ = true;
    thread_.join();
    rt_->destroy(select_);
    rt_->destroy(status_);
  }

 private:
  void answer(const ControlSelect& r) {
    const std::string action = r.law().to_string();
    const bool has_value = !r.parameters().empty();
    const double value = has_value ? r.parameters()[0].value() : NAN;
    char result[128];
    bool ok = true;
    if (action == "pause") {
      control_.paused = true;
      std::snprintf(result, sizeof result, "paused");
    } else if (action == "resume") {
      control_.paused = false;
      std::snprintf(result, sizeof result, "resumed");
    } else if (action == "step") {
      const int n = has_value ? static_cast<int>(value) : 1;
      ok = n >= 1;
      if (ok) { control_.paused = true; control_.steps += n; }
      std::snprintf(result, sizeof result, ok ? "paused, %d samples stepped" : "step expects a count >= 1, got %d", n);
    } else if (action == "seek") {
      ok = has_value && value >= first_s_ && value <= last_s_;
      if (ok) control_.seek_s = value;
      std::snprintf(result, sizeof result, ok ? "seeking to sim %.3f s" : "seek expects a sim time in [%.3f, %.3f] s",
                    ok ? value : first_s_, last_s_);
    } else if (action == "rate") {
      ok = has_value && value > 0.0 && std::isfinite(value);
      if (ok) control_.rate = value;
      std::snprintf(result, sizeof result, ok ? "rate %gx" : "rate expects a factor > 0", value);
    } else {
      ok = false;
      std::snprintf(result, sizeof result, "unknown replay action '%s' (pause, resume, step, seek, rate)", action.c_str());
    }
    ControlStatus st;
    st.controller("replay");
    st.instance("replay");
    st.active_law(action.substr(0, 15));
    st.ready(true);
    st.last_request_id(r.request_id());
    st.last_request_ok(ok);
    st.last_result(result);
    status_->publish(st, 0.0);
  }

  Control& control_;
  double first_s_, last_s_;
  std::unique_ptr<Runtime> rt_;
  std::unique_ptr<Reader<ControlSelect>> select_;
  std::unique_ptr<Writer<ControlStatus>> status_;
  std::thread thread_;
  std::atomic<bool> done_{false};
};

// The replay's participants: the profile's DDS settings, its own identity
// under DDS-Security (deploy/security/access.table: may write every topic).
RuntimeConfig replay_config(const Options& o, const Profile& p) {
  RuntimeConfig c{p.runtime.qos_file, p.runtime.participant_profile, p.runtime.domain_id, "replay", SecurityConfig{}, p.vehicle.name};
  c.security.enabled = o.secure || p.runtime.security_enabled;
  c.security.dir = p.runtime.security_dir;
  c.security.identity = p.runtime.security_identity.empty() ? "replay" : p.runtime.security_identity;
  c.security.log_dir = p.runtime.security_log_dir;
  return c;
}

// A plant already publishing true_state on the domain: its vehicle would be
// fed recorded commands and states.
bool live_plant(Runtime& rt) {
  RawReader probe(rt, topics::kTrueState.name, topics::kTrueState.type_name, max_serialized_size(topics::kTrueState),
                  rt.reader_qos(topics::kTrueState.reader_profile), 4);
  for (int i = 0; i < 15; ++i) {
    if (probe.matched_writers() > 0) return true;
    sleep_until(now_ns() + 100'000'000);
  }
  return false;
}

void print_comparison(const sim::OpenLoopResult& r, const std::string& how, const std::string& file) {
  std::printf("quad-replay: %s controller %s on %s%s: %ld outputs compared, %ld the same bits\n", r.component.c_str(),
              how.c_str(), file.c_str(), r.truncated ? " (truncated)" : "", r.ticks, r.identical);
  std::printf("  %-20s %14s %14s %10s\n", "field", "max |diff|", "rmse", "differ");
  for (const auto& f : r.fields)
    std::printf("  %-20s %14.6g %14.6g %10ld\n", f.name.c_str(), f.max_abs_diff, f.rmse, f.differing);
  std::printf("  verdict: %s\n", r.bit_identical() ? "bit-identical to the recording" : "differs from the recording");
}

// --lockstep --component attitude|position: a running controller
// (runtime.lockstep) fed one recorded tick at a time over DDS (the tick's
// estimate and setpoint, or reference, then the measurement that triggers
// it), the next tick only once its output for this tick has come, so the
// result does not depend on the machine's timing. One participant writes
// them all: its samples reach the node in the order written, so the
// measurement never overtakes the tick's other inputs. The position
// controller gets the measurement of the ticks it stepped at only.
int lockstep(const Options& o, const Profile& p) {
  const bool attitude = o.component == "attitude";
  if (!attitude && o.component != "position") bad("--lockstep --component attitude|position");
  const TopicSpec& aux_topic = attitude ? topics::kAttitudeSetpoint : topics::kReference;  // the tick's other input
  const TopicSpec& out_topic = attitude ? topics::kActuatorCmd : topics::kAttitudeSetpoint;
  const std::string node_hint = "quad-" + o.component + " --set runtime.lockstep=true";
  Runtime rt(replay_config(o, p));
  if (!o.force && live_plant(rt)) bad("a live plant publishes on the domain: a lockstep run needs the " + o.component + " controller alone");
  RawWriter est_w(rt, topics::kDisturbanceEstimate, 0), aux_w(rt, aux_topic, 0), meas_w(rt, topics::kMeasuredState, 0);
  RawReader out_r(rt, out_topic.name, out_topic.type_name, max_serialized_size(out_topic), rt.reader_qos(out_topic.reader_profile), 1024);
  const double wait_s = o.wait_match_s > 0.0 ? o.wait_match_s : 10.0;
  const int64_t until = now_ns() + static_cast<int64_t>(wait_s * 1e9);
  while ((est_w.matched() == 0 || aux_w.matched() == 0 || meas_w.matched() == 0 || out_r.matched_writers() == 0) && now_ns() < until)
    sleep_until(now_ns() + 20'000'000);
  if (out_r.matched_writers() == 0 || meas_w.matched() == 0)
    bad("no " + o.component + " controller on domain " + std::to_string(rt.domain_id()) + " within " + std::to_string(wait_s) +
        " s (start " + node_hint + ")");
  sleep_until(now_ns() + 300'000'000);  // the node's side of the matches too
  sim::OutputComparer cmp = [&] {
    try {
      return sim::OutputComparer(o.component, o.csv, o.record);
    } catch (const std::invalid_argument& e) {
      bad(e.what());
    }
  }();
  // A recorded tick: its inputs' bytes and its recorded output, gathered
  // across the file's batches (a recorder writes each topic's in turn).
  struct LockTick {
    double t = NAN;
    std::vector<uint8_t> est, aux, meas;
    bool has_out = false;
    ActuatorCmd cmd;
    AttitudeSetpoint sp;
  };
  bool has_est = false, has_aux = false, failed = false;
  ActuatorCmd replayed_cmd;
  AttitudeSetpoint replayed_sp;
  long waited = 0;
  std::string error;
  const int64_t started = now_ns();
  int64_t last_progress_ns = started;
  auto run_tick = [&](const LockTick& k) {
    if (failed || cli::stop_requested()) return;
    if (!k.est.empty()) { est_w.write(k.est.data(), k.est.size()); has_est = true; }
    if (!k.aux.empty()) { aux_w.write(k.aux.data(), k.aux.size()); has_aux = true; }
    if (k.meas.empty() || (!attitude && !k.has_out)) return;  // the position controller steps at its output's ticks
    meas_w.write(k.meas.data(), k.meas.size());
    if (!(k.has_out && has_est && has_aux)) return;
    const int64_t deadline = now_ns() + 2'000'000'000LL;
    bool got = false;
    while (!got && now_ns() < deadline && !cli::stop_requested()) {
      out_r.drain([&](const RawReader::Entry& e) {
        cdr::RawHeader h;
        if (got || !cdr::parse_header(e.sample.bytes.data(), e.sample.size, &h) || h.sim_time != k.t) return;
        got = attitude ? cdr::decode_cdr(e.sample.bytes.data(), e.sample.size, &replayed_cmd)
                       : cdr::decode_cdr(e.sample.bytes.data(), e.sample.size, &replayed_sp);
      });
      if (!got) sleep_until(now_ns() + 20'000);
    }
    if (!got) {
      failed = true;
      error = "no " + std::string(out_topic.name) + " for the tick at sim " + std::to_string(k.t) + " s within 2 s (is it " + node_hint + "?)";
      return;
    }
    if (attitude) cmp.add(k.t, k.cmd, replayed_cmd); else cmp.add(k.t, k.sp, replayed_sp);
    ++waited;
    if (now_ns() - last_progress_ns > 1'000'000'000LL) {
      last_progress_ns = now_ns();
      std::fprintf(stderr, "quad-replay: lockstep at sim %.1f s, %ld ticks\n", k.t, waited);
    }
  };
  sim::TickWindow<LockTick> window(0.5);
  std::map<uint16_t, mcap::McapChannel> channels;
  const auto r = mcap::read_mcap(o.file, &channels, [&](const mcap::McapChannel& ch, const mcap::McapMessage& m) {
    if (failed || cli::stop_requested()) return;
    cdr::RawHeader h;
    if (!cdr::parse_header(m.data, m.size, &h) || !std::isfinite(h.sim_time)) return;
    LockTick& k = window.at(h.sim_time, run_tick);
    k.t = h.sim_time;
    if (ch.topic == topics::kDisturbanceEstimate.name) k.est.assign(m.data, m.data + m.size);
    else if (ch.topic == aux_topic.name) k.aux.assign(m.data, m.data + m.size);
    else if (ch.topic == topics::kMeasuredState.name) k.meas.assign(m.data, m.data + m.size);
    if (ch.topic == out_topic.name)
      k.has_out = attitude ? cdr::decode_cdr(m.data, m.size, &k.cmd) : cdr::decode_cdr(m.data, m.size, &k.sp);
  });
  if (!r.ok) bad(r.error);
  window.flush(run_tick);
  if (failed) {
    std::fprintf(stderr, "quad-replay: lockstep: %s\n", error.c_str());
    return 1;
  }
  sim::OpenLoopResult res;
  res.component = o.component;
  res.truncated = r.truncated;
  cmp.finish(&res);
  const double wall = (now_ns() - started) * 1e-9;
  print_comparison(res, "in lockstep over DDS", o.file);
  if (!o.record.empty()) std::printf("quad-replay: wrote %s (recorded and re-run outputs)\n", o.record.c_str());
  std::printf("  %ld ticks in %.2f s: %.0f ticks/s\n", waited, wall, waited / std::max(wall, 1e-9));
  return res.bit_identical() ? 0 : 1;
}

// --in-process: the controller's stage on the recorded inputs, compared.
int open_loop(const Options& o) {
  if (o.component.empty()) bad("--in-process needs --component attitude|position");
  sim::OpenLoopResult r;
  try {
    r = sim::run_open_loop(o.file, o.component, o.sets, o.csv, o.record);
  } catch (const std::invalid_argument& e) {
    bad(e.what());
  } catch (const std::runtime_error& e) {
    std::fprintf(stderr, "quad-replay: %s\n", e.what());
    return 1;
  }
  print_comparison(r, "open loop", o.file);
  if (!o.record.empty()) std::printf("quad-replay: wrote %s (recorded and re-run outputs)\n", o.record.c_str());
  return r.bit_identical() ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> rest;
  const Options o = parse_own(argc, argv, &rest);
  const NodeOptions node_opts =
      parse_node_args(static_cast<int>(rest.size()), rest.data(), "quad-replay RECORDING.mcap", kUsage);
  check(o);
  if (o.file.empty()) bad("give a recording: quad-replay RECORDING.mcap [options] (--help)");
  if (o.in_process) return open_loop(o);
  if (o.lockstep) {
    cli::stop_on_signals();
    return run_guarded([&] { return lockstep(o, node_opts.profile); });
  }
  if (!o.component.empty() || !o.csv.empty() || !o.record.empty()) bad("--component, --csv and --record go with --in-process or --lockstep");
  std::map<std::string, TopicFigures> figures;
  const mcap::McapReadResult scanned = scan(o, &figures);
  if (!scanned.ok) bad(scanned.error);
  if (scanned.truncated) std::fprintf(stderr, "quad-replay: %s is truncated: playing up to its last readable chunk\n", o.file.c_str());
  for (const std::string& name : o.topics)
    if (!figures.count(name)) bad("topic '" + name + "' has no sample in the recording's selection");
  if (figures.empty()) bad("nothing to play: no sample in the selection");
  if (o.list) {
    for (const auto& [name, f] : figures)
      std::printf("%-40s %8llu samples  sim %.3f .. %.3f s  hash %016llx\n", name.c_str(),
                  static_cast<unsigned long long>(f.samples), f.first_sim, f.last_sim, static_cast<unsigned long long>(f.hash));
    return 0;
  }
  return run_guarded([&]() -> int {
    cli::stop_on_signals();
    const Profile& p = node_opts.profile;
    const RuntimeConfig config = replay_config(o, p);
    Runtime rt(config);
    if (!o.force && live_plant(rt)) {
      std::fprintf(stderr, "quad-replay: a live plant (or another replay) publishes %s on domain %d: refusing to replay onto a flying vehicle "
                   "(--force to replay anyway)\n", topics::kTrueState.name, rt.domain_id());
      return 2;
    }
    std::vector<std::unique_ptr<RawWriter>> writers;
    std::map<std::string, int> writer_of;
    double first = INFINITY, last = -INFINITY;
    for (const auto& [name, f] : figures) {
      const TopicSpec* spec = topics::find(name.c_str());
      if (!spec) { std::fprintf(stderr, "quad-replay: skipping '%s' (not one of the flight's topics)\n", name.c_str()); continue; }
      writer_of[name] = static_cast<int>(writers.size());
      writers.push_back(std::make_unique<RawWriter>(rt, *spec, static_cast<uint32_t>(o.strength)));
      first = std::min(first, f.first_sim);
      last = std::max(last, f.last_sim);
    }
    if (o.wait_match_s > 0.0) {
      const int64_t until = now_ns() + static_cast<int64_t>(o.wait_match_s * 1e9);
      auto all_matched = [&] { for (const auto& w : writers) if (w->matched() == 0) return false; return true; };
      while (!all_matched() && now_ns() < until && !cli::stop_requested()) sleep_until(now_ns() + 20'000'000);
      if (!all_matched()) std::fprintf(stderr, "quad-replay: not every topic has a reader after %.1f s: playing anyway\n", o.wait_match_s);
      // A writer sees the reader before the reader has matched it back: best-effort
      // samples sent in between are lost, so let discovery finish both ways.
      else sleep_until(now_ns() + 300'000'000);
    }
    if (p.runtime.realtime) {
      const std::string warning = apply_realtime({true, thread_priorities(p.runtime).loop, 0});
      if (!warning.empty()) std::fprintf(stderr, "quad-replay: %s\n", warning.c_str());
    }
    for (auto& [name, f] : figures) f.played = f.refused = 0;
    Control control;
    control.rate = o.rate;
    control.paused = o.paused;
    ControlLink link(config, &control, first, last);
    Player player(o, &writers, &writer_of, &control);
    player.figures_of_.resize(writers.size());
    for (const auto& [name, i] : writer_of) player.figures_of_[i] = &figures[name];
    std::fprintf(stderr, "quad-replay: %zu topics, sim %.2f .. %.2f s, at %gx\n", writers.size(), first, last, o.rate);
    const int64_t play_start_ns = now_ns();
    bool complete = player.play(last - first);
    while (complete && o.loop) complete = player.play(last - first);
    const double play_wall_s = (now_ns() - play_start_ns) * 1e-9;
    // The last samples' delivery before the writers go (reliable: acknowledged;
    // best effort: sent by the asynchronous publisher meanwhile).
    for (auto& w : writers) w->flush(1.0);
    sleep_until(now_ns() + 200'000'000);
    uint64_t refused = 0;
    std::printf("quad-replay: %s%s: %.2f s of the recording played in %.2f s\n", o.file.c_str(), complete ? "" : " (stopped)",
                last - first, play_wall_s);
    for (const auto& [name, f] : figures) {
      if (!writer_of.count(name)) continue;
      std::printf("  %-40s %8llu played%s\n", name.c_str(), static_cast<unsigned long long>(f.played),
                  f.refused ? (" " + std::to_string(f.refused) + " refused by DDS").c_str() : "");
      refused += f.refused;
    }
    const HistogramStats e = player.error().stats(), w = player.wake().stats();
    std::printf("  timing error (sent - scheduled) p50 %.0f us  p99 %.0f us  max %.0f us over %llu samples\n",
                e.p50_us, e.p99_us, e.max_us, static_cast<unsigned long long>(player.sent()));
    std::printf("  of them the sleeps' own lateness (first sample due at a time) p50 %.0f us  p99 %.0f us  max %.0f us over %llu\n",
                w.p50_us, w.p99_us, w.max_us, static_cast<unsigned long long>(w.count));
    if (player.underruns())
      std::printf("  the file's reader fell behind the sending %llu times (samples sent late)\n",
                  static_cast<unsigned long long>(player.underruns()));
    if (!o.json.empty()) {
      std::FILE* f = std::fopen(o.json.c_str(), "w");
      if (!f) { std::fprintf(stderr, "quad-replay: cannot write '%s'\n", o.json.c_str()); return 2; }
      std::fprintf(f, "{\"samples\": %llu, \"topics\": %zu, \"rate\": %g, \"recording_s\": %.6f, \"wall_s\": %.6f, "
                   "\"error_us\": {\"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}, "
                   "\"wake_us\": {\"count\": %llu, \"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}, \"refused\": %llu, \"underruns\": %llu}\n",
                   static_cast<unsigned long long>(player.sent()), writers.size(), o.rate, last - first, play_wall_s,
                   e.p50_us, e.p99_us, e.max_us, static_cast<unsigned long long>(w.count), w.p50_us, w.p99_us, w.max_us,
                   static_cast<unsigned long long>(refused), static_cast<unsigned long long>(player.underruns()));
      std::fclose(f);
    }
    return refused ? 1 : 0;
  });
}
