// quad-supervise: keeps one component's process running by the profile's
// restart policy (docs/fault-tolerance.md#supervisor). deploy/up.sh starts every component
// under it. No DDS here: a supervisor must not share its child's failure modes.
//
//   quad-supervise --profile FILE --component COMP --name NAME --run-dir DIR -- COMMAND ARGS...
//
// - DIR/pids/NAME.pid always names the component's current process (tests and
//   deploy/down.sh signal that pid); the supervisor's own pid is up.sh's business.
// - Every start, exit and restart is a JSON line in DIR/supervisor.jsonl; a
//   restarted child gets QUAD_RESTART="N:previous exit" in its environment and
//   reports it as an event on quad/health (so it is in summary.json and the report).
// - SIGTERM/SIGINT: forward to the child, no more restarts, exit with it.
//   SIGUSR1: no more restarts (deploy/down.sh sends it before stopping anything).
// Exit code: the last child's (128 + signal when killed), 2 on bad arguments.
#include <errno.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <deque>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "dds/clock.hpp"
#include "common/config.hpp"

namespace {

// Signals are blocked and taken with sigwaitinfo/sigtimedwait: no handler, no
// race between a check and a blocking wait.
int g_term_signal = 0;  // SIGTERM/SIGINT received (the signal)
bool g_drain = false;   // no more restarts

sigset_t handled_signals() {
  sigset_t set;
  sigemptyset(&set);
  for (int sig : {SIGTERM, SIGINT, SIGUSR1, SIGCHLD}) sigaddset(&set, sig);
  return set;
}

// Waits for a signal up to timeout_s (< 0: forever); returns it, 0 on timeout.
int take_signal(double timeout_s) {
  const sigset_t set = handled_signals();
  siginfo_t info{};
  int sig;
  if (timeout_s < 0) {
    sig = sigwaitinfo(&set, &info);
  } else {
    timespec ts{static_cast<time_t>(timeout_s), static_cast<long>((timeout_s - static_cast<time_t>(timeout_s)) * 1e9)};
    sig = sigtimedwait(&set, &info, &ts);
  }
  if (sig == SIGUSR1) g_drain = true;
  else if (sig == SIGTERM || sig == SIGINT) g_term_signal = sig;
  return sig > 0 ? sig : 0;
}

double now_s() { return 1e-9 * static_cast<double>(quad::dds::monotonic_ns()); }

double wall_s() { return 1e-9 * static_cast<double>(quad::dds::wall_ns()); }

std::string describe_status(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    return std::string("killed by signal ") + std::to_string(sig) + " (" + strsignal(sig) + ")";
  }
  return "exited with code " + std::to_string(WEXITSTATUS(status));
}

struct Supervisor {
  std::string name, component, run_dir, policy;
  quad::SupervisorParams params;
  std::vector<std::string> command;
  bool controller = false;

  void event(const char* kind, const std::string& detail, pid_t pid, int restarts) const {
    // Appended whole with O_APPEND: lines of several supervisors never interleave.
    char line[1024];
    const int n = std::snprintf(line, sizeof line,
                                "{\"wall_time\": %.3f, \"component\": \"%s\", \"event\": \"%s\", \"detail\": \"%s\", "
                                "\"pid\": %d, \"restarts\": %d}\n",
                                wall_s(), name.c_str(), kind, detail.c_str(), static_cast<int>(pid), restarts);
    const int fd = ::open((run_dir + "/supervisor.jsonl").c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      if (n > 0) (void)!::write(fd, line, static_cast<size_t>(std::min<int>(n, sizeof line - 1)));
      ::close(fd);
    }
    std::fprintf(stderr, "[supervise] %s: %s%s%s\n", name.c_str(), kind, detail.empty() ? "" : ": ", detail.c_str());
    std::fflush(stderr);
  }

  void write_pid(pid_t pid) const {
    const std::string path = run_dir + "/pids/" + name + ".pid", tmp = path + ".tmp";
    if (FILE* f = std::fopen(tmp.c_str(), "w")) {
      std::fprintf(f, "%d\n", static_cast<int>(pid));
      std::fclose(f);
      std::rename(tmp.c_str(), path.c_str());  // atomic: readers never see a half-written pid
    }
  }

  pid_t spawn(int restarts, const std::string& previous) const {
    std::vector<std::string> args = command;
    if (restarts > 0 && controller && params.rejoin == "standby") {
      args.push_back("--standby");  // rejoin below any writer alive (docs/fault-tolerance.md#supervisor)
      args.push_back("--strength");
      args.push_back("0");
    }
    const pid_t pid = fork();
    if (pid == 0) {
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      if (restarts > 0) setenv("QUAD_RESTART", (std::to_string(restarts) + ":" + previous).c_str(), 1);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      execv(argv[0], argv.data());
      std::fprintf(stderr, "[supervise] %s: cannot start %s: %s\n", name.c_str(), argv[0], std::strerror(errno));
      _exit(127);
    }
    return pid;
  }

  // Sleeps up to `seconds`; false when told to stop meanwhile.
  static bool pause(double seconds) {
    const double until = now_s() + seconds;
    while (!g_term_signal && !g_drain) {
      const double left = until - now_s();
      if (left <= 0) return true;
      take_signal(left);
    }
    return false;
  }

  int run() {
    int restarts = 0, quick_failures = 0, status = 0;
    std::deque<double> recent;  // restart times inside the window
    std::string previous;
    for (;;) {
      const pid_t pid = spawn(restarts, previous);
      if (pid < 0) {
        event("gave_up", std::string("fork failed: ") + std::strerror(errno), 0, restarts);
        return 1;
      }
      write_pid(pid);
      event(restarts == 0 ? "start" : "restart", restarts == 0 ? policy : previous, pid, restarts);
      const double started = now_s();
      bool forwarded = false;
      for (;;) {
        if (g_term_signal && !forwarded) {
          kill(pid, g_term_signal);
          forwarded = true;
        }
        const pid_t w = waitpid(pid, &status, WNOHANG);
        if (w == pid) break;
        if (w < 0) {
          event("gave_up", std::string("waitpid: ") + std::strerror(errno), pid, restarts);
          return 1;
        }
        take_signal(-1.0);  // SIGCHLD, or a stop request to forward
      }
      const double ran_s = now_s() - started;
      previous = describe_status(status);
      const int code = WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
      const bool failed = WIFSIGNALED(status) || WEXITSTATUS(status) != 0;
      char detail[256];
      std::snprintf(detail, sizeof detail, "%s after %.2f s", previous.c_str(), ran_s);
      event("exit", detail, pid, restarts);
      if (g_term_signal || g_drain) return code;  // asked to stop: never restart
      if (policy == "never" || (policy == "on-failure" && !failed)) return code;
      if (failed && WIFEXITED(status) && WEXITSTATUS(status) == 2) {
        event("gave_up", "exit code 2 (bad arguments or profile): a restart would fail the same way", pid, restarts);
        return code;
      }
      const double t = now_s();
      while (!recent.empty() && t - recent.front() > params.restart_window_s) recent.pop_front();
      if (static_cast<int>(recent.size()) >= params.restart_limit) {
        std::snprintf(detail, sizeof detail, "%d restarts within %.0f s (supervisor.restart_limit)",
                      static_cast<int>(recent.size()), params.restart_window_s);
        event("gave_up", detail, pid, restarts);
        return code;
      }
      quick_failures = ran_s >= params.stable_s ? 0 : quick_failures + 1;
      // The first restart is immediate (a controller's outage is the failsafe's
      // clock); quick failures in a row back off, doubling.
      double delay_ms = 0.0;
      if (quick_failures >= 2) {
        delay_ms = params.backoff_ms;
        for (int i = 2; i < quick_failures && delay_ms < params.backoff_max_ms; ++i) delay_ms *= 2;
        delay_ms = std::min<double>(delay_ms, params.backoff_max_ms);
      }
      if (delay_ms > 0 && !pause(1e-3 * delay_ms)) return code;
      recent.push_back(now_s());
      ++restarts;
    }
  }
};

const char* kUsage =
    "usage: quad-supervise --profile FILE --component COMP --name NAME --run-dir DIR -- COMMAND ARGS...\n"
    "  the restart policy is the profile's supervisor.policy.<COMP> (always | on-failure | never),\n"
    "  with supervisor.backoff_ms, backoff_max_ms, stable_s, restart_limit, restart_window_s, rejoin\n";

[[noreturn]] void usage(const std::string& why) { quad::cli::usage_error("quad-supervise", why, kUsage); }

}  // namespace

int main(int argc, char** argv) {
  quad::cli::standard_flags(argc, argv, "quad-supervise", kUsage);  // before "--": the child's are its own
  Supervisor s;
  std::string profile_file;
  int i = 1;
  for (; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage(("missing value for " + a).c_str());
      return argv[++i];
    };
    if (a == "--") { ++i; break; }
    if (a == "--profile") profile_file = value();
    else if (a == "--component") s.component = value();
    else if (a == "--name") s.name = value();
    else if (a == "--run-dir") s.run_dir = value();
    else usage(("unknown option '" + a + "'").c_str());
  }
  for (; i < argc; ++i) s.command.push_back(argv[i]);
  if (s.command.empty() || s.component.empty() || s.run_dir.empty() || profile_file.empty())
    usage("--profile, --component, --run-dir and a command are required");
  if (s.name.empty()) s.name = s.component;
  try {
    const quad::Profile p = quad::load_profile(profile_file, {});
    s.params = p.supervisor;
  } catch (const std::exception& e) {
    usage(e.what());
  }
  const auto it = s.params.policy.find(s.component);
  if (it == s.params.policy.end()) usage(("no supervisor.policy for component '" + s.component + "'").c_str());
  s.policy = it->second;
  s.controller = s.component == "attitude" || s.component == "position";
  const sigset_t set = handled_signals();
  sigprocmask(SIG_BLOCK, &set, nullptr);  // taken by sigwaitinfo (the child unblocks them)
  return s.run();
}
