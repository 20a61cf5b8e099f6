// Bullet's allocator (engine/bullet_heap.hpp).
//  - A freed block is handed out again for the next request of its size class: no new
//    malloc, the memory zeroed, the requested alignment kept.
//  - Blocks from Bullet's default allocator (before install) are given back to free().
//  - Blocks above the largest class come from malloc and go back to it every time.
//  - In a world, pairs that form again after ended ones (crossing vehicles in the stress
//    world meet every 4 s) are served from the free lists: after the first meeting the step
//    takes nothing more from malloc.
//  - reserve() tops a class's free list up front; a request whose class is empty takes a
//    block of the next larger class, which goes back on its own list.
//  - With the World's pair reservation (engine/bullet_pair_reserve.hpp) crowded stress
//    worlds step without a single malloc from the first step on.
#include <gtest/gtest.h>

#include <LinearMath/btAlignedAllocator.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "engine/bullet_heap.hpp"
#include "engine/bullet_pair_reserve.hpp"
#include "engine/stress_world.hpp"
#include "engine/world.hpp"

namespace phui {
namespace {

bool all_zero(const void* p, size_t n) {
  const auto* c = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i)
    if (c[i] != 0) return false;
  return true;
}

TEST(BulletHeap, FreedBlocksAreHandedOutAgainZeroedAndAligned) {
  bullet_heap::install();
  ASSERT_TRUE(bullet_heap::installed());
  for (const int alignment : {16, 64, 128}) {
    void* p = btAlignedAlloc(200, alignment);
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % static_cast<uintptr_t>(alignment), 0u) << alignment;
    std::memset(p, 0xAB, 200);
    btAlignedFree(p);
    const bullet_heap::Stats s0 = bullet_heap::stats();
    void* q = btAlignedAlloc(200, alignment);
    const bullet_heap::Stats s1 = bullet_heap::stats();
    EXPECT_EQ(q, p) << alignment;  // the same block, last in first out
    EXPECT_EQ(s1.fresh, s0.fresh) << alignment;
    EXPECT_EQ(s1.recycled, s0.recycled + 1) << alignment;
    EXPECT_EQ(reinterpret_cast<uintptr_t>(q) % static_cast<uintptr_t>(alignment), 0u) << alignment;
    EXPECT_TRUE(all_zero(q, 200)) << alignment;
    btAlignedFree(q);
  }
}

TEST(BulletHeap, BlocksOfBulletsDefaultAllocatorGoBackToFree) {
  // the layout of btAlignedAllocDefault: malloc'd block, user pointer aligned after a saved
  // copy of malloc's pointer. Freed through the installed heap it must reach free() (ASan
  // checks that the pointer is malloc's) and must not enter a free list.
  bullet_heap::install();
  char* real = static_cast<char*>(std::malloc(64 + sizeof(void*) + 15));
  ASSERT_NE(real, nullptr);
  const uintptr_t u = (reinterpret_cast<uintptr_t>(real) + sizeof(void*) + 15) & ~uintptr_t{15};
  void* user = reinterpret_cast<void*>(u);
  std::memcpy(static_cast<char*>(user) - sizeof(void*), &real, sizeof real);
  const bullet_heap::Stats s0 = bullet_heap::stats();
  btAlignedFree(user);
  EXPECT_EQ(bullet_heap::stats().frees, s0.frees);
}

TEST(BulletHeap, BlocksAboveTheLargestClassComeFromMallocEachTime) {
  bullet_heap::install();
  const size_t big = size_t{3} << 20;  // 3 MiB
  const bullet_heap::Stats s0 = bullet_heap::stats();
  void* p = btAlignedAlloc(big, 16);
  ASSERT_NE(p, nullptr);
  btAlignedFree(p);
  void* q = btAlignedAlloc(big, 16);
  ASSERT_NE(q, nullptr);
  EXPECT_TRUE(all_zero(q, big));
  btAlignedFree(q);
  const bullet_heap::Stats s1 = bullet_heap::stats();
  EXPECT_EQ(s1.fresh, s0.fresh + 2);
  EXPECT_EQ(s1.frees, s0.frees + 2);
}

TEST(BulletHeap, ReserveTopsUpTheFreeListOfAClass) {
  bullet_heap::install();
  constexpr size_t kBytes = 700;  // the 1 KiB class
  bullet_heap::reserve(kBytes, 6);
  EXPECT_GE(bullet_heap::free_blocks(kBytes), 6u);
  const bullet_heap::Stats s0 = bullet_heap::stats();
  bullet_heap::reserve(kBytes, 6);  // already there: nothing taken
  EXPECT_EQ(bullet_heap::stats().reserved, s0.reserved);
  const size_t before = bullet_heap::free_blocks(kBytes);
  void* blocks[6];
  for (void*& b : blocks) {
    b = btAlignedAlloc(kBytes, 16);
    ASSERT_NE(b, nullptr);
    EXPECT_TRUE(all_zero(b, kBytes));
    std::memset(b, 0x5A, kBytes);
  }
  const bullet_heap::Stats s1 = bullet_heap::stats();
  EXPECT_EQ(s1.fresh, s0.fresh);  // all six from the reservation
  EXPECT_EQ(bullet_heap::free_blocks(kBytes), before - 6);
  bullet_heap::reserve(kBytes, before);  // tops up what the six took, no more
  EXPECT_EQ(bullet_heap::stats().reserved, s1.reserved + 6);
  EXPECT_EQ(bullet_heap::free_blocks(kBytes), before);
  for (void* b : blocks) btAlignedFree(b);
  EXPECT_EQ(bullet_heap::free_blocks(kBytes), before + 6);
  // above the largest class nothing is kept
  bullet_heap::reserve(size_t{2} << 20, 3);
  EXPECT_EQ(bullet_heap::free_blocks(size_t{2} << 20), 0u);
}

TEST(BulletHeap, AnEmptyClassIsServedFromTheNextLargerOne) {
  bullet_heap::install();
  constexpr size_t kSmall = 3000, kLarge = 6000;  // the 4 KiB and 8 KiB classes
  // empty the 4 KiB class (blocks other code freed may be on it)
  void* held[64];
  int n_held = 0;
  while (bullet_heap::free_blocks(kSmall) > 0 && n_held < 64) held[n_held++] = btAlignedAlloc(kSmall, 16);
  ASSERT_EQ(bullet_heap::free_blocks(kSmall), 0u);
  bullet_heap::reserve(kLarge, 1);
  const size_t large_free = bullet_heap::free_blocks(kLarge);
  const bullet_heap::Stats s0 = bullet_heap::stats();
  void* p = btAlignedAlloc(kSmall, 64);
  ASSERT_NE(p, nullptr);
  EXPECT_EQ(reinterpret_cast<uintptr_t>(p) % 64u, 0u);
  EXPECT_TRUE(all_zero(p, kSmall));
  EXPECT_EQ(bullet_heap::stats().fresh, s0.fresh);  // no malloc: the 8 KiB block served it
  EXPECT_EQ(bullet_heap::free_blocks(kLarge), large_free - 1);
  btAlignedFree(p);
  EXPECT_EQ(bullet_heap::free_blocks(kLarge), large_free);  // back on its own list
  EXPECT_EQ(bullet_heap::free_blocks(kSmall), 0u);
  for (int i = 0; i < n_held; ++i) btAlignedFree(held[i]);
}

uint64_t bullet_fresh_blocks() { return bullet_heap::stats().fresh; }

// the stress runner's loop with Bullet's mallocs as its allocation counter
StressSummary stress_run(int vehicles, int avatars, double seconds, int reserve_pairs) {
  set_alloc_counter(bullet_fresh_blocks);
  StressConfig c;
  c.vehicles = vehicles;
  c.avatars = avatars;
  c.duration_s = seconds;
  c.profile_every = 0;
  Scenario sc = make_stress_scenario(c).value();
  sc.world.reserve_pairs = reserve_pairs;
  StressSummary s = StressRunner::create(sc, c).value()->run();
  set_alloc_counter(nullptr);
  return s;
}

TEST(BulletHeap, WithThePairReservationCrowdedWorldsStepWithoutMalloc) {
  // the stress world's crossing, circling and bumping vehicles, with and without avatars
  // pushing them: from the first step on, every pair that forms is served from the blocks
  // the World reserved as the vehicles and avatars were added (ctest runs each test in a
  // process of its own: no earlier test's blocks are on the free lists)
  struct Case {
    int vehicles, avatars;
    double seconds;
  };
  for (const Case k : {Case{10, 0, 30.0}, Case{100, 20, 8.0}}) {
    const StressSummary s = stress_run(k.vehicles, k.avatars, k.seconds, -1);
    EXPECT_EQ(s.allocations_in_loop, 0) << k.vehicles << " vehicles, " << k.avatars << " avatars";
    EXPECT_GT(s.contacts_vehicle_vehicle, 10) << k.vehicles << " vehicles";  // pairs did form
    if (k.avatars > 0) {
      EXPECT_GT(s.contacts_avatar, 10);
    }
  }
}

TEST(BulletHeap, WithoutTheReservationTheFirstPairsTakeBlocksFromMalloc) {
  // the test above can fail: reserve_pairs = 0 switches the reservation off, and the first
  // pairs of a process take their blocks from malloc (ctest runs this test in a process of
  // its own; after other tests in the same process their blocks are on the free lists)
  const bool fresh_process = bullet_heap::stats().requests == 0;
  const uint64_t reserved0 = bullet_heap::stats().reserved;
  const StressSummary s = stress_run(10, 0, 30.0, 0);
  EXPECT_EQ(bullet_heap::stats().reserved, reserved0);
  if (fresh_process) {
    EXPECT_GT(s.allocations_in_loop, 0);
  }
}

TEST(BulletHeap, APairReservationBelowMinusOneIsRejected) {
  WorldDef d;
  d.reserve_pairs = -2;
  EXPECT_EQ(validate_world_def(d),
            "world.reserve_pairs: must be >= 0, or -1 for one per vehicle and avatar (got -2)");
  EXPECT_THROW(World{d}, std::invalid_argument);
  d.reserve_pairs = 0;
  EXPECT_EQ(validate_world_def(d), "");
}

TEST(BulletHeap, PairsThatFormAgainAllocateNothing) {
  // 4 vehicles: a crossing pair (uav2, uav3 shuttle between their cells at 0.5 m/s on lines
  // 0.4 m apart, so their boxes overlap each time they pass, every 4 s) next to a hovering
  // and a circling one; without sensor noise, so that the pair's meetings repeat closely
  // (with it, a meeting that overlaps more ring segments than the first ones grows the
  // pair's child-pair cache: new blocks, rightly)
  StressConfig c;
  c.vehicles = 4;
  c.duration_s = 28.0;
  c.profile_every = 0;
  const Scenario sc = make_stress_scenario(c).value();
  WorldDef wd = sc.world;
  wd.reserve_pairs = 0;  // recycling on its own, without the World's reservation
  World w(wd);
  for (ScenarioVehicle v : sc.vehicles) {
    v.def.sensors.noise = false;
    ASSERT_TRUE(w.add_vehicle(v.def));
  }
  // the first meetings: their pairs' blocks come from malloc (the second one also grows the
  // child-pair cache of the pair: the rings overlap in more segment pairs than the first time)
  w.step_for(12.0);
  const bullet_heap::Stats s0 = bullet_heap::stats();
  w.step_for(16.0);  // four more meetings
  const bullet_heap::Stats s1 = bullet_heap::stats();
  EXPECT_EQ(s1.fresh, s0.fresh);
  EXPECT_GT(s1.recycled, s0.recycled);  // the meetings did allocate, from the free lists
  EXPECT_GT(s1.frees, s0.frees);        // and the pairs ended again
}

}  // namespace
}  // namespace phui
