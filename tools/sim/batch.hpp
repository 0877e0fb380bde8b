// Many independent quadsim runs on several threads (quadsim --jobs): job(i)
// for i in [0, n), each writing its own result slot, so that whatever
// reduces the slots in index order gets the same answer for any thread
// count. A set `stop` (Ctrl-C) ends the batch after the runs in progress;
// `done[i]` says which ran. Progress (runs done, rate, time left) goes to
// stderr about once a second on a batch that lasts.
#pragma once
#include <atomic>
#include <cstddef>
#include <functional>
#include <vector>

namespace quad::sim {

struct BatchProgress {
  size_t done = 0, total = 0;
  double elapsed_s = 0.0;
};

// Threads for `requested` (0: every core), at least 1.
int batch_threads(int requested);

// Returns how many ran; done[i] is set for each. progress (optional) is
// called on the calling thread about once a second while the batch runs.
size_t run_batch(size_t n, int threads, const std::function<void(size_t)>& job, const std::atomic<bool>& stop,
                 std::vector<char>* done, const std::function<void(const BatchProgress&)>& progress = {});

}  // namespace quad::sim
