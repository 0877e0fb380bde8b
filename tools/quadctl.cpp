// quadctl: operator commands for a running stack.
//   quadctl status [--seconds S]             every component's rate, timing, deadlines, active laws
//   quadctl swap attitude|position LAW [--form F] [--set gain=value]... [--instance NAME]
//   quadctl set attitude|position gain=value...   (gains only)
//   quadctl promote INSTANCE [--strength N]   make a controller instance the owner
//   quadctl trajectory hold|mission          stop the mission where it is, or resume it
//   quadctl replay pause|resume|step [N]|seek SIM_TIME|rate X   control a running quad-replay
//   quadctl inject nan|range|zero [--strength N] [--seconds S]   fault injection: a stronger
//                                             actuator_cmd writer (nan, range: the plant must reject
//                                             them; zero: valid and fatal, what security must stop)
// Common: --domain N (or $QUAD_DOMAIN_ID), --qos FILE, --secure [--security-dir DIR] [--identity NAME].
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.hpp"
#include "common/law_table.hpp"
#include "dds/periodic_loop.hpp"
#include "dds/runtime.hpp"

using namespace quad;
using namespace quad::dds;

namespace {

const char* kUsage =
    "usage: quadctl status [--seconds S] [--json]\n"
    "       quadctl swap attitude|position LAW [--form paper|practical] [--set gain=value]... [--instance NAME]\n"
    "       quadctl set attitude|position gain=value... [--instance NAME]\n"
    "       quadctl promote INSTANCE [--strength N] [--controller attitude|position]\n"
    "       quadctl trajectory hold|mission   (hold: the reference rests where it is; mission: resumed from there)\n"
    "       quadctl replay pause|resume|step [N]|seek SIM_TIME|rate X   (a running quad-replay)\n"
    "       quadctl inject nan|range|zero [--strength N (default 1000)] [--seconds S (default 2)] [--readers N]\n"
    "         fault injection: publishes actuator_cmd at 1 kHz with non-finite (nan), out-of-range\n"
    "         (range: 10000 rad/s) or zero rotor speeds, as instance 'inject', stronger than the\n"
    "         controllers, and counts the true_state samples it can read meanwhile; it starts once\n"
    "         its readers stop matching for 0.5 s, or with --readers N once N match (at most 10 s)\n"
    "options: --domain N (default $QUAD_DOMAIN_ID or 0), --qos FILE, --timeout S (default 3)\n"
    "         --vehicle NAME: a fleet's vehicle (its topics under quad/NAME/; docs/fleet.md)\n"
    "         --secure: DDS-Security with the identity --identity NAME (default quadctl; a fleet's\n"
    "         vehicle: NAME.quadctl) from\n"
    "         --security-dir DIR (default $QUAD_SECURITY_DIR or runs/security; deploy/security/make_certs.sh)\n"
    "exit codes: 0 ok, 1 rejected or no answer, 2 bad arguments\n";

[[noreturn]] void usage_error(const std::string& m) { cli::usage_error("quadctl", m, kUsage); }

void sleep_s(double s) { std::this_thread::sleep_for(std::chrono::duration<double>(s)); }

// Deletes the DDS entities of endpoints before they go out of scope (their
// listeners must not outlive them), whatever path the function returns by.
template <typename A, typename B> struct EndpointGuard {
  Runtime& rt; std::unique_ptr<A>& a; std::unique_ptr<B>& b;
  ~EndpointGuard() { rt.destroy(a); rt.destroy(b); }
};

int status(Runtime& rt, double seconds, bool json) {
  auto health = rt.make_reader<Health>(topics::kHealth);
  auto status = rt.make_reader<ControlStatus>(topics::kControlStatus);
  EndpointGuard<Reader<Health>, Reader<ControlStatus>> guard{rt, health, status};
  // Queues, not the newest-sample slot: components publish health in phase,
  // a slot would keep only the last of two samples arriving together.
  health->enable_queue(512);
  status->enable_queue(512);
  std::map<std::string, Health> by_instance;
  std::map<std::string, ControlStatus> laws;
  const int64_t end = monotonic_ns() + static_cast<int64_t>(seconds * 1e9);
  while (monotonic_ns() < end) {
    health->drain([&](const Health& h, int64_t) { by_instance[h.instance().to_string()] = h; });
    status->drain([&](const ControlStatus& cs, int64_t) { laws[cs.instance().to_string()] = cs; });
    sleep_s(0.01);
  }
  if (json) {
    std::printf("{\"components\": [");
    bool first = true;
    for (auto& [inst, x] : by_instance) {
      std::printf("%s{\"instance\": \"%s\", \"component\": \"%s\", \"rate_hz\": %.2f, \"period_error_us\": {\"p50\": %.1f, \"p99\": %.1f, \"max\": %.1f}, \"overruns\": %llu, \"deadline_missed\": %llu, \"deadline_missed_gap\": %llu, \"deadline_missed_gap_machine\": %llu, \"sim_time\": %.3f}",
                  first ? "" : ", ", inst.c_str(), x.component_name().c_str(), x.rate_hz(), x.period_error().p50_us(),
                  x.period_error().p99_us(), x.period_error().max_us(), static_cast<unsigned long long>(x.overruns()),
                  static_cast<unsigned long long>(x.deadline_requested_missed()),
                  static_cast<unsigned long long>(x.deadline_missed_gap()),
                  static_cast<unsigned long long>(x.deadline_missed_gap_machine()), x.hdr().sim_time());
      first = false;
    }
    std::printf("]}\n");
    return by_instance.empty() ? 1 : 0;
  }
  if (by_instance.empty()) {
    std::printf("quadctl: no component answered on domain %d within %.1f s\n", rt.domain_id(), seconds);
    return 1;
  }
  std::printf("%-14s %-10s %9s %9s %9s %9s %8s %9s %9s  %s\n", "instance", "component", "rate_Hz", "perr_p50", "perr_p99",
              "perr_max", "overrun", "dl_req", "dl_off", "law / state");
  for (auto& [inst, x] : by_instance) {
    std::string law;
    if (auto it = laws.find(inst); it != laws.end())
 law = it->second.active_law().to_string() + " (" + it->second.form().to_string() + ") strength " + std::to_string(it->second.ownership_strength()) +
            (it->second.ready() ? " ready" : " waiting");
    std::printf("%-14s %-10s %9.1f %9.0f %9.0f %9.0f %8llu %9llu %9llu  %s\n", inst.c_str(), x.component_name().c_str(),
                x.rate_hz(), x.period_error().p50_us(), x.period_error().p99_us(), x.period_error().max_us(),
                static_cast<unsigned long long>(x.overruns()), static_cast<unsigned long long>(x.deadline_requested_missed()),
                static_cast<unsigned long long>(x.deadline_offered_missed()), law.c_str());
    for (const auto& l : x.latency())
      std::printf("%-14s   latency %-38s p50 %6.0f us  p99 %6.0f us  max %7.0f us  (%llu)\n", "", l.name().c_str(), l.p50_us(),
                  l.p99_us(), l.max_us(), static_cast<unsigned long long>(l.count()));
    for (const auto& e : x.events()) std::printf("%-14s   event %s\n", "", e.c_str());
  }
  return 0;
}

// Waits until the writer has matched `wanted` readers or, with wanted 0, a
// reader and its matched count has not changed for settle_ns (every reader
// that is matching has: discovery, and under DDS-Security each pair's
// handshake, come in their own time), or until deadline_ns. Returns the
// readers matched.
template <class W>
int wait_for_readers(W& writer, int64_t deadline_ns, int64_t settle_ns, int wanted = 0) {
  int readers = writer.matched();
  int64_t settled_at = monotonic_ns() + settle_ns;
  auto done = [&] { return wanted > 0 ? readers >= wanted : readers > 0 && monotonic_ns() >= settled_at; };
  while (monotonic_ns() < deadline_ns && !done()) {
    sleep_s(0.01);
    if (writer.matched() != readers) { readers = writer.matched(); settled_at = monotonic_ns() + settle_ns; }
  }
  return writer.matched();
}

int send(Runtime& rt, ControlSelect& req, double timeout_s) {
  auto writer = rt.make_writer<ControlSelect>(topics::kControlSelect);
  auto status = rt.make_reader<ControlStatus>(topics::kControlStatus);
  status->enable_queue(512);
  EndpointGuard<Writer<ControlSelect>, Reader<ControlStatus>> guard{rt, writer, status};
  // Wait for the controllers to match (every one of them: 0.2 s without a
  // new match), then publish and wait for the confirmation.
  if (wait_for_readers(*writer, monotonic_ns() + static_cast<int64_t>(timeout_s * 1e9), 200'000'000LL) == 0) {
    std::printf("quadctl: no %s controller on domain %d\n", req.target().c_str(), rt.domain_id());
    return 1;
  }
  req.request_id(static_cast<uint32_t>(monotonic_ns() & 0x7fffffff));
  writer->publish(req, 0.0);
  const int64_t end = monotonic_ns() + static_cast<int64_t>(timeout_s * 1e9);
  int answers = 0, rejected = 0;
  int64_t first_answer_ns = 0;
  std::map<std::string, bool> seen;
  bool done = false;
  while (monotonic_ns() < end && !done) {
    status->drain([&](const ControlStatus& cs, int64_t) {
      if (cs.last_request_id() != req.request_id() || seen[cs.instance().to_string()]) return;
      seen[cs.instance().to_string()] = true;
      ++answers;
      if (!cs.last_request_ok()) ++rejected;
      std::printf("%s %s: %s\n", cs.instance().c_str(), cs.last_request_ok() ? "accepted" : "REJECTED", cs.last_result().c_str());
      if (req.instance().size() != 0) done = true;
    });
    sleep_s(0.002);
    // After the first answer, give other instances of the target 0.3 s more.
    if (answers == 1 && first_answer_ns == 0) first_answer_ns = monotonic_ns();
    if (first_answer_ns && monotonic_ns() - first_answer_ns > 300'000'000) break;
  }
  if (answers == 0) {
    std::printf("quadctl: no confirmation within %.1f s\n", timeout_s);
    return 1;
  }
  return rejected ? 1 : 0;
}

bool parse_assignment(const std::string& a, Parameter* p) {
  const auto eq = a.find('=');
  if (eq == std::string::npos || eq == 0) return false;
  char* end = nullptr;
  const std::string v = a.substr(eq + 1);
  const double value = std::strtod(v.c_str(), &end);
  if (v.empty() || *end) return false;
  p->key(a.substr(0, eq));
  p->value(value);  // NaN passes through: the controller rejects it with a reason
  return true;
}

// Fault injection: a second, stronger writer of actuator_cmd with bad rotor
// speeds. Stronger than the controllers, so the readers apply only it: every
// sample must be rejected and the failsafe must run (docs/fault-tolerance.md#failsafe).
// It also reads true_state meanwhile: what an eavesdropper gets (security tests).
int inject(Runtime& rt, const std::string& kind, long strength, double seconds, int readers_wanted) {
  std::unique_ptr<Reader<TrueState>> spy;
  try {
    spy = rt.make_reader<TrueState>(topics::kTrueState);
  } catch (const RuntimeError& e) {
    std::printf("quadctl: inject: %s\n", e.what());
  }
  auto received = [&] { return spy ? static_cast<unsigned long long>(spy->received()) : 0ULL; };
  auto writer = rt.make_writer<ActuatorCmd>(topics::kActuatorCmd, {static_cast<int>(strength)});
  // Every reader that is matching, not the first: under DDS-Security each
  // pair's handshake comes seconds apart, and a fault started at the first
  // match could miss the plant; --readers N names how many must match.
  const int64_t wait_ns = readers_wanted > 0 ? 10'000'000'000LL : 5'000'000'000LL;
  const int matched = wait_for_readers(*writer, monotonic_ns() + wait_ns, 500'000'000LL, readers_wanted);
  if (matched == 0 || matched < readers_wanted) {
    if (readers_wanted > 0)
      std::printf("quadctl: inject: %d of %d readers of %s matched within 10 s; received %llu true_state samples\n",
                  matched, readers_wanted, topics::kActuatorCmd.name, received());
    else
      std::printf("quadctl: inject: no reader of %s within 5 s; received %llu true_state samples\n",
                  topics::kActuatorCmd.name, received());
    rt.destroy(writer);
    if (spy) rt.destroy(spy);
    return 1;
  }
  ActuatorCmd cmd;
  cmd.instance("inject");
  cmd.law(kind);
  const double w = kind == "nan" ? std::nan("") : kind == "zero" ? 0.0 : 1e4;
  for (int i = 0; i < 4; ++i) cmd.rotor_speed()[i] = w;
  const int64_t start = monotonic_ns(), end = start + static_cast<int64_t>(seconds * 1e9);
  int64_t next = start;
  uint64_t sent = 0;
  while (monotonic_ns() < end) {
    writer->publish(cmd, 0.0);
    ++sent;
    next += 1'000'000;
    const timespec ts = to_timespec(next);
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  }
  std::printf("quadctl: injected %llu %s actuator_cmd samples at strength %ld over %.1f s to %d readers; "
              "received %llu true_state samples\n",
              static_cast<unsigned long long>(sent), kind.c_str(), strength, seconds, writer->matched(), received());
  rt.destroy(writer);
  if (spy) rt.destroy(spy);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  cli::standard_flags(argc, argv, "quadctl", kUsage);  // also "quadctl swap --help"
  if (argc < 2) usage_error("missing command");
  const std::string cmd = argv[1];
  if (cmd == "help") { std::fputs(kUsage, stdout); return 0; }
  std::vector<std::string> pos;
  int domain = -1;
  double seconds = 2.5, timeout = 3.0;
  bool json = false;
  std::string qos, form, instance, controller = "attitude", vehicle;
  SecurityConfig security;
  security.identity = "quadctl";
  bool identity_given = false;
  long strength = 100;
  bool strength_given = false;
  int readers_wanted = 0;
  ControlSelect req;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { if (i + 1 >= argc) usage_error(a + " needs a value"); return argv[++i]; };
    if (a == "--domain") { const std::string v = next(); char* e; domain = (int)std::strtol(v.c_str(), &e, 10); if (*e || domain < 0 || domain > 232) usage_error("--domain expects [0, 232]"); }
    else if (a == "--qos") qos = next();
    else if (a == "--vehicle") { vehicle = next(); if (const char* f = topics::vehicle_name_fault(vehicle)) usage_error("--vehicle '" + vehicle + "' " + f); }
    else if (a == "--secure") security.enabled = true;
    else if (a == "--security-dir") { security.enabled = true; security.dir = next(); }
    else if (a == "--identity") { security.enabled = true; security.identity = next(); identity_given = true; }
    else if (a == "--seconds") seconds = std::atof(next().c_str());
    else if (a == "--timeout") timeout = std::atof(next().c_str());
    else if (a == "--readers") { readers_wanted = std::atoi(next().c_str()); if (readers_wanted <= 0) usage_error("--readers must be > 0"); }
    else if (a == "--json") json = true;
    else if (a == "--form") form = next();
    else if (a == "--instance") instance = next();
    else if (a == "--controller") controller = next();
    else if (a == "--strength") { strength_given = true; strength = std::atol(next().c_str()); if (strength <= 0) usage_error("--strength must be > 0"); }
    else if (a == "--set") { Parameter p; if (!parse_assignment(next(), &p)) usage_error("--set expects gain=value"); req.parameters().push_back(p); }
    else if (!a.empty() && a[0] == '-') usage_error("unknown option '" + a + "'");
    else pos.push_back(a);
  }
  if (readers_wanted > 0 && cmd != "inject") usage_error("--readers is inject's");
  try {
    RuntimeConfig rc;
    rc.qos_file = qos;
    rc.domain_id = domain >= 0 ? domain : domain_id_from_env(0);
    rc.participant_name = "quadctl";
    rc.participant_profile = "quad_participant_tool";  // long lease, UDP only (deploy/qos/quad_qos.xml)
    rc.security = security;
    if (!identity_given) rc.security.identity = vehicle_identity(vehicle, security.identity);  // a fleet's: <vehicle>.quadctl
    rc.vehicle = vehicle;
    if (cmd == "status") {
      if (!pos.empty()) usage_error("status takes no arguments");
      Runtime rt(rc);
      return status(rt, seconds, json);
    }
    if (cmd == "swap" || cmd == "set") {
      if (pos.empty()) usage_error(cmd + ": which controller? (attitude or position)");
      if (pos[0] != "attitude" && pos[0] != "position") {
        std::printf("quadctl: REJECTED: no component '%s' (attitude or position)\n", pos[0].c_str());
        return 1;
      }
      req.target(pos[0]);
      size_t first_gain = 1;
      if (cmd == "swap") {
        if (pos.size() < 2) usage_error("swap: which law? (" + law_names_text() + ")");
        req.law(pos[1]);
        first_gain = 2;
      }
      for (size_t k = first_gain; k < pos.size(); ++k) {
        Parameter p;
        if (!parse_assignment(pos[k], &p)) usage_error("expected gain=value, got '" + pos[k] + "'");
        req.parameters().push_back(p);
      }
      if (cmd == "set" && req.parameters().empty()) usage_error("set: no gain=value given");
      req.form(form);
      req.instance(instance);
      Runtime rt(rc);
      return send(rt, req, timeout);
    }
    if (cmd == "inject") {
      if (pos.size() != 1 || (pos[0] != "nan" && pos[0] != "range" && pos[0] != "zero")) usage_error("inject: nan, range or zero?");
      if (!(seconds > 0.0)) usage_error("--seconds must be > 0");
      // A steady 1 kHz writer, as a real rogue one would be: SCHED_FIFO where
      // permitted, set before the participant so its threads inherit it. A
      // jittery one keeps losing and retaking ownership on its deadline.
      const std::string w = set_thread_priority(70);
      if (!w.empty()) std::fprintf(stderr, "quadctl: inject: %s\n", w.c_str());
      Runtime rt(rc);
      return inject(rt, pos[0], strength_given ? strength : 1000, seconds, readers_wanted);
    }
    if (cmd == "replay") {
      static const std::vector<std::string> kActions = {"pause", "resume", "step", "seek", "rate"};
      if (pos.empty() || std::find(kActions.begin(), kActions.end(), pos[0]) == kActions.end())
        usage_error("replay: pause, resume, step [N], seek SIM_TIME or rate X?");
      const bool wants_value = pos[0] == "seek" || pos[0] == "rate";
      if ((wants_value && pos.size() != 2) || (pos[0] == "step" && pos.size() > 2) ||
          ((pos[0] == "pause" || pos[0] == "resume") && pos.size() != 1))
        usage_error("replay " + pos[0] + (wants_value ? ": one value" : pos[0] == "step" ? ": at most a count" : ": no value"));
      req.target("replay");
      req.law(pos[0]);
      if (pos.size() == 2) {
        char* end = nullptr;
        const double v = std::strtod(pos[1].c_str(), &end);
        if (*end || !std::isfinite(v)) usage_error("replay " + pos[0] + ": a number, got '" + pos[1] + "'");
        Parameter p;
        p.key("value");
        p.value(v);
        req.parameters().push_back(p);
      }
      req.instance("replay");
      Runtime rt(rc);
      return send(rt, req, timeout);
    }
    if (cmd == "trajectory") {
      if (pos.size() != 1 || (pos[0] != "hold" && pos[0] != "mission")) usage_error("trajectory: hold or mission?");
      req.target("trajectory");
      req.law(pos[0]);
      Runtime rt(rc);
      return send(rt, req, timeout);
    }
    if (cmd == "promote") {
      if (pos.size() != 1) usage_error("promote: which instance?");
      req.target(controller);
      req.instance(pos[0]);
      req.ownership_strength(static_cast<uint32_t>(strength));
      Runtime rt(rc);
      return send(rt, req, timeout);
    }
    usage_error("unknown command '" + cmd + "'");
  } catch (const RuntimeError& e) {
    std::fprintf(stderr, "quadctl: %s\n", e.what());
    return 2;
  }
}
