#pragma once
// ThreadPool: a small fixed pool of persistent workers for the World's per-vehicle work.
// (n items, task) => task(ctx, begin, end, worker) over chunks that cover [0, n) once
//
// Partition: worker w of T owns items [n·w/T, n·(w+1)/T) and runs them in order, a chunk
// at a time; with `share` (the default) a worker that has finished its own items takes the
// remaining chunks of the others (in worker order), so that a worker that wakes late, is
// preempted, or got the slower items does not hold up the dispatch. Without such delays
// every item runs on its owner (body i and vehicle i on the same core, dispatch after
// dispatch). The World shares its per-vehicle pass (~1 µs per item) and not the light
// passes (Bullet's per-body loops, the pre-update): there, taking items from a late worker
// costs more in moving their memory to the other core than it saves (measured: 7 % slower
// at 100 vehicles, no gain at 1000). Results never
// depend on who runs an item as long as tasks on different items touch disjoint data and
// use `worker` only for per-thread scratch or counters that are merged order-free
// (sums, ORs).
// Dispatch: the caller publishes the task and bumps an epoch; workers spin briefly, then
// sleep on the epoch (std::atomic::wait, a futex on Linux); the caller runs its share (and
// any left by the others) and waits until every worker has checked out of the dispatch
// (spin, then sleep), so no worker can still be reading it when the next one is published.
// No allocation and no lock per dispatch; one atomic add per chunk. Why not Bullet's
// btITaskScheduler / std::async / OpenMP: Debian's Bullet is built without BT_THREADSAFE,
// std::async allocates per call, and OpenMP's schedules do not keep items on their owner.
//
// Thread-safety: run() is called by one thread at a time (the World's owner); tasks must
// not throw (an exception in a worker terminates the process) and must not call run().
// With T = 1 no thread is started and run() calls the task inline, once, on [0, n); so
// does a dispatch of fewer than min_items() items.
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

  // Dispatches of fewer than `n` items run inline on the caller, as with one thread (a
  // hand-off to the other workers costs a few µs, more than a small pass takes). 0 (the
  // default): every dispatch uses the workers.
  void set_min_items(int n) { min_items_ = n > 0 ? n : 0; }
  int min_items() const { return min_items_; }
  // Whether run(n, ...) hands items to the workers.
  bool parallel_for(int n) const { return threads_ > 1 && n >= min_items_; }

  // Runs task over [0, n) (each item exactly once, in chunks, see above) and returns when
  // all have finished. n <= 0 returns at once. share = false: every worker runs its own
  // range only (for passes so light that taking another worker's items costs more in
  // moving their memory between the cores than waiting for it does).
  void run(int n, Task task, void* ctx, bool share = true);

  // First item that worker w of T owns out of n.
  static int begin_of(int n, int w, int T) { return static_cast<int>(static_cast<int64_t>(n) * w / T); }
  // Items per chunk for n items on T workers: about 4 chunks per owner, 8 to 64 items
  // (small enough to even out a late worker, large enough for one atomic add and the
  // cache hints that end at a chunk's edge to be noise).
  static int chunk_of(int n, int T);

 private:
  void worker_main(int w);
  void run_chunks(int self);  // own chunks, then (share_) the others' that are left

  struct alignas(64) Range {  // worker w's items of the current dispatch (own cache line)
    std::atomic<int> next{0};  // first item not yet taken
    int end = 0;
  };

  int threads_ = 1;
  int min_items_ = 0;
  std::vector<std::thread> workers_;
  // published by run() before the epoch is bumped (release), read after (acquire)
  Task task_ = nullptr;
  void* ctx_ = nullptr;
  int chunk_ = 1;
  bool share_ = true;
  Range ranges_[kMaxThreads];
  std::atomic<uint32_t> epoch_{0};    // incremented once per dispatch (and at shutdown)
  std::atomic<int> pending_{0};       // workers (excluding the caller) still running
  std::atomic<bool> stop_{false};
};

}  // namespace phui
