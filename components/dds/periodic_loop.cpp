#include "periodic_loop.hpp"

#include <dirent.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "clock.hpp"
#include "common/cpu_list.hpp"

namespace quad::dds {

std::string apply_realtime(const RealtimeOptions& options) {
  if (!options.enable) return "";
  std::string warning;
  const auto add = [&](const std::string& w) { warning += (warning.empty() ? "" : "; ") + w; };
  if (options.thread_stack_kib > 0) {  // before mlockall: the threads to come get small stacks, locked whole
    pthread_attr_t attr;
    const int rc = pthread_attr_init(&attr);
    const int set = rc == 0 ? pthread_attr_setstacksize(&attr, static_cast<size_t>(options.thread_stack_kib) * 1024) : rc;
    if (set != 0 || pthread_setattr_default_np(&attr) != 0) add("runtime.thread_stack_kib: the default stack size not set");
    if (rc == 0) pthread_attr_destroy(&attr);
  }
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) add(std::string("mlockall failed (") + std::strerror(errno) + ")");
  const std::string policy = set_thread_priority(options.priority);
  if (!policy.empty()) add(policy);
  // The kernel honours the request while the file stays open: the descriptor
  // is kept for the life of the process (closed by its exit).
  static int pm_qos_fd = -1;
  if (options.wake_latency_us >= 0 && pm_qos_fd < 0) {
    const int32_t latency = options.wake_latency_us;
    const int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
    if (fd < 0 || write(fd, &latency, sizeof latency) != static_cast<ssize_t>(sizeof latency)) {
      add(std::string("/dev/cpu_dma_latency not writable (") + std::strerror(errno) +
          "): CPUs may idle in slow-wake states");
      if (fd >= 0) close(fd);
    } else {
      pm_qos_fd = fd;
    }
  }
  return warning;
}

std::string set_thread_priority(int priority) {
  sched_param sp{};
  sp.sched_priority = priority > 0 ? priority : 0;
  if (sched_setscheduler(0, priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) != 0)
    return "SCHED_FIFO " + std::to_string(priority) + " not permitted (" + std::strerror(errno) +
           "), running SCHED_OTHER";
  return "";
}

std::string apply_cpu_affinity(const std::string& spec_text, std::string* applied) {
  return apply_cpu_affinity(spec_text, applied, {});
}

std::string apply_cpu_affinity(const std::string& spec_text, std::string* applied, const std::vector<pid_t>& tids) {
  applied->clear();
  CpuSpec spec;
  std::string why;
  if (!parse_cpu_spec(spec_text, &spec, &why)) return "runtime.cpus " + why;
  if (spec.none) return "";
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0)
    return std::string("runtime.cpus: sched_getaffinity failed (") + std::strerror(errno) + "), not pinned";
  std::vector<int> chosen;
  if (spec.last) {
    for (int c = CPU_SETSIZE - 1; c >= 0; --c) if (CPU_ISSET(c, &allowed)) { chosen.push_back(c); break; }
  } else {
    for (int c : spec.cpus) if (c < CPU_SETSIZE && CPU_ISSET(c, &allowed)) chosen.push_back(c);
  }
  if (chosen.empty()) return "runtime.cpus '" + spec_text + "': none of these CPUs is available here, not pinned";
  cpu_set_t set;
  CPU_ZERO(&set);
  for (int c : chosen) {
    CPU_SET(c, &set);
    *applied += (applied->empty() ? "" : ",") + std::to_string(c);
  }
  // The threads named, or else every thread of the process (the caller among
  // them): those the DDS library has started already, and, through their
  // masks, those started later.
  int pinned_threads = 0, failed = 0, first_errno = 0;
  if (!tids.empty()) {
    for (pid_t tid : tids) {
      if (sched_setaffinity(tid, sizeof set, &set) == 0) ++pinned_threads;
      else if (!failed++) first_errno = errno;
    }
  } else if (DIR* tasks = opendir("/proc/self/task")) {
    while (dirent* e = readdir(tasks)) {
      if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
      if (sched_setaffinity(static_cast<pid_t>(std::atol(e->d_name)), sizeof set, &set) == 0) ++pinned_threads;
      else if (!failed++) first_errno = errno;
    }
    closedir(tasks);
  }
  if (pinned_threads == 0) {
    applied->clear();
    return std::string("runtime.cpus: sched_setaffinity failed (") + std::strerror(failed ? first_errno : errno) + "), not pinned";
  }
  if (failed)
    return "runtime.cpus: " + std::to_string(failed) + " thread(s) could not be pinned (" + std::strerror(first_errno) + ")";
  return "";
}

std::string set_other_threads_priority(int priority, const std::vector<pid_t>& except) {
  sched_param sp{};
  sp.sched_priority = priority > 0 ? priority : 0;
  int failed = 0, first_errno = 0;
  if (DIR* tasks = opendir("/proc/self/task")) {
    while (dirent* e = readdir(tasks)) {
      if (e->d_name[0] < '0' || e->d_name[0] > '9') continue;
      const pid_t tid = static_cast<pid_t>(std::atol(e->d_name));
      bool skip = false;
      for (pid_t x : except) skip = skip || x == tid;
      if (skip) continue;
      if (sched_setscheduler(tid, priority > 0 ? SCHED_FIFO : SCHED_OTHER, &sp) != 0 && !failed++) first_errno = errno;
    }
    closedir(tasks);
  }
  if (failed)
    return std::to_string(failed) + " thread(s) kept their priority (" + std::strerror(first_errno) + ")";
  return "";
}

namespace {
class MonotonicLoopClock final : public LoopClock {
 public:
  int64_t now_ns() override { return monotonic_ns(); }
  bool sleep_to(int64_t t_ns, const std::atomic<bool>& stop) override {
    const timespec ts = to_timespec(t_ns);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      if (stop.load(std::memory_order_relaxed)) return false;
    }
    return true;
  }
  void spin_to(int64_t t_ns) override {
    while (monotonic_ns() < t_ns) cpu_relax();
  }
};
}  // namespace

LoopClock& monotonic_loop_clock() {
  static MonotonicLoopClock clock;
  return clock;
}

void PeriodicLoop::input_seen(bool came) {
  const StarvationGuard::Change change = guard_.step(came);
  if (change == StarvationGuard::Change::kNone) return;
  sched_param sp{};
  sp.sched_priority = change == StarvationGuard::Change::kLower ? yield_priority_ : loop_priority_;
  // Fails only where real-time is not permitted, and then the loop never had its priority.
  pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (change == StarvationGuard::Change::kLower) {
    std::lock_guard<PiMutex> lock(mutex_);
    ++starved_yields_;
  }
}

void PeriodicLoop::advance(int64_t& next_ns, int64_t end_ns) {
  next_ns += period_ns_;
  if (end_ns <= next_ns) return;
  std::lock_guard<PiMutex> lock(mutex_);
  ++overruns_;
  // The tick was due at next - period: machine when the probe saw a stall covering the excess.
  if (process_stall_log().machine_caused(next_ns - period_ns_, end_ns, end_ns - next_ns)) ++overruns_machine_;
  const int64_t behind = (end_ns - next_ns) / period_ns_ + 1;
  if (behind > catch_up_) next_ns += behind * period_ns_;  // skip, keep the phase
}

void PeriodicLoop::apply_retime(int64_t& next_ns, int64_t now_ns) {
  retime_pending_ = false;
  // The shift from the due release's phase to the new offset, in [-period/2, period/2).
  int64_t shift = ((pending_offset_ns_ - next_ns % period_ns_) % period_ns_ + period_ns_) % period_ns_;
  if (shift >= period_ns_ / 2) shift -= period_ns_;
  aligned_ = true;
  offset_ns_ = pending_offset_ns_;
  const int64_t due_ns = next_ns;
  next_ns += shift;
  while (next_ns <= now_ns) next_ns += period_ns_;
  std::lock_guard<PiMutex> lock(mutex_);
  retime_shift_ns_ = next_ns - due_ns;
  if (retime_shift_ns_ != 0) ++retimes_;
}

void PeriodicLoop::record(int64_t start_ns, int64_t exec_ns, uint64_t ticks) {
  std::lock_guard<PiMutex> lock(mutex_);
  if (ticks_ == 0) first_ns_ = start_ns;
  else period_error_.add(period_error_us(start_ns, last_start_ns_, period_ns_ + retime_shift_ns_));
  retime_shift_ns_ = 0;
  exec_time_.add(exec_ns * 1e-3 / static_cast<double>(ticks));
  last_start_ns_ = start_ns;
  ticks_ += ticks;
}

LoopStats PeriodicLoop::stats() const {
  std::lock_guard<PiMutex> lock(mutex_);
  LoopStats s;
  s.period_error = period_error_.stats();
  s.exec_time = exec_time_.stats();
  s.ticks = ticks_;
  s.overruns = overruns_;
  s.overruns_machine = overruns_machine_;
  s.late = late_;
  s.retimes = retimes_;
  s.input_wakes = input_wakes_;
  s.starved_yields = starved_yields_;
  if (ticks_ > 1 && last_start_ns_ > first_ns_) s.rate_hz = (ticks_ - 1) * 1e9 / (last_start_ns_ - first_ns_);
  return s;
}

}  // namespace quad::dds
