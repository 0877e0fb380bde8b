#include "periodic_loop.hpp"

#include <sched.h>
#include <sys/mman.h>

#include <cerrno>
#include <cstring>

namespace quad::dds {

std::string apply_realtime(const RealtimeOptions& options) {
  if (!options.enable) return "";
  std::string warning;
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    warning += std::string("mlockall failed (") + std::strerror(errno) + "); ";
  sched_param sp{};
  sp.sched_priority = options.priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
    warning += std::string("SCHED_FIFO ") + std::to_string(options.priority) + " not permitted (" +
               std::strerror(errno) + "), running SCHED_OTHER";
  return warning;
}

void PeriodicLoop::record(int64_t start_ns, int64_t end_ns, uint64_t ticks) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (ticks_ == 0) first_ns_ = start_ns;
  else period_error_.add(std::abs(static_cast<double>(start_ns - last_start_ns_ - period_ns_)) * 1e-3);
  exec_time_.add((end_ns - start_ns) * 1e-3 / static_cast<double>(ticks));
  last_start_ns_ = start_ns;
  ticks_ += ticks;
}

LoopStats PeriodicLoop::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  LoopStats s;
  s.period_error = period_error_.stats();
  s.exec_time = exec_time_.stats();
  s.ticks = ticks_;
  s.overruns = overruns_;
  if (ticks_ > 1 && last_start_ns_ > first_ns_) s.rate_hz = (ticks_ - 1) * 1e9 / (last_start_ns_ - first_ns_);
  return s;
}

}  // namespace quad::dds
