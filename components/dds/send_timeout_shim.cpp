// See send_timeout_shim.hpp: why, and what it answers.
#include "dds/send_timeout_shim.hpp"

#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

namespace {
std::atomic<uint64_t> g_refused{0};
}

namespace quad::dds {
uint64_t send_timeouts_refused() { return g_refused.load(std::memory_order_relaxed); }
}  // namespace quad::dds

// The kernel's order (net/core/sock.c, sock_set_timeout): a too short optval
// is EINVAL, then a tv_usec outside [0, 1 s) is EDOM. Those two checks are
// repeated here for the EDOM answer only; anything else, including a bad
// descriptor with a valid timeout, is the kernel's to answer.
extern "C" int setsockopt(int fd, int level, int optname, const void* optval, socklen_t optlen) {
  if (level == SOL_SOCKET && optname == SO_SNDTIMEO && optval != nullptr && optlen >= sizeof(timeval)) {
    timeval tv;
    std::memcpy(&tv, optval, sizeof tv);
    if (tv.tv_usec < 0 || tv.tv_usec >= 1'000'000) {
      g_refused.fetch_add(1, std::memory_order_relaxed);
      errno = EDOM;
      return -1;
    }
  }
  return static_cast<int>(syscall(SYS_setsockopt, fd, level, optname, optval, optlen));
}
