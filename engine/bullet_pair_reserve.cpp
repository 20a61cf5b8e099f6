#include "engine/bullet_pair_reserve.hpp"

#include <algorithm>
#include <cstddef>

#include "engine/bullet_heap.hpp"

namespace phui {

namespace {

struct PairBlocks {
  size_t request_bytes;  // the largest Bullet request seen in the size class
  size_t per_8_pairs;    // blocks per 8 pairs (rounded up)
  size_t at_least;
};

// blocks forming pairs ask for, per size class (see the header for the measurement): the
// child-pair cache and its arrays of every pair, and the larger arrays of the pairs whose
// rings overlap in many segment pairs
constexpr PairBlocks kPairFootprint[] = {
    {8, 8, 0},   {40, 8, 0},  {104, 16, 0}, {184, 8, 0},
    {296, 8, 0}, {512, 8, 0}, {1152, 1, 4}, {2304, 1, 4},
};

// Bullet's shared arrays (pair cache, solver pools, islands), which double at new highs:
// blocks of each class from 8 KiB up to pairs × 2 KiB (at least 16 KiB): 4 of the classes
// up to 32 KiB, and of the larger ones 1 per 16 pairs (at most 2); with the next larger
// class's free list as the fallback (bullet_heap), that covers two doublings of several
// arrays per class. (Fewer small blocks in small worlds were tried: 1 or 2 per class left
// 20–40-vehicle runs with 1–3 mallocs.)
constexpr size_t kSharedArrayFirst_B = 4608;       // requests above 4 KiB (8 KiB blocks)
constexpr size_t kSharedArraySmall_B = 32 * 1024;  // classes up to here: 4 blocks
constexpr size_t kSharedArrayBytesPerPair = 2048;
constexpr size_t kSharedArrayMin_B = 16 * 1024;

}  // namespace

void reserve_bullet_pairs(int pairs) {
  if (pairs <= 0) return;
  const auto n = static_cast<size_t>(pairs);
  for (const PairBlocks& b : kPairFootprint) {
    bullet_heap::reserve(b.request_bytes, std::max(b.at_least, (b.per_8_pairs * n + 7) / 8));
  }
  const size_t largest = std::max(kSharedArrayMin_B, n * kSharedArrayBytesPerPair);
  for (size_t bytes = kSharedArrayFirst_B; bytes <= largest; bytes *= 2) {
    bullet_heap::reserve(bytes, bytes <= kSharedArraySmall_B ? size_t{4}
                                                             : std::clamp<size_t>(n / 16, 1, 2));
  }
}

}  // namespace phui
