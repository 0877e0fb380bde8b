// What the DDS runtime tests share: a domain of the test process's own, and waits.
#pragma once
#include <fnmatch.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <sys/time.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <mutex>
#include <sstream>
#include <thread>
#include <vector>

#include <fastrtps/xmlparser/XMLProfileManager.h>

#include "dds/clock.hpp"
#include "dds/node.hpp"
#include "dds/periodic_loop.hpp"
#include "dds/pi_mutex.hpp"
#include "dds/raw_reader.hpp"
#include "dds/runtime.hpp"
#include "dds/send_timeout_shim.hpp"
#include "dds/stall_log.hpp"
#include "dds/tick_filter.hpp"

using namespace quad;
using namespace quad::dds;

namespace quad_test {
// A domain id of this test process's own (tests may run in parallel).
inline int test_domain(int offset) { return 150 + (static_cast<int>(getpid()) * 7 + offset) % 80; }

inline RuntimeConfig config(int offset) {
  RuntimeConfig rc;
  rc.domain_id = test_domain(offset);
  return rc;
}

inline void sleep_ms(int ms) { std::this_thread::sleep_for(std::chrono::milliseconds(ms)); }

template <typename Pred> bool wait_until(Pred p, int timeout_ms) {
  for (int i = 0; i < timeout_ms / 10; ++i) { if (p()) return true; sleep_ms(10); }
  return p();
}
}  // namespace quad_test
using namespace quad_test;
