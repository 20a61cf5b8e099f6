#pragma once
// ThreadPool: a small fixed pool of persistent workers for the World's per-vehicle work.
// (n items, task) => task(ctx, begin, end, worker) on a static partition of [0, n)
//
// Partition: worker w of T runs items [n·w/T, n·(w+1)/T) — the same split every time, so
// which item runs on which worker never depends on scheduling (results are independent of
// timing as long as tasks on different items touch disjoint data). The calling thread is
// worker 0; T − 1 threads are started once and live as long as the pool.
// Dispatch: the caller publishes the task and bumps an epoch; workers spin briefly, then
// sleep on the epoch (std::atomic::wait, a futex on Linux); the caller runs its own share
// and waits until every worker has finished (spin, then sleep). No allocation and no lock
// per dispatch. Why not Bullet's btITaskScheduler / std::async / OpenMP: Debian's Bullet is
// built without BT_THREADSAFE, std::async allocates per call, and OpenMP's dynamic
// schedules would have to be pinned to static anyway; a dozen lines of atomics do it.
//
// Thread-safety: run() is called by one thread at a time (the World's owner); tasks must
// not throw (an exception in a worker terminates the process) and must not call run().
// With T = 1 no thread is started and run() calls the task inline.
#include <atomic>
#include <cstdint>
#include <thread>
#include <vector>

namespace phui {

class ThreadPool {
 public:
  // (ctx, first item, one past the last item, worker index in [0, size()))
  using Task = void (*)(void* ctx, int begin, int end, int worker);

  // threads: total workers including the caller, clamped to [1, kMaxThreads].
  explicit ThreadPool(int threads = 1);
  ~ThreadPool();  // stops and joins the workers
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  static constexpr int kMaxThreads = 64;

  int size() const { return threads_; }

  // Runs task over [0, n) on every worker (static partition, see above) and returns when
  // all have finished. n <= 0 returns at once.
  void run(int n, Task task, void* ctx);

  // Worker w's items of n on T workers (the partition run() uses).
  static int begin_of(int n, int w, int T) { return static_cast<int>(static_cast<int64_t>(n) * w / T); }

 private:
  void worker_main(int w);

  int threads_ = 1;
  std::vector<std::thread> workers_;
  // published by run() before the epoch is bumped (release), read after (acquire)
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
  std::atomic<uint32_t> epoch_{0};    // incremented once per dispatch (and at shutdown)
  std::atomic<int> pending_{0};       // workers (excluding the caller) still running
  std::atomic<bool> stop_{false};
};

}  // namespace phui
