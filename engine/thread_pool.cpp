#include "engine/thread_pool.hpp"

#include <algorithm>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace phui {

namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#endif
}

// Spin iterations before sleeping on the futex. A pause costs 10–140 cycles depending on
// the CPU: 4000 of them take 86 µs on this project's CI machine (AMD EPYC, measured).
// Long enough to catch the next dispatch within a step (the pre-update's two loops, the
// post-update after a short Bullet step), short enough not to burn a core that other
// processes (or the caller) need when the world is idle.
constexpr int kSpinIterations = 4000;

}  // namespace

ThreadPool::ThreadPool(int threads) : threads_(std::clamp(threads, 1, kMaxThreads)) {
  workers_.reserve(static_cast<size_t>(threads_ - 1));
  for (int w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { worker_main(w); });
}

ThreadPool::~ThreadPool() {
  stop_.store(true, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_release);
  epoch_.notify_all();
  for (std::thread& t : workers_) t.join();
}

int ThreadPool::chunk_of(int n, int T) { return std::clamp(n / (4 * std::max(T, 1)), 8, 64); }

void ThreadPool::run_chunks(int self) {
  // (published dispatch) => every chunk this thread can still take, its own range first
  for (int k = 0; k < (share_ ? threads_ : 1); ++k) {
    const int r = (self + k) % threads_;
    Range& range = ranges_[r];
    const int end = range.end;
    for (int c = range.next.fetch_add(chunk_, std::memory_order_relaxed); c < end;
         c = range.next.fetch_add(chunk_, std::memory_order_relaxed)) {
      task_(ctx_, c, std::min(c + chunk_, end), self);
    }
  }
}

void ThreadPool::run(int n, Task task, void* ctx, bool share) {
  // (n, task) => task over chunks covering [0, n) once; returns when all are done and every
  // worker has checked out
  if (n <= 0) return;
  if (!parallel_for(n)) {
    task(ctx, 0, n, 0);
    return;
  }
  task_ = task;
  ctx_ = ctx;
  chunk_ = chunk_of(n, threads_);
  share_ = share;
  for (int w = 0; w < threads_; ++w) {
    ranges_[w].next.store(begin_of(n, w, threads_), std::memory_order_relaxed);
    ranges_[w].end = begin_of(n, w + 1, threads_);
  }
  pending_.store(threads_ - 1, std::memory_order_relaxed);
  epoch_.fetch_add(1, std::memory_order_release);  // publishes the task, ranges, pending_
  epoch_.notify_all();
  run_chunks(0);
  // wait for the others to check out: spin, then sleep on pending_
  for (int i = 0; i < kSpinIterations; ++i) {
    if (pending_.load(std::memory_order_acquire) == 0) return;
    cpu_relax();
  }
  for (int p = pending_.load(std::memory_order_acquire); p != 0; p = pending_.load(std::memory_order_acquire)) {
    pending_.wait(p, std::memory_order_acquire);
  }
}

void ThreadPool::worker_main(int w) {
  // epochs are counted from 0 (the value at construction), not from what this thread first
  // reads: a dispatch may be published before the thread has even started
  uint32_t seen = 0;
  for (;;) {
    // wait for the next epoch: spin, then sleep
    uint32_t now = seen;
    for (int i = 0; i < kSpinIterations && now == seen; ++i) {
      cpu_relax();
      now = epoch_.load(std::memory_order_acquire);
    }
    while (now == seen) {
      epoch_.wait(seen, std::memory_order_acquire);
      now = epoch_.load(std::memory_order_acquire);
    }
    seen = now;
    if (stop_.load(std::memory_order_relaxed)) return;
    run_chunks(w);
    if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) pending_.notify_one();
  }
}

}  // namespace phui
