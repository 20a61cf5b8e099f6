// Parallel stepping: the World's per-vehicle work on its thread pool gives bit-identical
// results for any thread count, and the pool's partition is what it claims.
//  - ThreadPool: every item visited exactly once per dispatch, in chunks that lie in one
//    owner's range, over thousands of back-to-back dispatches (a missed wake-up or a stale
//    epoch would lose or repeat items); a held-up worker's chunks are taken by the other.
//  - A crowded stress world (hovering, circling and crossing vehicles that bump, avatars
//    pushing, impacting and pulling) stepped with 1, 2 and 3 threads: the telemetry hash
//    (every deterministic signal at every telemetry tick, plus every event) and the world
//    hash are equal. The run must really contain vehicle-vehicle and avatar contacts and
//    button presses, otherwise the contact/ring/event paths would not be compared.
//  - More ring contacts in one step than the per-vehicle buffer holds (a vehicle with a thin
//    body resting flat on its ring): the overflow path is exercised; the ring carries the
//    weight vertically, which the buttons (in-plane supports) do not feel.
//  - The per-vehicle observer sees every vehicle once per step, with that step's final
//    snapshot, and stops when unset.
//  - Profiling (sampled stage timing) changes no output; its deterministic counters match.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "engine/stress_world.hpp"
#include "engine/thread_pool.hpp"
#include "engine/world.hpp"

namespace phui {
namespace {

// ---- thread pool ---------------------------------------------------------------------

struct VisitLog {
  std::vector<std::atomic<int>> visits;
  std::atomic<int> bad_chunk{0};   // a call not inside one owner's range, or too long
  std::atomic<int> bad_worker{0};  // a worker index used by two threads
  std::atomic<int> not_owner{0};  // a call run by another worker than the owner
  std::vector<std::atomic<std::thread::id>> thread_of_worker;
  int threads = 1;
  explicit VisitLog(int n, int t)
      : visits(static_cast<size_t>(n)), thread_of_worker(static_cast<size_t>(t)), threads(t) {}
};

void visit(void* ctx, int begin, int end, int w) {
  auto& log = *static_cast<VisitLog*>(ctx);
  const int n = static_cast<int>(log.visits.size());
  // a call covers part of one owner's range, at most one chunk (all of it with 1 thread)
  int owner = 0;
  while (owner + 1 < log.threads && begin >= ThreadPool::begin_of(n, owner + 1, log.threads)) ++owner;
  const int max_len = log.threads == 1 ? n : ThreadPool::chunk_of(n, log.threads);
  if (!(begin < end && end <= ThreadPool::begin_of(n, owner + 1, log.threads) && end - begin <= max_len))
    log.bad_chunk.fetch_add(1);
  if (w != owner) log.not_owner.fetch_add(1);
  // `worker` names the calling thread (per-thread scratch relies on it)
  std::thread::id expected{};
  auto& slot = log.thread_of_worker[static_cast<size_t>(w)];
  if (!slot.compare_exchange_strong(expected, std::this_thread::get_id()) && expected != std::this_thread::get_id())
    log.bad_worker.fetch_add(1);
  for (int i = begin; i < end; ++i) log.visits[static_cast<size_t>(i)].fetch_add(1);
}

TEST(ThreadPool, EveryItemOnceInChunksOfOneOwner) {
  // share = true: any worker may run a chunk; share = false: only its owner
  for (const bool share : {true, false}) {
    for (int threads = 1; threads <= 4; ++threads) {
      ThreadPool pool(threads);
      ASSERT_EQ(pool.size(), threads);
      for (int n : {0, 1, 2, 3, 5, 7, 64, 1001}) {
        VisitLog log(n, threads);
        const int rounds = n > 100 ? 20 : 200;
        for (int r = 0; r < rounds; ++r) pool.run(n, &visit, &log, share);
        EXPECT_EQ(log.bad_chunk.load(), 0) << threads << " threads, n = " << n;
        EXPECT_EQ(log.bad_worker.load(), 0) << threads << " threads, n = " << n;
        if (!share) {
          EXPECT_EQ(log.not_owner.load(), 0) << threads << " threads, n = " << n;
        }
        for (int i = 0; i < n; ++i) {
          ASSERT_EQ(log.visits[static_cast<size_t>(i)].load(), rounds) << "item " << i << " of " << n;
        }
      }
    }
  }
}

// Worker 1's first item waits until the last item (also worker 1's, in a later chunk) has
// run: only another thread taking worker 1's remaining chunks can release it. Without that
// the dispatch never ends; the wait gives up after 20 s so that the test fails instead.
struct HeldUp {
  int n = 0;
  int held = 0;  // worker 1's first item
  std::atomic<bool> last_done{false};
  std::atomic<bool> gave_up{false};
  std::atomic<int> done{0};
};

void held_up(void* ctx, int begin, int end, int /*worker*/) {
  auto& h = *static_cast<HeldUp*>(ctx);
  for (int i = begin; i < end; ++i) {
    if (i == h.held) {
      const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (!h.last_done.load()) {
        if (std::chrono::steady_clock::now() > give_up) {
          h.gave_up.store(true);
          break;
        }
        std::this_thread::yield();
      }
    }
    if (i == h.n - 1) h.last_done.store(true);
    h.done.fetch_add(1);
  }
}

TEST(ThreadPool, AnIdleWorkerTakesTheChunksOfAHeldUpOne) {
  ThreadPool pool(2);
  HeldUp h;
  h.n = 1000;
  h.held = ThreadPool::begin_of(h.n, 1, 2);
  ASSERT_LT(ThreadPool::chunk_of(h.n, 2), h.n - 1 - h.held) << "the last item must be in another chunk";
  pool.run(h.n, &held_up, &h);
  EXPECT_FALSE(h.gave_up.load()) << "worker 1's chunks were left to worker 1";
  EXPECT_EQ(h.done.load(), h.n);
}

// one call's range and the thread that ran it
struct InlineLog {
  std::atomic<int> calls{0};
  int begin = -1, end = -1, worker = -1;
  std::thread::id thread;
};

void log_call(void* ctx, int begin, int end, int w) {
  auto& log = *static_cast<InlineLog*>(ctx);
  if (log.calls.fetch_add(1) == 0) {
    log.begin = begin;
    log.end = end;
    log.worker = w;
    log.thread = std::this_thread::get_id();
  }
}

TEST(ThreadPool, ADispatchOfFewerThanMinItemsRunsOnTheCallerInOneCall) {
  ThreadPool pool(2);
  pool.set_min_items(40);
  EXPECT_EQ(pool.min_items(), 40);
  EXPECT_FALSE(pool.parallel_for(39));
  EXPECT_TRUE(pool.parallel_for(40));
  InlineLog small;
  pool.run(39, &log_call, &small);
  EXPECT_EQ(small.calls.load(), 1);
  EXPECT_EQ(small.begin, 0);
  EXPECT_EQ(small.end, 39);
  EXPECT_EQ(small.worker, 0);
  EXPECT_EQ(small.thread, std::this_thread::get_id());
  // at the threshold the items are split between the owners as usual (worker 1's first
  // chunk runs on worker 1 unless the caller took it: share = false forbids that)
  VisitLog log(40, 2);
  pool.run(40, &visit, &log, false);
  EXPECT_EQ(log.not_owner.load(), 0);
  EXPECT_NE(log.thread_of_worker[1].load(), std::thread::id{});
  EXPECT_NE(log.thread_of_worker[1].load(), std::this_thread::get_id());
  // one thread has nothing to hand off; negative thresholds mean 0
  EXPECT_FALSE(ThreadPool(1).parallel_for(1000));
  pool.set_min_items(-5);
  EXPECT_EQ(pool.min_items(), 0);
  EXPECT_TRUE(pool.parallel_for(1));
}

TEST(ThreadPool, ClampsThreadCount) {
  EXPECT_EQ(ThreadPool(0).size(), 1);
  EXPECT_EQ(ThreadPool(-3).size(), 1);
  EXPECT_EQ(ThreadPool(1000).size(), ThreadPool::kMaxThreads);
}

// ---- world -----------------------------------------------------------------------------

TEST(ParallelWorld, RejectsBadThreadCount) {
  WorldDef d;
  d.threads = 0;
  EXPECT_EQ(validate_world_def(d), "world.threads: must be in [1, 64] (got 0)");
  EXPECT_THROW(World{d}, std::invalid_argument);
  d.threads = 65;
  EXPECT_NE(validate_world_def(d).find("world.threads"), std::string::npos);
}

StressConfig crowded(int threads) {
  StressConfig c;
  c.vehicles = 12;  // 4 columns: 3 crossing pairs, 3 circling, 3 hovering
  c.avatars = 3;
  c.duration_s = 3.0;
  c.threads = threads;
  c.seed = 11;
  c.spacing_m = 1.5;  // the crossing pairs' rings meet after ~2.2 s
  c.profile_every = 0;
  return c;
}

// parallel_min_items 0: 12 vehicles are below WorldDef's default, at which every pass would
// run on the calling thread
StressSummary run_stress(StressConfig c, int parallel_min_items = 0) {
  c.parallel_min_items = parallel_min_items;
  Result<Scenario> sc = make_stress_scenario(c);
  EXPECT_TRUE(sc.ok()) << sc.error();
  Result<std::unique_ptr<StressRunner>> r = StressRunner::create(sc.value(), c);
  EXPECT_TRUE(r.ok()) << r.error();
  return r.value()->run();
}

TEST(ParallelWorld, TelemetryIdenticalFor1To3Threads) {
  const StressSummary one = run_stress(crowded(1));
  // the run must exercise every path that the threads could disturb
  EXPECT_GT(one.contacts_vehicle_vehicle, 0) << "the crossing pairs never bumped";
  EXPECT_GT(one.contacts_avatar, 0) << "no avatar touched a vehicle";
  EXPECT_GT(one.button_presses, 0);
  EXPECT_GT(one.avatar_actions, 0);
  EXPECT_EQ(one.threads, 1);
  for (int threads : {2, 3}) {
    const StressSummary many = run_stress(crowded(threads));
    EXPECT_EQ(many.threads, threads);
    EXPECT_EQ(many.telemetry_hash, one.telemetry_hash) << threads << " threads";
    EXPECT_EQ(many.world_hash, one.world_hash) << threads << " threads";
    EXPECT_EQ(many.events, one.events);
    EXPECT_EQ(many.contacts, one.contacts);
    EXPECT_EQ(many.button_presses, one.button_presses);
  }
  // with the default threshold the 15 bodies run on the calling thread: the same again
  const StressSummary small = run_stress(crowded(2), WorldDef{}.parallel_min_items);
  EXPECT_EQ(small.telemetry_hash, one.telemetry_hash);
  EXPECT_EQ(small.world_hash, one.world_hash);
}

TEST(ParallelWorld, RejectsANegativeParallelThreshold) {
  WorldDef d;
  d.parallel_min_items = -1;
  EXPECT_EQ(validate_world_def(d), "world.parallel_min_items: must be >= 0 (got -1)");
  EXPECT_THROW(World{d}, std::invalid_argument);
}

// the observer's per-vehicle record (one vehicle per entry: written by one worker only)
struct Observed {
  int calls = 0;
  double last_t_s = -1.0;
  Vec3 last_p_W_m = Vec3::Zero();
  uint32_t generation = 0;
};

void record(void* ctx, VehicleId id, const VehicleSnapshot& s) {
  Observed& o = (*static_cast<std::vector<Observed>*>(ctx))[static_cast<size_t>(id.index)];
  ++o.calls;
  o.last_t_s = s.t_s;
  o.last_p_W_m = s.p_W_m;
  o.generation = id.generation;
}

TEST(ParallelWorld, VehicleObserverSeesEveryVehicleOncePerStepWithItsFinalSnapshot) {
  const Scenario sc = make_stress_scenario(crowded(2)).value();
  WorldDef wd = sc.world;
  wd.threads = 2;
  wd.parallel_min_items = 0;  // 12 vehicles: on the pool, not inline
  World w(wd);
  std::vector<VehicleId> ids;
  for (const ScenarioVehicle& v : sc.vehicles) ids.push_back(w.add_vehicle(v.def).value());
  std::vector<Observed> seen(ids.size());
  w.set_vehicle_observer(&record, &seen);
  for (int k = 0; k < 100; ++k) {
    w.step();
    for (size_t i = 0; i < ids.size(); ++i) {
      const Observed& o = seen[static_cast<size_t>(ids[i].index)];
      ASSERT_EQ(o.calls, k + 1) << i;
      ASSERT_EQ(o.last_t_s, w.time_s()) << i;  // this step's snapshot, not the last one's
      ASSERT_EQ(o.last_p_W_m, w.vehicle(ids[i]).p_W_m) << i;
      ASSERT_EQ(o.generation, ids[i].generation) << i;
    }
  }
  w.set_vehicle_observer(nullptr, &seen);
  w.step();
  EXPECT_EQ(seen[0].calls, 100);
}

TEST(ParallelWorld, ProfilingChangesNoOutput) {
  StressConfig c = crowded(2);
  c.duration_s = 0.5;
  const StressSummary plain = run_stress(c);
  c.profile_every = 3;
  const StressSummary profiled = run_stress(c);
  EXPECT_EQ(profiled.telemetry_hash, plain.telemetry_hash);
  EXPECT_EQ(profiled.world_hash, plain.world_hash);
  // deterministic counters: steps s (counted before the step) with s % 3 == 0 are timed;
  // the stacks (500 Hz, added at step 0) tick when s + 1 is even
  const int64_t steps = profiled.steps;
  int64_t sampled = 0, ticking = 0;
  for (int64_t s = 0; s < steps; ++s) {
    if (s % 3 != 0) continue;
    ++sampled;
    if ((s + 1) % 2 == 0) ++ticking;
  }
  EXPECT_EQ(profiled.profile.steps, steps);
  EXPECT_EQ(profiled.profile.sampled_steps, sampled);
  EXPECT_EQ(profiled.profile.stack.ticks, ticking * profiled.vehicles);
  EXPECT_EQ(plain.profile.sampled_steps, 0);
}

TEST(ParallelWorld, RingContactsBeyondTheBufferOnAFlatRing) {
  // A disarmed vehicle whose central body and arms are thinner than the ring tube rests flat on its
  // ring: all 32 ring capsules touch the ground (more contact points than the per-vehicle
  // buffer of 32). Its weight is carried vertically by the ring; the buttons support the
  // ring in its plane only, so they feel (almost) nothing.
  auto run = [](int threads) {
    WorldDef wd;
    wd.threads = threads;
    wd.parallel_min_items = 0;  // 2 vehicles: on the pool, not inline
    World w(wd);
    VehicleDef d;
    d.name = "flat";
    d.armed = false;
    d.sensors.mode = SensorMode::Truth;
    d.plant_def.body_half_extents_m = Vec3(0.09, 0.09, 0.004);  // thinner than the tube (0.01)
    d.plant_def.arm_half_width_m = 0.004;                        // the arms too
    d.plant_def.start_rotors_at_hover = false;
    d.p_W_m = Vec3(0.0, 0.0, d.nominal.ring.tube_radius_m + 0.002);
    const VehicleId id = w.add_vehicle(d).value();
    // a second vehicle so that two threads both have work
    VehicleDef other;
    other.name = "hover";
    other.p_W_m = Vec3(3.0, 0.0, 1.0);
    other.trajectory.position_W_m = other.p_W_m;
    w.add_vehicle(other);
    int max_points = 0;
    for (int k = 0; k < 1000; ++k) {
      w.step();
      const VehicleSnapshot& s = w.vehicle(id);
      max_points = std::max(max_points, s.n_contacts + s.contacts_not_listed);
    }
    const VehicleSnapshot& s = w.vehicle(id);
    const double weight = d.nominal.mass_kg * kGravity_mps2;
    EXPECT_GT(max_points, 32) << "the buffer overflow path was not exercised";
    // at rest: the contact forces (all with the ground) balance the weight
    EXPECT_NEAR(s.phys_true.F_W_N.z(), weight, 0.01 * weight);
    EXPECT_LT(s.v_W_mps.norm(), 1e-3);
    for (int i = 0; i < s.n_sensors; ++i) EXPECT_LT(s.ring_force_N[i], 0.05) << "sensor " << i + 1;
    for (int i = 0; i < s.n_sensors; ++i) EXPECT_FALSE(s.ring_reading[i].active);
    return w.state_hash();
  };
  const uint64_t h1 = run(1);
  EXPECT_EQ(run(2), h1);
}

}  // namespace
}  // namespace phui
