#include "node.hpp"

#include "common/cli.hpp"
#include "dds/send_timeout_shim.hpp"
#include <exception>

#include <signal.h>
#include <unistd.h>
#include <spdlog/pattern_formatter.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace quad::dds {

std::atomic<bool>& g_stop = cli::stop_flag();

namespace {

std::string node_usage(const char* node, const char* extra_usage) {
  char text[2048];
  std::snprintf(text, sizeof text,
          "usage: %s [--profile FILE] [--set key=value]... [--domain N] [--instance NAME]\n"
          "          [--strength N] [--standby] [--duration S] [--realtime]\n"
          "%s\n"
          "  --profile FILE   YAML profile (deploy/profiles/); --set overrides any key (--help-keys)\n"
          "  --domain N       DDS domain id (default: runtime.domain_id, or $QUAD_DOMAIN_ID)\n"
          "  --instance NAME  instance name in health/status (default: the component name)\n"
          "  --vehicle NAME   a fleet's vehicle: its topics under quad/NAME/ (vehicle.name; docs/fleet.md)\n"
          "  --strength N     ownership strength of exclusive outputs (controllers)\n"
          "  --standby        run as hot standby (lower strength: 1 unless --strength)\n"
          "  --duration S     stop by itself after S seconds of wall time\n"
          "  --realtime       SCHED_FIFO + mlockall (falls back with a warning)\n"
          "  --version        print the version\n"
          "SIGINT/SIGTERM stop cleanly with a timing summary. Exit codes: 0 ok, 1 runtime failure, 2 bad arguments.\n",
          node, extra_usage);
  return text;
}
}  // namespace

NodeOptions parse_node_args(int argc, char** argv, const char* node, const char* extra_usage) {
  const std::string usage = node_usage(node, extra_usage);
  cli::standard_flags(argc, argv, node, usage);
  auto usage_error = [&](const std::string& msg) { cli::usage_error(node, msg, usage); };
  NodeOptions o;
  std::vector<std::string> overrides;
  int domain = -1;
  std::string instance, strength;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) usage_error("option " + a + " needs a value");
      return argv[++i];
    };
    if (a == "--help-keys") {
      std::fputs(describe_keys().c_str(), stdout);
      std::exit(0);
    } else if (a == "--profile") o.profile_file = next();
    else if (a == "--set") overrides.push_back(next());
    else if (a == "--domain") {
      const std::string v = next();
      char* end = nullptr;
      const long d = std::strtol(v.c_str(), &end, 10);
      if (v.empty() || *end || d < 0 || d > 232) usage_error("--domain expects an integer in [0, 232], got '" + v + "'");
      domain = static_cast<int>(d);
    } else if (a == "--instance") instance = next();
    else if (a == "--vehicle") overrides.push_back("vehicle.name=" + next());
    else if (a == "--strength") strength = next();
    else if (a == "--standby") o.standby = true;
    else if (a == "--realtime") overrides.push_back("runtime.realtime=true");
    else if (a == "--duration") {
      const std::string v = next();
      char* end = nullptr;
      o.duration_s = std::strtod(v.c_str(), &end);
      if (v.empty() || *end || !(o.duration_s > 0)) usage_error("--duration expects seconds > 0, got '" + v + "'");
    } else usage_error("unknown option '" + a + "'");
  }
  try {
    o.profile = load_profile(o.profile_file, overrides);
    if (domain >= 0) o.profile.runtime.domain_id = domain;
    else o.profile.runtime.domain_id = domain_id_from_env(o.profile.runtime.domain_id);
    if (!instance.empty()) {
      if (instance.size() > 31) usage_error("--instance: at most 31 characters");
      o.profile.runtime.instance = instance;
    }
    if (!strength.empty()) set_key(o.profile, "runtime.ownership_strength", strength);
    else if (o.standby) o.profile.runtime.ownership_strength = 1;
  } catch (const ConfigError& e) {
    usage_error(e.what());
  } catch (const RuntimeError& e) {
    usage_error(e.what());
  }
  return o;
}

namespace {
// An exception escaping a library thread (Fast DDS 2.9.1 lets boost's
// "owner died" interprocess error escape its shared-memory threads when a
// writer is killed inside a lock) ends in std::terminate: say what happened
// and exit with kExitLibraryFault, so a supervisor or a test tells it from a
// crash of our own (docs/fault-tolerance.md#crash-containment).
[[noreturn]] void on_terminate() {
  const char* what = "unknown";
  try {
    if (auto e = std::current_exception()) std::rethrow_exception(e);
  } catch (const std::exception& e) {
    what = e.what();
  } catch (...) {
  }
  std::fprintf(stderr, "fatal: uncaught exception in a thread (%s): exiting with code %d\n", what, kExitLibraryFault);
  std::fflush(stderr);
  std::_Exit(kExitLibraryFault);
}
}  // namespace

void apply_release_waits(PeriodicLoop& loop, int spin_us, int wake_us, const char* component) {
  loop.set_spin_lead(int64_t{spin_us} * 1000);
  loop.set_input_wake(int64_t{wake_us} * 1000);
  if (loop.spin_lead_ns() > 0) {
    spdlog::info("loop: sleeps to {} us before each release, spins the rest (runtime.{}_spin_us)",
                 loop.spin_lead_ns() / 1000, component);
  }
  if (loop.input_wake_ns() > 0) {
    spdlog::info("loop: waits for its input from {} us before each release, spins from its arrival (runtime.{}_input_wake_us)",
                 loop.input_wake_ns() / 1000, component);
  }
}

int run_guarded(const std::function<int()>& body) {
  std::set_terminate(on_terminate);
  try {
    return body();
  } catch (const RuntimeError& e) {  // bad QoS file, profile name, domain: bad input
    spdlog::error("{}", e.what());
    return 2;
  } catch (const ConfigError& e) {
    spdlog::error("{}", e.what());
    return 2;
  } catch (const std::exception& e) {
    spdlog::error("{}", e.what());
    return 1;
  }
}

std::thread vehicle_component_thread(const std::string& name, std::function<int()> body, int* exit_code,
                                     std::function<void()> done) {
  return std::thread([name, body = std::move(body), exit_code, done = std::move(done)] {
    set_thread_log_name(name);
    *exit_code = run_guarded(body);
    if (done) done();
    if (*exit_code != 0) {
      spdlog::error("ended with exit code {}: stopping the vehicle", *exit_code);
      g_stop.store(true);
    }
  });
}

namespace {
thread_local std::string t_log_name;
std::string g_process_log_name;  // a thread without a name of its own (the library's)

class ThreadLogName final : public spdlog::custom_flag_formatter {
 public:
  void format(const spdlog::details::log_msg&, const std::tm&, spdlog::memory_buf_t& dest) override {
    const std::string& name = t_log_name.empty() ? g_process_log_name : t_log_name;
    dest.append(name.data(), name.data() + name.size());
  }
  std::unique_ptr<custom_flag_formatter> clone() const override { return spdlog::details::make_unique<ThreadLogName>(); }
};
}  // namespace

void set_thread_log_name(const std::string& name) { t_log_name = name; }

void use_thread_log_names(const std::string& process_name) {
  g_process_log_name = process_name;
  auto formatter = std::make_unique<spdlog::pattern_formatter>();
  formatter->add_flag<ThreadLogName>('*').set_pattern("[%H:%M:%S.%e] [%*] [%l] %v");
  spdlog::set_formatter(std::move(formatter));
}

int run_node(int argc, char** argv, const char* component, const char* usage, const std::function<int(Node&)>& body) {
  const std::string name = std::string("quad-") + component;
  const NodeOptions options = parse_node_args(argc, argv, name.c_str(), usage);
  return run_guarded([&]() -> int {
    Node node(component, options);
    return body(node);
  });
}

int bad_profile(const std::exception& e) {
  spdlog::error("{}", e.what());
  return 2;
}

void EventLog::push(double sim_time, const char* text) {
  std::lock_guard<PiMutex> lock(mutex_);
  auto& slot = ring_[total_ % kSize];
  // A longer text is cut to the slot (an event line, not data).
  if (std::snprintf(slot.data(), kLen, "t=%.3f %s", sim_time, text) < 0) slot[0] = '\0';
  ++total_;
}

void Node::report(EventOutbox& outbox) {
  double t = 0.0;
  outbox.drain([&](const StageEvent& e) {
    t = e.sim_time;
    if (e.notice) spdlog::info("{}", e.text);
    else events_.push(e.sim_time, e.text);
  });
  if (const uint64_t lost = outbox.take_dropped()) {
    char text[64];
    std::snprintf(text, sizeof text, "%llu more events of one tick not kept", static_cast<unsigned long long>(lost));
    events_.push(t, text);
  }
}

std::vector<std::string> EventLog::recent() const {
  std::lock_guard<PiMutex> lock(mutex_);
  std::vector<std::string> out;
  const uint64_t n = std::min<uint64_t>(total_, kSize);
  for (uint64_t i = total_ - n; i < total_; ++i) out.emplace_back(ring_[i % kSize].data());
  return out;
}

RuntimeConfig runtime_config(const Profile& p, const std::string& participant_name) {
  RuntimeConfig rc;
  rc.qos_file = p.runtime.qos_file;
  rc.participant_profile = p.runtime.participant_profile;
  rc.domain_id = p.runtime.domain_id;
  rc.participant_name = participant_name;
  rc.vehicle = p.vehicle.name;
  return rc;
}

Node::Node(const char* component, const NodeOptions& options)
    : component_(component), instance_(options.profile.runtime.instance.empty() ? component : options.profile.runtime.instance),
      options_(options), created_ns_(monotonic_ns()) {
  cli::stop_on_signals();
  spdlog::set_pattern("[%H:%M:%S.%e] [" + instance_ + "] [%l] %v");
  RuntimeConfig rc = runtime_config(options.profile, instance_);
  rc.security = security_config();
  // Thread roles (docs/realtime.md#scheduling): this thread takes the DDS priority
  // before the participant exists, so every thread Fast DDS starts (event,
  // UDP receive) inherits it; start() gives the loop (this thread) and
  // housekeeping their own.
  const RuntimeParams& rp = options.profile.runtime;
  priorities_ = thread_priorities(rp);
  if (rp.security_enabled && rp.realtime)
    spdlog::info("DDS-Security: loop, DDS and housekeeping threads at one priority ({}; docs/security.md)",
                 priorities_.dds == 0 ? std::string("SCHED_OTHER but the loop") : "FIFO " + std::to_string(priorities_.dds));
  // Started again by quad-supervise (tools/supervise.cpp): "N:how the previous run ended".
  if (const char* restart = std::getenv("QUAD_RESTART")) {
    restarted_ = true;
    const std::string r = restart;
    const auto colon = r.find(':');
    restart_note_ = "restart #" + r.substr(0, colon) + " by the supervisor (" +
                    (colon == std::string::npos ? std::string("?") : r.substr(colon + 1)) + ")";
    spdlog::warn("{}", restart_note_);
    // The stack is flying: this process's start-up stays on its own CPUs from
    // the first thread on (unpinned, its participant and discovery ran on the
    // chain's CPU at the chain's DDS priority).
    pin_to_cpus();
    pinned_ = true;
    // Beside a live partner it is not on the recovery path (runtime.standby_pair).
    quiet_start_ = options_.standby && rp.standby_pair && rp.realtime && !rp.security_enabled &&
                   priorities_.dds > 0 && rp.rejoin_dds_priority < priorities_.dds;
    if (quiet_start_)
      spdlog::info("rejoining beside a partner: DDS threads at FIFO {} until the inputs are live, then {}",
                   rp.rejoin_dds_priority, priorities_.dds);
  }
  const std::string warning =
      apply_realtime({rp.realtime, quiet_start_ ? rp.rejoin_dds_priority : priorities_.dds, rp.wake_latency_us,
                      rp.thread_stack_kib});
  if (!warning.empty()) spdlog::warn("{}", warning);
  runtime_ = std::make_shared<Runtime>(rc);
  health_writer_ = runtime_->make_writer<::quad::Health>(topics::kHealth);
  spdlog::info("domain {}, QoS {}", runtime_->domain_id(), runtime_->qos_file());
  start_ns_ = monotonic_ns();
}

Node::Node(const char* component, const NodeOptions& options, std::shared_ptr<Runtime> shared)
    : component_(component), instance_(options.profile.runtime.instance.empty() ? component : options.profile.runtime.instance),
      options_(options), priorities_(thread_priorities(options.profile.runtime)), runtime_(std::move(shared)),
      shared_(true), created_ns_(monotonic_ns()) {
  restarted_ = std::getenv("QUAD_RESTART") != nullptr;  // the vehicle process's restart (its own note)
  health_writer_ = runtime_->make_writer<::quad::Health>(topics::kHealth);
  start_ns_ = monotonic_ns();
}

ThreadPriorities thread_priorities(const RuntimeParams& rp) {
  ThreadPriorities p{rp.rt_priority, rp.dds_priority, rp.housekeeping_priority};
  if (rp.security_enabled) {
    p.dds = rp.dds_priority == 0 ? 0 : rp.rt_priority;
    p.housekeeping = p.dds;
  }
  return p;
}

SecurityConfig security_config(const Profile& p, const std::string& row) {
  const RuntimeParams& rp = p.runtime;
  SecurityConfig sc;
  sc.enabled = rp.security_enabled;
  sc.dir = rp.security_dir;
  sc.identity = rp.security_identity.empty() ? vehicle_identity(p.vehicle.name, row) : rp.security_identity;
  sc.log_dir = rp.security_log_dir;
  return sc;
}

SecurityConfig Node::security_config() const { return dds::security_config(options_.profile, instance_); }

Node::~Node() {
  if (housekeeping_.joinable()) {
    housekeeping_stop_ = true;
    housekeeping_.join();
  }
}

bool Node::stop_requested() const {
  if (g_stop.load(std::memory_order_relaxed)) return true;
  return options_.duration_s > 0 && (monotonic_ns() - start_ns_) * 1e-9 >= options_.duration_s;
}

void Node::start() {
  const RuntimeParams& rp = options_.profile.runtime;
  loop_tid_ = static_cast<pid_t>(gettid());
  housekeeping_ = std::thread([this, realtime = rp.realtime, prio = priorities_.housekeeping, log_name = t_log_name] {
    set_thread_log_name(log_name);
    // Logging and health never compete with the loop or the DDS delivery threads.
    if (realtime) {
      const std::string w = set_thread_priority(prio);
      if (!w.empty()) spdlog::warn("housekeeping: {}", w);
    }
    housekeeping();
  });
  if (rp.realtime) {  // the loop runs on this thread from here on
    const std::string w = set_thread_priority(priorities_.loop);
    if (!w.empty()) spdlog::warn("loop: {}", w);
    // Its receive threads' priority is where it gives way when they starve (docs/realtime.md#starved-inputs).
    if (loop_ && w.empty())
      loop_->set_starvation_yield(priorities_.loop, priorities_.dds, rp.starved_after_releases, rp.starved_recover_releases);
  }
}

void Node::pin_to_cpus() {
  std::string pinned;
  const RuntimeParams& rp = options_.profile.runtime;
  // A standby runs where placement.standby says, when it says (docs/realtime.md#scheduling).
  auto placed = rp.placement.find("standby");
  if (!options_.standby || placed == rp.placement.end() || placed->second.empty()) placed = rp.placement.find(component_);
  const std::string& cpus = placed != rp.placement.end() && !placed->second.empty() ? placed->second : rp.cpus;
  // On a vehicle process's participant, its own threads only: the library's,
  // shared by every component, stay where the kernel puts them (docs/fleet.md#one-process-per-vehicle).
  const std::string warning = shared_ ? apply_cpu_affinity(cpus, &pinned, {loop_tid_, static_cast<pid_t>(gettid())})
                                      : apply_cpu_affinity(cpus, &pinned);
  if (!warning.empty()) spdlog::warn("{}", warning);
  if (!pinned.empty()) spdlog::info("pinned to CPU {}", pinned);
}

void Node::housekeeping() {
  const int64_t period = static_cast<int64_t>(1e9 / options_.profile.rates.health_hz);
  int64_t next = monotonic_ns() + period;
  std::vector<uint64_t> last_missed(inputs_.size(), 0);
  uint64_t last_events = 0, status_ticks = 0;
  // runtime.cpus is applied once every input has delivered (or after 3 s; a
  // restart is pinned before its participant, in the constructor):
  // start-up of all processes at once (participants, discovery, matching,
  // shared-memory segments) squeezed onto one CPU stalled every loop for ~1 s.
  bool live = false;  // for runtime.cpus=none pinning is a no-op
  const int64_t pin_by_ns = monotonic_ns() + 3'000'000'000LL;
  while (!housekeeping_stop_.load()) {
    const timespec ts = to_timespec(next);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    next += period;
    if (stop_requested()) g_stop.store(true);  // --duration elapsed
    if (!process_stall_log().attached())  // the probe may start after this node
      process_stall_log().open_readonly(StallLog::path_for_domain(runtime_->domain_id()));
    if (!live) {
      bool inputs_live = true;
      for (const auto& in : inputs_) inputs_live = inputs_live && in.received() > 0;
      if (inputs_live || monotonic_ns() >= pin_by_ns) {
        if (!pinned_) pin_to_cpus();  // a restart is pinned from its start
        pinned_ = live = true;
        if (quiet_start_) {  // the library's threads to their role (the loop and this one have theirs)
          const std::string w = set_other_threads_priority(priorities_.dds, {getpid(), static_cast<pid_t>(gettid())});
          if (!w.empty()) spdlog::warn("DDS threads: {}", w);
          else spdlog::info("inputs live: DDS threads at FIFO {}", priorities_.dds);
        }
        // The gap check starts 1 s after the placement: start-up (every process
        // matching at once, threads moving CPU) is not the flight's deadline contract.
        const int64_t from = monotonic_ns() + 1'000'000'000LL;
        for (auto& in : inputs_) in.check_gaps_from(from);
      }
    }
    for (size_t i = 0; i < inputs_.size(); ++i) {  // our gap check: every input, once per gap
      const uint64_t m = inputs_[i].gap_missed();
      if (m > last_missed[i] && inputs_[i].received() > 0)
        spdlog::warn("deadline missed on {}: {} (total {}, {} of them machine)", inputs_[i].topic, m - last_missed[i], m,
                     inputs_[i].gap_missed_machine());
      last_missed[i] = m;
    }
    if (events_.total() > last_events) {
      const auto ev = events_.recent();
      const uint64_t fresh = std::min<uint64_t>(events_.total() - last_events, ev.size());
      for (size_t i = ev.size() - fresh; i < ev.size(); ++i) spdlog::info("event: {}", ev[i]);
      last_events = events_.total();
    }
    publish_health();
    if (status_line_ && ++status_ticks % static_cast<uint64_t>(std::max(1.0, options_.profile.rates.health_hz)) == 0)
      spdlog::info("{}", status_line_());
  }
}

namespace {
void fill_stats(::quad::LatencyStats& dst, const char* name, const HistogramStats& s) {
  dst.name(name);
  dst.count(s.count);
  dst.mean_us(s.mean_us);
  dst.p50_us(s.p50_us);
  dst.p90_us(s.p90_us);
  dst.p99_us(s.p99_us);
  dst.p999_us(s.p999_us);
  dst.max_us(s.max_us);
}
}  // namespace

void Node::publish_health() {
  ::quad::Health& h = health_msg_;
  h.component_name(component_);
  h.instance(instance_);
  if (loop_) {
    const LoopStats ls = loop_->stats();
    h.rate_hz(ls.rate_hz);
    fill_stats(h.period_error(), "period_error", ls.period_error);
    fill_stats(h.exec_time(), "exec_time", ls.exec_time);
    h.overruns(ls.overruns);
    h.overruns_machine(ls.overruns_machine);
    h.late_inputs(ls.late);
    h.release_retimes(ls.retimes);
  }
  uint64_t requested = 0, offered = 0;
  // Per input, the monitor of record: Fast DDS's count where it watches the
  // deadline, else our gap check's (the 1 kHz streams, docs/timing.md#deadlines).
  for (auto& in : inputs_) requested += in.dds_deadline ? in.deadline_missed() : in.gap_missed();
  for (auto& fn : offered_) offered += fn();
  h.deadline_requested_missed(requested);
  h.deadline_offered_missed(offered);
  h.latency().clear();
  for (auto& in : inputs_) {
    if (h.latency().size() >= 12) break;
    ::quad::LatencyStats s;
    fill_stats(s, in.topic, in.latency());
    h.latency().push_back(s);
  }
  for (auto& [name, fn] : measures_) {
    if (h.latency().size() >= 12) break;
    ::quad::LatencyStats s;
    fill_stats(s, name, fn());
    h.latency().push_back(s);
  }
  if (!restart_note_.empty() && sim_time_.load(std::memory_order_relaxed) > 0.0) {
    const double sim = sim_time_.load(std::memory_order_relaxed);
    events_.push(sim, restart_note_.c_str());
    // Where a restart's time goes: the participant, then discovery and matching
    // until every input has a sample (the node steps at once then).
    char text[96];
    std::snprintf(text, sizeof text, "restarted: participant %.1f ms, inputs complete %.1f ms after start",
                  (start_ns_ - created_ns_) * 1e-6, (first_step_ns_.load(std::memory_order_relaxed) - created_ns_) * 1e-6);
    events_.push(sim, text);
    restart_note_.clear();
  }
  h.events().clear();
  for (const auto& e : events_.recent()) h.events().push_back(e.substr(0, 95));
  h.inputs().clear();
  for (auto& in : inputs_) {
    if (h.inputs().size() >= 12) break;
    ::quad::InputHealth r;
    const HistogramStats g = in.gaps();
    r.topic(in.topic);
    r.deadline_us(in.deadline_us);
    r.gap_p99_us(g.p99_us);
    r.gap_max_us(g.max_us);
    r.deadline_missed_gap(in.gap_missed());
    r.deadline_missed_dds(in.deadline_missed());
    r.dds_deadline(in.dds_deadline);
    r.rejected(in.rejected ? static_cast<long long>(in.rejected()) : -1);
    r.deadline_missed_gap_machine(in.gap_missed_machine());
    r.excess_ms_software(in.excess_software_ns() * 1e-6);
    r.excess_ms_machine(in.excess_machine_ns() * 1e-6);
    h.inputs().push_back(r);
  }
  uint64_t gap_missed = 0, gap_missed_machine = 0;
  int64_t excess_sw = 0, excess_machine = 0;
  for (auto& in : inputs_) {
    gap_missed += in.gap_missed();
    gap_missed_machine += in.gap_missed_machine();
    excess_sw += in.excess_software_ns();
    excess_machine += in.excess_machine_ns();
  }
  h.deadline_missed_gap(gap_missed);
  h.deadline_missed_gap_machine(gap_missed_machine);
  h.excess_ms_software(excess_sw * 1e-6);
  h.excess_ms_machine(excess_machine * 1e-6);
  health_writer_->publish(h, sim_time_.load(std::memory_order_relaxed));
}

std::string Node::summary() const {
  char buf[512];
  std::string out;
  if (loop_) {
    const LoopStats ls = loop_->stats();
    std::snprintf(buf, sizeof buf,
                  "timing: %llu ticks at %.1f Hz, period error p50 %.0f us p99 %.0f us max %.0f us, exec p99 %.0f us, overruns %llu, late inputs %llu, retimes %llu",
                  static_cast<unsigned long long>(ls.ticks), ls.rate_hz, ls.period_error.p50_us, ls.period_error.p99_us,
                  ls.period_error.max_us, ls.exec_time.p99_us, static_cast<unsigned long long>(ls.overruns),
                  static_cast<unsigned long long>(ls.late), static_cast<unsigned long long>(ls.retimes));
    out += buf;
    if (loop_->input_wake_ns() > 0) {
      std::snprintf(buf, sizeof buf, ", input wakes %llu", static_cast<unsigned long long>(ls.input_wakes));
      out += buf;
    }
    std::snprintf(buf, sizeof buf, ", yielded to starved inputs %llu", static_cast<unsigned long long>(ls.starved_yields));
    out += buf;
  }
  // Datagrams' redundant send timeouts answered in user space (send_timeout_shim.hpp).
  std::snprintf(buf, sizeof buf, "%ssend timeouts refused without a kernel entry: %llu", out.empty() ? "" : "\n  ",
                static_cast<unsigned long long>(send_timeouts_refused()));
  out += buf;
  for (const auto& in : inputs_) {
    const HistogramStats s = in.latency();
    const HistogramStats g = in.gaps();
    std::snprintf(buf, sizeof buf,
                  "\n  input %s: %llu samples, latency p50 %.0f us p99 %.0f us max %.0f us, gap p99 %.0f us max %.0f us, "
                  "deadline (%.0f us) missed %llu by our gap check (%llu machine), %llu by DDS",
                  in.topic, static_cast<unsigned long long>(s.count), s.p50_us, s.p99_us, s.max_us, g.p99_us, g.max_us,
                  in.deadline_us, static_cast<unsigned long long>(in.gap_missed()),
                  static_cast<unsigned long long>(in.gap_missed_machine()),
                  static_cast<unsigned long long>(in.deadline_missed()));
    out += buf;
    if (in.rejected) {
      std::snprintf(buf, sizeof buf, ", rejected %llu", static_cast<unsigned long long>(in.rejected()));
      out += buf;
    }
    // When the software misses happened (wall clock, as the log's stamps):
    // to find them in a recording or a trace.
    const std::vector<GapEvent> software = in.software_gaps();
    if (!software.empty()) {
      out += "; software misses at";
      const int64_t wall_minus_mono_ns = wall_ns() - monotonic_ns();
      for (const GapEvent& e : software) {
        const int64_t wall = e.arrival_ns + wall_minus_mono_ns;
        const std::time_t secs = static_cast<std::time_t>(wall / 1000000000);
        std::tm tm{};
        localtime_r(&secs, &tm);
        std::snprintf(buf, sizeof buf, " %02d:%02d:%02d.%03d (gap %.1f ms)", tm.tm_hour, tm.tm_min, tm.tm_sec,
                      static_cast<int>(wall / 1000000 % 1000), e.gap_ns * 1e-6);
        out += buf;
      }
      const uint64_t all = in.gap_missed() - in.gap_missed_machine();
      if (all > software.size()) {
        std::snprintf(buf, sizeof buf, " and %llu more", static_cast<unsigned long long>(all - software.size()));
        out += buf;
      }
    }
  }
  for (const auto& [name, fn] : measures_) {
    const HistogramStats s = fn();
    std::snprintf(buf, sizeof buf, "\n  %s: %llu samples, p50 %.0f us p99 %.0f us max %.0f us", name,
                  static_cast<unsigned long long>(s.count), s.p50_us, s.p99_us, s.max_us);
    out += buf;
  }
  return out;
}

void Node::finish() {
  housekeeping_stop_ = true;
  if (housekeeping_.joinable()) housekeeping_.join();
  publish_health();
  spdlog::info("{}", summary());
}

}  // namespace quad::dds
