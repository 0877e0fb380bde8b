#include "stall_log.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <new>

namespace quad::dds {

StallLog::~StallLog() {
  if (mapped_ && shared_) munmap(shared_, sizeof(Shared));
}

std::string StallLog::path_for_domain(int domain_id) { return "/dev/shm/quad_stalls." + std::to_string(domain_id); }

bool StallLog::create(const std::string& path, std::string* why) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT, 0644);
  if (fd < 0) {
    *why = "cannot create " + path + ": " + std::strerror(errno);
    return false;
  }
  if (ftruncate(fd, sizeof(Shared)) != 0) {
    *why = "cannot size " + path + ": " + std::strerror(errno);
    ::close(fd);
    return false;
  }
  void* p = mmap(nullptr, sizeof(Shared), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) {
    *why = "cannot map " + path + ": " + std::strerror(errno);
    return false;
  }
  std::memset(p, 0, sizeof(Shared));  // a new run: no stalls of the previous one
  shared_ = new (p) Shared();
  mapped_ = true;
  path_ = path;
  shared_->cpus.store(kMaxCpus, std::memory_order_relaxed);
  shared_->magic.store(kMagic, std::memory_order_release);
  return true;
}

bool StallLog::open_readonly(const std::string& path) {
  if (shared_) return attached();
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  struct stat st {};
  if (fstat(fd, &st) != 0 || st.st_size < static_cast<off_t>(sizeof(Shared))) {
    ::close(fd);
    return false;
  }
  void* p = mmap(nullptr, sizeof(Shared), PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (p == MAP_FAILED) return false;
  shared_ = static_cast<Shared*>(p);
  mapped_ = true;
  return attached();
}

void StallLog::write(int cpu, int64_t start_ns, int64_t end_ns, int64_t lead_in_ns) {
  if (!shared_ || cpu < 0 || cpu >= kMaxCpus) return;
  const uint64_t n = shared_->count[cpu].load(std::memory_order_relaxed);
  Record& r = shared_->ring[cpu][n % kRing];
  r.start_ns.store(start_ns, std::memory_order_relaxed);
  r.end_ns.store(end_ns, std::memory_order_relaxed);
  r.lead_in_ns.store(lead_in_ns, std::memory_order_relaxed);
  shared_->count[cpu].store(n + 1, std::memory_order_release);
}

void StallLog::record(int cpu, int64_t start_ns, int64_t end_ns) {
  write(cpu, start_ns, end_ns, lead_in_ns(end_ns - start_ns));
}

void StallLog::record_lost(int cpu, int64_t start_ns, int64_t end_ns) { write(cpu, start_ns, end_ns, 0); }

void StallLog::set_next_due(int cpu, int64_t due_ns) {
  if (!shared_ || cpu < 0 || cpu >= kMaxCpus) return;
  shared_->next_due_ns[cpu].store(due_ns, std::memory_order_release);
}

int64_t StallLog::stalled_ns(int64_t from_ns, int64_t to_ns) const {
  if (!attached() || to_ns <= from_ns) return 0;
  int64_t worst = 0;
  for (int cpu = 0; cpu < kMaxCpus; ++cpu) {
    const uint64_t n = shared_->count[cpu].load(std::memory_order_acquire);
    int64_t sum = 0;
    // Newest first. The probe writes a CPU's records in order of their ends,
    // so the newer records' union, below the current record's end, is one
    // interval from their earliest start: clipping each record there counts
    // the union (a starved episode's record covers the partial ones before
    // it), and the first record that ended before the interval ends the scan.
    int64_t covered_from = to_ns;
    // An ongoing stall first: it ends at to_ns, after every record.
    const int64_t due = shared_->next_due_ns[cpu].load(std::memory_order_acquire);
    const int64_t overdue = to_ns - due;
    if (due > 0 && overdue >= kLateNs && overdue <= kOverdueMaxNs) {
      const int64_t s = due - lead_in_ns(overdue);
      sum += to_ns - std::max(s, from_ns);
      covered_from = s;
    }
    for (uint64_t k = 0; k < std::min<uint64_t>(n, kRing); ++k) {
      const Record& r = shared_->ring[cpu][(n - 1 - k) % kRing];
      const int64_t e = r.end_ns.load(std::memory_order_relaxed);
      if (e < from_ns) break;
      const int64_t s = r.start_ns.load(std::memory_order_relaxed) - r.lead_in_ns.load(std::memory_order_relaxed);
      sum += std::max<int64_t>(0, std::min(e, covered_from) - std::max(s, from_ns));
      covered_from = std::min(covered_from, s);
    }
    worst = std::max(worst, sum);
  }
  return worst;
}

StallLog& process_stall_log() {
  static StallLog log;
  return log;
}

void StallLog::unlink_file() {
  if (!path_.empty()) ::unlink(path_.c_str());
}

}  // namespace quad::dds
