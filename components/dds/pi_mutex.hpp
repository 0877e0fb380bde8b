// A priority-inheriting mutex (PTHREAD_PRIO_INHERIT) for state that a
// real-time thread shares with a less important one: a reader's slot and
// statistics (the DDS receive thread, the loop, housekeeping's health read),
// a loop's statistics, the probe's histograms. With a plain mutex, a
// housekeeping thread (FIFO 5, or SCHED_OTHER) preempted while it holds the
// lock blocks the loop and the receive thread for as long as anything above
// it keeps the CPU; here the holder runs at the waiter's priority until it
// lets go (docs/realtime.md#scheduling). Lockable: std::lock_guard, std::unique_lock,
// std::condition_variable_any. Uncontended, it costs what a plain one does
// (an atomic on the owner's tid, no system call).
#pragma once
#include <pthread.h>

#include <stdexcept>

namespace quad::dds {

class PiMutex {
 public:
  PiMutex() {
    pthread_mutexattr_t attr;
    pthread_mutexattr_init(&attr);
    const int rc = pthread_mutexattr_setprotocol(&attr, PTHREAD_PRIO_INHERIT);
    if (rc == 0) pthread_mutex_init(&mutex_, &attr);
    pthread_mutexattr_destroy(&attr);
    if (rc != 0) throw std::runtime_error("PTHREAD_PRIO_INHERIT is not supported");
  }
  ~PiMutex() { pthread_mutex_destroy(&mutex_); }
  PiMutex(const PiMutex&) = delete;
  PiMutex& operator=(const PiMutex&) = delete;
  void lock() { pthread_mutex_lock(&mutex_); }
  bool try_lock() { return pthread_mutex_trylock(&mutex_) == 0; }
  void unlock() { pthread_mutex_unlock(&mutex_); }

 private:
  mutable pthread_mutex_t mutex_;
};

}  // namespace quad::dds
