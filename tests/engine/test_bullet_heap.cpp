// Bullet's allocator (engine/bullet_heap.hpp).
//  - A freed block is handed out again for the next request of its size class: no new
//    malloc, the memory zeroed, the requested alignment kept.
//  - Blocks from Bullet's default allocator (before install) are given back to free().
//  - Blocks above the largest class come from malloc and go back to it every time.
//  - In a world, pairs that form again after ended ones (crossing vehicles in the stress
//    world meet every 4 s) are served from the free lists: after the first meeting the step
//    takes nothing more from malloc.
#include <gtest/gtest.h>

#include <LinearMath/btAlignedAllocator.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "engine/bullet_heap.hpp"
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

TEST(BulletHeap, PairsThatFormAgainAllocateNothing) {
  // 4 vehicles: a crossing pair (uav2, uav3 shuttle between their cells at 0.5 m/s on lines
  // 0.4 m apart, so their boxes overlap each time they pass, every 4 s) next to a hovering
  // and a circling one
  StressConfig c;
  c.vehicles = 4;
  c.duration_s = 28.0;
  c.profile_every = 0;
  const Scenario sc = make_stress_scenario(c).value();
  WorldDef wd = sc.world;
  World w(wd);
  for (const ScenarioVehicle& v : sc.vehicles) ASSERT_TRUE(w.add_vehicle(v.def));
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
