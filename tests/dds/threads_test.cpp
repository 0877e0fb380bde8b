// Thread roles and priorities, the priority-inheriting mutex, the send-timeout shim.
#include "dds_test_util.hpp"

TEST_CASE("thread roles: a quiet start raises every other thread, not the ones excepted", "[fifo]") {
  // The rejoin of a restarted standby (docs/fault-tolerance.md#supervisor): its library's
  // threads start low and are raised once its inputs are live.
  std::atomic<pid_t> worker_tid{0};
  std::atomic<bool> done{false};
  std::thread worker([&] {
    worker_tid = static_cast<pid_t>(gettid());
    while (!done) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  });
  while (worker_tid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const pid_t self = static_cast<pid_t>(gettid());
  const std::string w = set_other_threads_priority(1, {self});
  CHECK(w.empty());
  CHECK(sched_getscheduler(worker_tid) == SCHED_FIFO);
  CHECK(sched_getscheduler(self) == SCHED_OTHER);  // excepted: left alone
  CHECK(set_other_threads_priority(0, {self}).empty());
  CHECK(sched_getscheduler(worker_tid) == SCHED_OTHER);
  done = true;
  worker.join();
}

namespace {
// The calling thread's effective scheduling priority as the kernel uses it
// (/proc: field 18, -1 - rtprio for SCHED_FIFO; a priority-inheritance boost
// shows here, not in sched_getparam).
int effective_priority() {
  std::ifstream f("/proc/thread-self/stat");
  std::string all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  std::istringstream rest(all.substr(all.rfind(')') + 2));
  std::string field;
  for (int i = 3; i <= 18 && rest >> field; ++i) {
  }
  return std::stoi(field);
}

// A FIFO 10 thread holds the mutex while a FIFO 50 one waits for it: the
// holder's effective priority while the waiter waits, and after it let go
// (0, 0 when SCHED_FIFO is not permitted here).
template <typename Mutex>
std::pair<int, int> holder_priority_with_waiter() {
  Mutex m;
  std::atomic<int> stage{0};
  std::atomic<bool> permitted{true};
  int during = 0, after = 0;
  auto fifo = [&](int prio) {
    sched_param sp{};
    sp.sched_priority = prio;
    if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) != 0) permitted = false;
  };
  std::thread holder([&] {
    fifo(10);
    m.lock();
    stage = 1;
    while (stage.load() < 2) std::this_thread::yield();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));  // the waiter blocks meanwhile
    during = effective_priority();
    m.unlock();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    after = effective_priority();
  });
  std::thread waiter([&] {
    fifo(50);
    while (stage.load() < 1) std::this_thread::yield();
    stage = 2;
    m.lock();
    m.unlock();
  });
  holder.join();
  waiter.join();
  if (!permitted) return {0, 0};
  return {during, after};
}
}  // namespace

TEST_CASE("PiMutex: a FIFO 10 holder runs at its FIFO 50 waiter's priority until it lets go, a plain mutex does not", "[fifo]") {
  const auto [pi_during, pi_after] = holder_priority_with_waiter<PiMutex>();
  REQUIRE(pi_during != 0);  // 0: SCHED_FIFO refused
  CHECK(pi_during == -51);  // boosted to the waiter's FIFO 50
  CHECK(pi_after == -11);   // back to its own FIFO 10
  const auto [plain_during, plain_after] = holder_priority_with_waiter<std::mutex>();
  CHECK(plain_during == -11);  // the inversion PiMutex prevents
  CHECK(plain_after == -11);
}

namespace {
// SO_SNDTIMEO as the socket holds it [us].
long send_timeout_us(int fd) {
  timeval tv{};
  socklen_t len = sizeof tv;
  if (getsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, &len) != 0) return -1;
  return tv.tv_sec * 1'000'000L + tv.tv_usec;
}
}  // namespace

TEST_CASE("send timeout shim: answers the kernel's EDOM without it, passes everything else, and Fast DDS goes through it") {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  REQUIRE(fd >= 0);
  const timeval a_day{0, 86'400'000'000L};  // what Fast DDS 2.9.1 passes before each datagram here
  // The kernel itself refuses it, and leaves the socket as it was: the answer the shim must repeat.
  errno = 0;
  CHECK(syscall(SYS_setsockopt, fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, sizeof a_day) == -1);
  CHECK(errno == EDOM);
  CHECK(send_timeout_us(fd) == 0);
  const uint64_t refused_before = send_timeouts_refused();
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, sizeof a_day) == -1);
  CHECK(errno == EDOM);
  const timeval negative{0, -1};
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &negative, sizeof negative) == -1);
  CHECK(errno == EDOM);
  CHECK(send_timeouts_refused() == refused_before + 2);
  CHECK(send_timeout_us(fd) == 0);
  // A valid timeout, a short optval and another option are the kernel's.
  const timeval fifth{0, 200'000};  // whole ticks at HZ 100, 250, 300 or 1000: kept exactly
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &fifth, sizeof fifth) == 0);
  CHECK(send_timeout_us(fd) == 200'000);
  errno = 0;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &a_day, 8) == -1);
  CHECK(errno == EINVAL);
  const int bytes = 65536;
  CHECK(setsockopt(fd, SOL_SOCKET, SO_SNDBUF, &bytes, sizeof bytes) == 0);
  CHECK(send_timeouts_refused() == refused_before + 2);
  CHECK(send_timeout_us(fd) == 200'000);
  close(fd);
  // The library's own calls land here (symbol interposition): its
  // discovery traffic is datagrams on UDP (two participants of one process
  // exchange user samples in-process, so those are not what is counted).
  const uint64_t library_before = send_timeouts_refused();
  Runtime pub_rt(config(12)), sub_rt(config(12));
  auto writer = pub_rt.make_writer<MeasuredState>(topics::kMeasuredState);
  auto reader = sub_rt.make_reader<MeasuredState>(topics::kMeasuredState);
  REQUIRE(wait_until([&] { return writer->matched() > 0 && reader->matched() > 0; }, 5000));
  INFO("refused while two participants met: " << send_timeouts_refused() - library_before);
  CHECK(send_timeouts_refused() - library_before >= 4);
  pub_rt.destroy(writer);
  sub_rt.destroy(reader);
}
