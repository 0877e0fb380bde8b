#include "batch.hpp"

#include <algorithm>
#include <chrono>
#include <exception>
#include <mutex>
#include <thread>

namespace quad::sim {

int batch_threads(int requested) {
  if (requested > 0) return requested;
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

size_t run_batch(size_t n, int threads, const std::function<void(size_t)>& job, const std::atomic<bool>& stop,
                 std::vector<char>* done, const std::function<void(const BatchProgress&)>& progress) {
  done->assign(n, 0);
  const int count = std::max(1, std::min<int>(threads, static_cast<int>(std::max<size_t>(n, 1))));
  std::atomic<size_t> next{0}, finished{0};
  std::atomic<int> active{count};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  const auto worker = [&] {
    while (!stop.load(std::memory_order_relaxed)) {
      const size_t i = next.fetch_add(1);
      if (i >= n) break;
      try {
        job(i);
        (*done)[i] = 1;  // each slot written by one thread, read after the join
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
        next.store(n);  // the first failure ends the batch
      }
      finished.fetch_add(1);
    }
    active.fetch_sub(1);
  };
  std::vector<std::thread> pool;
  for (int t = 0; t < count; ++t) pool.emplace_back(worker);
  const auto start = std::chrono::steady_clock::now();
  auto report_at = start + std::chrono::seconds(1);
  while (active.load() > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const auto now = std::chrono::steady_clock::now();
    if (!progress || now < report_at) continue;
    report_at = now + std::chrono::seconds(1);
    progress({finished.load(), n, std::chrono::duration<double>(now - start).count()});
  }
  for (auto& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
  return static_cast<size_t>(std::count(done->begin(), done->end(), 1));
}

}  // namespace quad::sim
