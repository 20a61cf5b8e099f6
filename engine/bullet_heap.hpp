#pragma once
// bullet_heap: the allocator behind Bullet's btAlignedAlloc / btAlloc in this process.
//   (Bullet asks for n bytes) => a block of the next power-of-two size class, taken from
//   that class's free list when one is there, from malloc otherwise; freed blocks go back
//   on their list and are never returned to malloc.
// Why: Bullet allocates and frees inside the step whenever a broadphase pair appears or
// disappears (a compound-compound collision algorithm, its child-algorithm array and pair
// cache: ~20 allocations per pair of vehicles whose boxes start to overlap). With vehicles
// crossing each other that is every step of a stress run. Recycling the blocks makes the
// steady-state step allocate nothing from the system heap once the largest set of pairs has
// been seen, and keeps malloc's lock out of the physics step.
// Blocks carry a 16-byte header (size class and a magic word); a block Bullet allocated
// before install() (plain malloc) is recognised by the missing magic and given to free().
// Thread-safety: any thread (one mutex, uncontended in practice: Bullet allocates on the
// thread that steps it). Lifetime: the process; install() is idempotent and never undone,
// so every block Bullet frees was allocated by this heap or by malloc before it.
// Blocks are zeroed on allocation, as Bullet 3.24's default allocator does.
// Reservation: reserve() fills a class's free list up front, so that even the first pairs
// of a world take nothing from malloc inside the step (the World reserves for its pairs,
// engine/bullet_pair_reserve.hpp).
#include <cstddef>
#include <cstdint>

namespace phui::bullet_heap {

// Makes this heap Bullet's allocator (btAlignedAllocSetCustom and ...CustomAligned).
// The World constructor calls it; programs that count allocations call it first.
void install();

// Whether install() has run.
bool installed();

// Tops up the free list of the size class that serves `bytes`-byte requests to at least
// `count` blocks, taking the missing ones from malloc now (counted in Stats::reserved, not
// in Stats::fresh). Blocks Bullet holds do not count: a second world reserving the same
// amount while the first one's pairs are alive gets its own blocks. bytes above the
// largest class (1 MiB less the header) reserve nothing: such blocks are never kept.
void reserve(size_t bytes, size_t count);

// Blocks on the free list of the class that serves `bytes`-byte requests (0 above the
// largest class).
size_t free_blocks(size_t bytes);

struct Stats {
  uint64_t requests = 0;         // blocks Bullet asked for since install()
  uint64_t fresh = 0;            // of them, taken from malloc (a system-heap allocation)
  uint64_t reserved = 0;         // blocks put on the free lists by reserve()
  uint64_t recycled = 0;         // of them, taken from a free list
  uint64_t frees = 0;            // blocks Bullet gave back
  uint64_t bytes_from_malloc = 0;  // total size of the fresh and reserved blocks (headers included)
};

// A consistent copy of the counters.
Stats stats();

}  // namespace phui::bullet_heap
