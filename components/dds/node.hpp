// What every executable shares: the command line (--help, --profile, --set,
// --domain, --instance, --duration), clean SIGINT/SIGTERM handling, the
// participant, and health reporting on quad/health at rates.health_hz with a
// timing summary at exit. Nodes stay thin: read inputs, call step(), publish.
#pragma once
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "../common/config.hpp"
#include "../common/dynamics.hpp"
#include "../common/event_outbox.hpp"
#include "../common/release_aligner.hpp"
#include "../common/silence_cause.hpp"
#include "periodic_loop.hpp"
#include "runtime.hpp"

namespace quad::dds {

extern std::atomic<bool>& g_stop;  // set by SIGINT/SIGTERM (cli::stop_on_signals)

struct NodeOptions {
  Profile profile;
  std::string profile_file;
  double duration_s = 0.0;  // > 0: stop by itself after this wall time
  bool standby = false;
};

// Parses the common options; prints usage and exits 0 on --help, prints a
// clear error and exits 2 on bad arguments or a bad profile.
// `extra_usage` documents node-specific behaviour.
NodeOptions parse_node_args(int argc, char** argv, const char* node_name, const char* extra_usage);

// A fixed-size ring of recent event texts (no allocation after start-up).
class EventLog {
 public:
  static constexpr int kSize = 8, kLen = 96;
  void push(double sim_time, const char* text);
  std::vector<std::string> recent() const;  // oldest first (housekeeping thread only)
  uint64_t total() const { return total_; }

 private:
  mutable PiMutex mutex_;  // the loop pushes, housekeeping reads: priority-inheriting
  std::array<std::array<char, kLen>, kSize> ring_{};
  uint64_t total_ = 0;
};

// Reader statistics a node reports (one per input topic).
struct InputStats {
  const char* topic;
  std::function<HistogramStats()> latency;
  std::function<uint64_t()> deadline_missed;
  std::function<uint64_t()> received;
  std::function<uint64_t()> rejected;  // samples rejected as invalid (empty: the input is not checked)
  std::function<HistogramStats()> gaps;
  std::function<uint64_t()> gap_missed;
  std::function<uint64_t()> gap_missed_machine;
  std::function<void(int64_t)> check_gaps_from;
  std::function<int64_t()> excess_machine_ns, excess_software_ns;
  std::function<std::vector<GapEvent>()> software_gaps;
  double deadline_us = 0.0;
  bool dds_deadline = false;  // Fast DDS monitors it too (deadline_missed counts); else ours only
};

// SCHED_FIFO priority of each thread role of a node (docs/realtime.md#scheduling).
struct ThreadPriorities {
  int loop = 0, dds = 0, housekeeping = 0;  // 0: SCHED_OTHER
};
// The profile's priorities, except under DDS-Security: there every thread
// that may enter Fast DDS runs at one priority, the loop's (or all at
// SCHED_OTHER with runtime.dds_priority 0, whose loop must then not publish,
// like the probe's). Fast DDS 2.9.1 derives a session key for every protected
// sample (AESGCMGMAC_Transform::compute_sessionkey -> EVP_PKEY_new_mac_key) and
// OpenSSL 3.0 takes a process-wide lock there, on which glibc's rwlock spins: a
// thread spinning at a higher priority starved the holder on its CPU for good
// (caught: the plant's loop at FIFO 80 spinning, its housekeeping or receive
// thread holding the lock below it; the vehicle's CPU lost for minutes).
ThreadPriorities thread_priorities(const RuntimeParams& rp);

class Node {
 public:
  Node(const char* component, const NodeOptions& options);
  // One of the components of a vehicle process (quad-vehicle) on the
  // process's participant: the process has set its logging, real-time and
  // signal handling; this node places only its own threads (its loop, its
  // housekeeping) on its CPUs.
  Node(const char* component, const NodeOptions& options, std::shared_ptr<Runtime> shared);
  ~Node();

  Runtime& runtime() { return *runtime_; }
  const Profile& profile() const { return options_.profile; }
  // runtime.security.* of the profile for its instance (security_config below).
  SecurityConfig security_config() const;
  const ThreadPriorities& priorities() const { return priorities_; }
  const NodeOptions& options() const { return options_; }
  const std::string& instance() const { return instance_; }
  EventLog& events() { return events_; }
  // Started again by the supervisor (QUAD_RESTART), not by the deploy script.
  bool restarted() const { return restarted_; }
  // A controller's hold-off as a --standby launched by the deploy script
  // (runtime.standby_grace_ms); none after a restart: rejoining as standby,
  // it may be the only controller left.
  StandbyGrace standby_grace(uint32_t strength) const {
    return StandbyGrace(options_.standby && !restarted_, options_.profile.runtime.standby_grace_ms, strength);
  }

  // `rejected` (optional) counts the samples of this input the node rejected
  // as invalid (non-finite, out of range): summary.json `rejected`.
  template <typename T> void add_input(Reader<T>* reader, std::function<uint64_t()> rejected = {}) {
    reader->check_gaps_from(INT64_MAX);  // armed by housekeeping once the node is placed (start-up is not checked)
    inputs_.push_back({reader->topic_name(), [reader] { return reader->latency(); },
                       [reader] { return reader->requested_deadline_missed(); }, [reader] { return reader->received(); },
                       std::move(rejected), [reader] { return reader->gaps(); },
                       [reader] { return reader->gap_deadline_missed(); },
                       [reader] { return reader->gap_deadline_missed_machine(); },
                       [reader](int64_t t) { reader->check_gaps_from(t); },
                       [reader] { return reader->gap_excess_machine_ns(); },
                       [reader] { return reader->gap_excess_software_ns(); },
                       [reader] { return reader->software_gaps(); }, reader->deadline_ns() * 1e-3,
                       reader->dds_deadline()});
  }
  template <typename T> void add_output(Writer<T>* writer) {
    offered_.push_back([writer] { return writer->offered_deadline_missed(); });
  }
  // An input the node owns (destroyed with it) and reports (add_input).
  template <typename T>
  Reader<T>& input(const TopicSpec& spec, ReaderOptions options = {}, std::function<uint64_t()> rejected = {}) {
    auto reader = runtime_->make_reader<T>(spec, options);
    Reader<T>& r = *reader;
    add_input(&r, std::move(rejected));
    endpoints_.push_back(std::shared_ptr<void>(std::move(reader)));
    return r;
  }
  // An output the node owns; `monitored`: its offered deadline is reported (add_output).
  template <typename T> Writer<T>& output(const TopicSpec& spec, EndpointOptions options = {}, bool monitored = true) {
    auto writer = runtime_->make_writer<T>(spec, options);
    Writer<T>& w = *writer;
    if (monitored) add_output(&w);
    endpoints_.push_back(std::shared_ptr<void>(std::move(writer)));
    return w;
  }
  // A stage's events of this tick: each to the health log (and so the log),
  // each notice to the log only.
  void report(EventOutbox& outbox);
  // Extra figures for the health message and exit summary (e.g. e2e latency).
  void add_measure(const char* name, std::function<HistogramStats()> fn) { measures_.push_back({name, std::move(fn)}); }
  // The node's periodic loop at hz, owned by the node and reported in its health.
  PeriodicLoop& make_loop(double hz) {
    owned_loop_ = std::make_unique<PeriodicLoop>(hz);
    loop_ = owned_loop_.get();
    return *loop_;
  }
  // One status line appended to the housekeeping log (e.g. sim time, errors).
  void set_status_line(std::function<std::string()> fn) { status_line_ = std::move(fn); }

  // Starts the housekeeping thread (health at health_hz, logging of new deadline misses).
  void start();
  // Stops housekeeping, publishes a last health sample, logs the timing summary
  // (once, and only after start()).
  void finish();
  bool started() const { return housekeeping_.joinable(); }
  bool stop_requested() const;
  // Each loop step's plant time; the first call also marks when the node first
  // had its inputs (its start-up time after a supervisor restart, docs/fault-tolerance.md#supervisor).
  void set_sim_time(double t) {
    if (first_step_ns_.load(std::memory_order_relaxed) == 0) first_step_ns_.store(monotonic_ns(), std::memory_order_relaxed);
    sim_time_.store(t, std::memory_order_relaxed);
  }

 private:
  void housekeeping();
  void pin_to_cpus();
  void publish_health();
  std::string summary() const;

  std::string component_, instance_;
  NodeOptions options_;
  ThreadPriorities priorities_;
  std::shared_ptr<Runtime> runtime_;
  bool shared_ = false;   // on a vehicle process's participant
  pid_t loop_tid_ = 0;    // the thread that called start() (shared: pinned alone)
  std::vector<std::shared_ptr<void>> endpoints_;  // input() and output(): destroyed before the runtime
  std::unique_ptr<Writer<::quad::Health>> health_writer_;
  std::vector<InputStats> inputs_;
  std::vector<std::function<uint64_t()>> offered_;
  std::vector<std::pair<const char*, std::function<HistogramStats()>>> measures_;
  std::function<std::string()> status_line_;
  PeriodicLoop* loop_ = nullptr;
  std::unique_ptr<PeriodicLoop> owned_loop_;
  EventLog events_;
  std::thread housekeeping_;
  std::atomic<bool> housekeeping_stop_{false};
  int64_t created_ns_ = 0;  // entry of the constructor, before the participant
  int64_t start_ns_ = 0;    // participant created
  std::atomic<int64_t> first_step_ns_{0};
  std::atomic<double> sim_time_{0.0};
  bool restarted_ = false;
  bool pinned_ = false;       // placed on its CPUs (a restart: before the participant)
  bool quiet_start_ = false;  // a rejoin beside a partner: DDS threads below the stack's until live
  std::string restart_note_;  // a supervisor restart, reported once the sim time is known
  ::quad::Health health_msg_;
};

// Exit code of a process ended by an exception escaping a library thread.
constexpr int kExitLibraryFault = 70;

// A component a process can run: quad-<name> alone (run_component), or
// with the rest of a vehicle in quad-vehicle. `run` sets the node up, flies
// its loop and returns the exit code.
struct Component {
  const char* name;
  const char* usage;  // what it reads and publishes
  int (*run)(Node&);
};

// Thread-local name in the log lines of a process that runs several
// components (the pattern's [%*] field, use_thread_log_names).
void set_thread_log_name(const std::string& name);
void use_thread_log_names(const std::string& process_name);

// Runs a node's body and maps failures to exit codes with a logged message:
// bad input (profile, QoS file, profile name, domain) 2, anything else 1; an
// exception escaping any thread (std::terminate) kExitLibraryFault.
int run_guarded(const std::function<int()>& body);

// One component of a vehicle process (quad-vehicle) on a thread of its own:
// its log name, `body` under run_guarded (its exit code into *exit_code),
// then `done`; a failure stops the whole vehicle (g_stop).
std::thread vehicle_component_thread(const std::string& name, std::function<int()> body, int* exit_code,
                                     std::function<void()> done = {});

// runtime.security.* of a profile for the access table's row `row`: its
// identity runtime.security.identity, else the row (a fleet's vehicle's: <vehicle>.<row>).
SecurityConfig security_config(const Profile& p, const std::string& row);

// A participant's settings from a profile: QoS file and participant profile,
// domain (runtime.domain_id, already resolved), vehicle; no security.
RuntimeConfig runtime_config(const Profile& p, const std::string& participant_name);

// A node's whole main: the common options of quad-<component> (usage:
// what it reads and publishes), the node, and `body(node)` under
// run_guarded: it sets up, runs its loop and returns the exit code.
int run_node(int argc, char** argv, const char* component, const char* usage, const std::function<int(Node&)>& body);

// Logs why a profile cannot configure a stage; the exit code (2).
int bad_profile(const std::exception& e);

// A Component's run for a component with a stage: the stage is configured
// from the node's profile (std::invalid_argument: exit 2) and handed to Fly
// with that profile; Fly returns when its loop ends, and the node is
// finished here.
template <typename Stage, int (*Fly)(Node&, Stage&, const Profile&)> int run_stage(Node& node) {
  Stage stage;
  try {
    stage.configure(node.profile());
  } catch (const std::invalid_argument& e) {
    return bad_profile(e);
  }
  const int rc = Fly(node, stage, node.profile());
  if (node.started()) node.finish();  // the flight's health and summary
  return rc;
}

// quad-<component>'s main: the component alone in its process.
inline int run_component(int argc, char** argv, const Component& c) { return run_node(argc, argv, c.name, c.usage, c.run); }

// The place release_us after the plant's release (runtime.chain_phase_us into
// the period) [ns; a loop or the probe reduces it to its own period].
inline int64_t after_plant_release_ns(const Profile& p, int release_us) {
  return static_cast<int64_t>(p.runtime.chain_phase_us + release_us) * 1000;
}

// runtime.trigger=phased: the loop's ticks at release_us after the plant's
// in every period (PeriodicLoop::set_release_offset); else nothing.
inline void release_phased(PeriodicLoop& loop, const Profile& p, int release_us) {
  if (p.runtime.trigger == "phased") loop.set_release_offset(after_plant_release_ns(p, release_us));
}

// A slower loop's waits before each release (position, trajectory): it
// sleeps to spin_us before the release and spins the rest
// (PeriodicLoop::set_spin_lead; docs/realtime.md#spin-lead), and from wake_us before
// it waits for its input and spins from its arrival (set_input_wake; docs/realtime.md#input-wake). Logs each that is on once, naming the profile key
// runtime.<component>_spin_us / _input_wake_us. 0: off, nothing logged.
void apply_release_waits(PeriodicLoop& loop, int spin_us, int wake_us, const char* component);

// Paces a 1 kHz chain component (runtime.trigger): "input" processes every
// sample of its primary input in arrival order as it comes; "phased" every
// sample that arrived since its last release, at each release, and a late one
// on its arrival; "timer" the newest one on each tick of the loop.
template <typename T, typename Process>
void run_chain(PeriodicLoop& loop, const std::string& trigger, Reader<T>& primary, Process&& process) {
  if (trigger == "timer") {  // the newest sample again when none is fresh
    T latest;
    loop.run(g_stop, [&](int64_t) { if (primary.latest(latest)) process(latest); });
    return;
  }
  primary.enable_queue(256);
  auto wait = [&](int64_t until_ns) { return primary.wait_fresh(until_ns); };
  auto process_queued = [&](int64_t) { return static_cast<int>(primary.drain([&](const T& s, int64_t) { process(s); })); };
  if (trigger == "input") {
    loop.run_triggered(g_stop, wait, process_queued);
  } else {
    // phased: every sample that arrived since the last release, in order; none
    // at all (a dead input) is silence downstream, as with "input"; one that
    // comes after the release is taken on arrival (until a tenth of a period
    // before the next release), so a late hop adds its lateness, not a period:
    // with the wait quantised to releases, a 2.6 ms gap upstream became a
    // 3.03 ms one at the plant, a deadline miss no machine stall explained.
    loop.run_released(g_stop, loop.period_ns() / 10, wait, process_queued);
  }
}

// How a consumer at consumer_hz reads a 1 kHz stream (runtime.decimate): the
// samples of every N-th plant tick, N = plant_hz / consumer_hz when that is a
// whole number > 1 and the chain is not timer-triggered, `phase_ticks` into each
// group (reduced mod N); else every sample.
inline ReaderOptions decimated_for(const Profile& p, double consumer_hz, int phase_ticks) {
  ReaderOptions o;
  const double ratio = p.rates.plant_hz / consumer_hz;
  const long every = std::lround(ratio);
  if (!p.runtime.decimate || p.runtime.trigger == "timer" || every < 2 || std::fabs(ratio - every) > 1e-9) return o;
  o.take_every = static_cast<int>(every);
  o.tick_us = std::llround(1e6 / p.rates.plant_hz);
  o.phase = static_cast<int>(phase_ticks % every);  // the profile keeps it >= 0
  return o;
}

// A slower consumer's loop (position, trajectory). On its decimated input:
// with runtime.trigger=phased, on its own timer, released just after where its
// sample arrives on this host's clock (learned from the arrivals, a window at
// a time: common/release_aligner.hpp), a later sample taken on arrival; else
// a step on each arrival. Reading every sample (decimation off), a step on
// each tick of its own timer. tick returns the fresh samples it stepped on.
template <typename T, typename Tick>
void run_on_input_or_timer(PeriodicLoop& loop, const Profile& p, const ReaderOptions& input, Reader<T>& reader,
                           Tick&& tick) {
  const std::string& trigger = p.runtime.trigger;
  auto wait = [&](int64_t until_ns) { return reader.wait_fresh(until_ns); };
  if (input.take_every <= 1) {
    loop.run(g_stop, tick);
  } else if (trigger != "phased") {
    loop.run_triggered(g_stop, wait, tick);
  } else {
    ReleaseAligner aligner(loop.period_ns(), 100, 0.95, int64_t{p.runtime.release_margin_us} * 1000);
    const int64_t silent_ns = loop.input_fallback_ns();
    // Until the first sample, run_triggered's fallback ticks (the control
    // link, the status); that sample places the first release.
    while (!g_stop.load(std::memory_order_relaxed) && !reader.wait_fresh(monotonic_ns() + silent_ns)) tick(monotonic_ns());
    aligner.add(reader.last_arrival_ns());
    loop.set_release_offset(aligner.offset_ns());
    loop.run_released(g_stop, loop.period_ns() / 10, wait, [&](int64_t now) {
      // A release before its sample does nothing (run_released then takes the
      // sample on arrival), but after the fallback time of silence it ticks
      // without one, as run_triggered does.
      if (!reader.has_fresh() && now - reader.last_arrival_ns() < silent_ns) return 0;
      const int stepped = tick(now);
      if (stepped > 0 && aligner.add(reader.last_arrival_ns())) loop.retime(aligner.offset_ns());
      return stepped;
    });
  }
}

// runtime.lockstep: a tick per sample of `reader` that arrives, and the
// loop's fallback ticks through a silence (the tick tells them apart by
// freshness); no timer of its own.
template <typename T, typename Tick>
void run_on_each_input(PeriodicLoop& loop, Reader<T>& reader, Tick&& tick) {
  loop.run_triggered(g_stop, [&](int64_t until_ns) { return reader.wait_fresh(until_ns); }, tick);
}

// A reader's silence up to now, explained by the machine when the probe saw
// it stalled for all of it but the topic's deadline (docs/timing.md#attribution).
template <typename T> class MachineSilence final : public SilenceCause {
 public:
  explicit MachineSilence(const Reader<T>& reader) : reader_(reader) {}
  bool machine_stall_ms(double* stall_ms) const override {
    const int64_t last_ns = reader_.last_arrival_ns(), now_ns = monotonic_ns();
    if (last_ns <= 0 || !process_stall_log().machine_caused(last_ns, now_ns, now_ns - last_ns - reader_.deadline_ns()))
      return false;
    *stall_ms = process_stall_log().stalled_ns(last_ns, now_ns) * 1e-6;
    return true;
  }

 private:
  const Reader<T>& reader_;
};

// Every n-th call of a loop at loop_hz returns true, for an output at out_hz
// (at most the loop rate).
class RateDivider {
 public:
  RateDivider(double loop_hz, double out_hz)
      : every_(std::max<long>(1, std::lround(loop_hz / std::max(out_hz, 1e-9)))), count_(every_ - 1) {}
  bool tick() {
    if (++count_ < every_) return false;
    count_ = 0;
    return true;
  }

 private:
  long every_;
  long count_;  // starts at every_ - 1: the first call fires
};

}  // namespace quad::dds
