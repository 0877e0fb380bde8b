// quad-link: one direction of a vehicle-ground link in the netns deployment
// (deploy/up.sh --netns, docs/hosts-and-links.md#two-hosts-in-network-namespaces). This kernel has no netem
// qdisc, so the packets leaving a host's veth are queued to user space by the
// iptables NFQUEUE target; this process holds each for the link's delay plus
// jitter (or drops it: loss, a cut) and then lets it through in the kernel.
// The model is PacketLink (components/common/link_model.hpp), the same netem
// syntax as quadsim's --netem. SIGHUP re-reads the link (--spec-file, and a
// cut while --cut-file exists); SIGTERM/SIGINT end it with a summary.
#include <arpa/inet.h>
#include <libnetfilter_queue/libnetfilter_queue.h>
#include <linux/netfilter.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <sys/signalfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "common/link_model.hpp"

namespace {

int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000LL + ts.tv_nsec;
}

struct Held {
  int64_t release_ns;
  uint32_t id;
  bool operator<(const Held& o) const { return release_ns > o.release_ns; }  // min-heap on release time
};

struct Options {
  int queue = 0;
  std::string spec, spec_file, cut_file, stats_file, name = "link";
  int priority = 70;
  uint64_t seed = 1;
  bool check = false;  // parse the link and exit
};

const char* const kUsage =
    "usage: quad-link [--queue N] [--netem \"delay 5ms 1ms loss 1%\"] [--spec-file F] [--cut-file F]\n"
    "                 [--stats FILE] [--name NAME] [--priority P] [--seed S] [--check]\n"
    "Holds the packets of NFQUEUE N for the link's delay and jitter and drops its loss\n"
    "(everything while --cut-file exists). SIGHUP re-reads --spec-file and --cut-file;\n"
    "SIGTERM ends it with a summary (--stats: as JSON). One direction of a link:\n"
    "deploy/up.sh --netns starts one in each host, on its veth's outgoing packets.\n";

std::string read_spec(const std::string& file, const std::string& fallback) {
  if (file.empty()) return fallback;
  std::ifstream in(file);
  if (!in) return fallback;
  std::stringstream s;
  s << in.rdbuf();
  std::string t = s.str();
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t;
}

bool exists(const std::string& f) { return !f.empty() && access(f.c_str(), F_OK) == 0; }

struct Emulator {
  quad::PacketLink link;
  std::vector<Held> held;  // reserved once: no allocation per packet
  nfq_q_handle* qh = nullptr;
  uint64_t overflow = 0, released = 0, verdicts = 0;
  // Held packets leave in arrival (id) order while every release time came
  // later than the one before (no jitter, no shorter delay since): then one
  // batch verdict lets a whole run through (NFQUEUE's ids grow by arrival).
  int64_t last_pushed_release_ns = 0;
  bool out_of_order = false;
  double late_sum_ms = 0.0, late_max_ms = 0.0;  // release after the due time [ms]
};

int on_packet(nfq_q_handle* qh, nfgenmsg*, nfq_data* nfa, void* data) {
  auto* em = static_cast<Emulator*>(data);
  const nfqnl_msg_packet_hdr* ph = nfq_get_msg_packet_hdr(nfa);
  if (!ph) return 0;
  const uint32_t id = ntohl(ph->packet_id);
  const int64_t now = now_ns();
  const quad::PacketLink::Verdict v = em->link.decide(now);
  if (v.drop) return nfq_set_verdict(qh, id, NF_DROP, 0, nullptr);
  if (v.release_ns <= now) {
    ++em->released;
    return nfq_set_verdict(qh, id, NF_ACCEPT, 0, nullptr);
  }
  if (em->held.size() == em->held.capacity()) {  // more in flight than the queue holds: lost
    ++em->overflow;
    return nfq_set_verdict(qh, id, NF_DROP, 0, nullptr);
  }
  if (!em->held.empty() && v.release_ns < em->last_pushed_release_ns) em->out_of_order = true;
  em->last_pushed_release_ns = v.release_ns;
  em->held.push_back({v.release_ns, id});
  std::push_heap(em->held.begin(), em->held.end());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  quad::cli::standard_flags(argc, argv, "quad-link", kUsage);
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) quad::cli::usage_error("quad-link", a + " needs a value", kUsage);
      return argv[++i];
    };
    try {
      if (a == "--queue") o.queue = std::stoi(value());
      else if (a == "--netem") o.spec = value();
      else if (a == "--spec-file") o.spec_file = value();
      else if (a == "--cut-file") o.cut_file = value();
      else if (a == "--stats") o.stats_file = value();
      else if (a == "--name") o.name = value();
      else if (a == "--priority") o.priority = std::stoi(value());
      else if (a == "--seed") o.seed = std::stoull(value());
      else if (a == "--check") o.check = true;
      else quad::cli::usage_error("quad-link", "unknown option '" + a + "'", kUsage);
    } catch (const std::logic_error&) {
      quad::cli::usage_error("quad-link", "bad value for " + a, kUsage);
    }
  }
  if (o.queue < 0 || o.queue > 65535) quad::cli::usage_error("quad-link", "--queue must be 0..65535", kUsage);
  if (o.priority < 0 || o.priority > 99) quad::cli::usage_error("quad-link", "--priority must be 0..99", kUsage);
  Emulator em;
  em.link = quad::PacketLink(o.seed);
  const auto apply = [&](bool announce) -> bool {
    const std::string spec = read_spec(o.spec_file, o.spec);
    try {
      em.link.set_params(quad::parse_netem(spec));
    } catch (const std::invalid_argument& e) {
      std::fprintf(stderr, "quad-link %s: %s\n", o.name.c_str(), e.what());
      return false;
    }
    em.link.set_cut(exists(o.cut_file));
    if (announce) {
      const quad::LinkParams& p = em.link.params();
      std::fprintf(stderr, "quad-link %s: delay %.3f ms jitter %.3f ms loss %.2f %%%s\n", o.name.c_str(), p.delay_ms,
                   p.jitter_ms, p.loss_percent, em.link.cut() ? ", CUT" : "");
    }
    return true;
  };
  if (!apply(!o.check)) quad::cli::usage_error("quad-link", "bad link", kUsage);
  if (o.check) return 0;
  em.held.reserve(1 << 16);
  mlockall(MCL_CURRENT | MCL_FUTURE);
  if (o.priority > 0) {  // on the control path between the hosts: like the stack's DDS threads
    sched_param sp{};
    sp.sched_priority = o.priority;
    if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
      std::fprintf(stderr, "quad-link %s: SCHED_FIFO %d not permitted (%s)\n", o.name.c_str(), o.priority, std::strerror(errno));
  }
  nfq_handle* h = nfq_open();
  if (!h) { std::fprintf(stderr, "quad-link %s: nfq_open failed (%s): root, and nfnetlink_queue in the kernel?\n", o.name.c_str(), std::strerror(errno)); return 1; }
  em.qh = nfq_create_queue(h, static_cast<uint16_t>(o.queue), &on_packet, &em);
  if (!em.qh) { std::fprintf(stderr, "quad-link %s: cannot bind NFQUEUE %d (%s)\n", o.name.c_str(), o.queue, std::strerror(errno)); nfq_close(h); return 1; }
  nfq_set_mode(em.qh, NFQNL_COPY_META, 0);
  nfq_set_queue_maxlen(em.qh, 1 << 16);
  const int fd = nfq_fd(h);
  int rcvbuf = 8 << 20;
  setsockopt(fd, SOL_SOCKET, SO_RCVBUFFORCE, &rcvbuf, sizeof rcvbuf);
  sigset_t sigs;
  sigemptyset(&sigs);
  sigaddset(&sigs, SIGHUP);
  sigaddset(&sigs, SIGTERM);
  sigaddset(&sigs, SIGINT);
  sigprocmask(SIG_BLOCK, &sigs, nullptr);
  const int sfd = signalfd(-1, &sigs, SFD_CLOEXEC);
  std::fprintf(stderr, "quad-link %s: NFQUEUE %d\n", o.name.c_str(), o.queue);
  alignas(8) static char buf[1 << 16];
  bool running = true;
  uint64_t enobufs = 0;
  const int64_t start = now_ns();
  while (running) {
    // Release what is due, then sleep until the next release or a packet.
    int64_t now = now_ns();
    uint32_t batch_id = 0;
    bool batch = false;
    while (!em.held.empty() && em.held.front().release_ns <= now) {
      std::pop_heap(em.held.begin(), em.held.end());
      const Held x = em.held.back();
      em.held.pop_back();
      if (em.out_of_order) {
        nfq_set_verdict(em.qh, x.id, NF_ACCEPT, 0, nullptr);
        ++em.verdicts;
      } else {
        batch_id = batch ? std::max(batch_id, x.id) : x.id;
        batch = true;
      }
      const double late_ms = (now - x.release_ns) * 1e-6;
      em.late_max_ms = std::max(em.late_max_ms, late_ms);
      em.late_sum_ms += late_ms;
      ++em.released;
    }
    if (batch) {
      nfq_set_verdict_batch(em.qh, batch_id, NF_ACCEPT);
      ++em.verdicts;
    }
    if (em.held.empty()) em.out_of_order = false;
    timespec ts{}, *timeout = nullptr;
    if (!em.held.empty()) {
      const int64_t wait = std::max<int64_t>(0, em.held.front().release_ns - now);
      ts.tv_sec = wait / 1'000'000'000LL;
      ts.tv_nsec = wait % 1'000'000'000LL;
      timeout = &ts;
    }
    pollfd fds[2] = {{fd, POLLIN, 0}, {sfd, POLLIN, 0}};
    if (ppoll(fds, 2, timeout, nullptr) < 0 && errno != EINTR) break;
    if (fds[1].revents & POLLIN) {
      signalfd_siginfo si;
      if (read(sfd, &si, sizeof si) == static_cast<ssize_t>(sizeof si)) {
        if (si.ssi_signo == SIGHUP) apply(true);
        else running = false;
      }
    }
    if (fds[0].revents & POLLIN) {
      for (;;) {  // drain what is queued, without blocking
        const ssize_t n = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n > 0) { nfq_handle_packet(h, buf, static_cast<int>(n)); continue; }
        if (n < 0 && errno == ENOBUFS) { ++enobufs; continue; }  // the kernel dropped notifications
        break;
      }
    }
  }
  for (const Held& x : em.held) nfq_set_verdict(em.qh, x.id, NF_ACCEPT, 0, nullptr);  // nothing left held
  const double s = (now_ns() - start) * 1e-9;
  const uint64_t seen = em.link.seen(), dropped = em.link.dropped();
  char line[512];
  std::snprintf(line, sizeof line,
                "{\"name\": \"%s\", \"seconds\": %.1f, \"packets\": %llu, \"dropped\": %llu, \"overflow\": %llu, "
                "\"enobufs\": %llu, \"verdict_calls\": %llu, \"release_late_mean_us\": %.1f, \"release_late_max_us\": %.1f}",
                o.name.c_str(), s, static_cast<unsigned long long>(seen), static_cast<unsigned long long>(dropped),
                static_cast<unsigned long long>(em.overflow), static_cast<unsigned long long>(enobufs),
                static_cast<unsigned long long>(em.verdicts),
                em.released ? 1e3 * em.late_sum_ms / em.released : 0.0, 1e3 * em.late_max_ms);
  std::fprintf(stderr, "quad-link %s: %s\n", o.name.c_str(), line);
  if (!o.stats_file.empty())
    if (FILE* f = std::fopen(o.stats_file.c_str(), "w")) { std::fprintf(f, "%s\n", line); std::fclose(f); }
  nfq_destroy_queue(em.qh);
  nfq_close(h);
  return 0;
}
