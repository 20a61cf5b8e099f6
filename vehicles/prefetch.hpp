#pragma once
// prefetch: ask the CPU to bring memory into the cache ahead of use.
//   (address, bytes) => every 64-byte line of [p, p + bytes) requested for reading
// Why: the World's per-vehicle loops touch a dozen separately allocated objects per
// vehicle (slot, snapshot, Bullet body, sensors, estimator, stack); with 1000 vehicles
// (~40 MB) none of them is in cache when its vehicle comes up, and every first touch
// is a dependent cache miss. Prefetching the next vehicle's objects while the current
// one is computed overlaps those misses with work.
// Here (vehicles/, the lowest layer) so that the stack and the estimator can give hints for
// their own state (Stack::prefetch, StateEstimator::prefetch_state) with the same helper.
// A hint only: never changes a result, never faults (invalid addresses are ignored by
// the hardware; callers still pass only valid ones).
#include <cstddef>

namespace phui {

inline constexpr std::size_t kCacheLine = 64;

inline void prefetch(const void* p, std::size_t bytes = kCacheLine) {
  const char* c = static_cast<const char*>(p);
  for (std::size_t off = 0; off < bytes; off += kCacheLine) __builtin_prefetch(c + off, 0, 3);
}

template <class T>
inline void prefetch_object(const T* p) {
  prefetch(p, sizeof(T));
}

// The lines of [begin, end), e.g. the members of an object from one to the next.
inline void prefetch_range(const void* begin, const void* end) {
  prefetch(begin, static_cast<std::size_t>(static_cast<const char*>(end) - static_cast<const char*>(begin)));
}

}  // namespace phui
