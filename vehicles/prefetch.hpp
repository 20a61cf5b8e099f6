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

// One line requested. A volatile asm on x86-64: GCC treats __builtin_prefetch as touching
// no memory, so a function that only prefetches is "const" to it, and a call to such a
// function whose loop it can bound is deleted as doing nothing (seen with GCC 12 at -O3:
// every hint of the World gone, and 1000 vehicles 20 % slower). The asm is opaque to that.
//
// Built with -DPHUI_PREFETCH_TRACE (for tools/hint_coverage.py), a hint is instead a store
// to prefetch_trace_marker followed by a one-byte load of the line (its value stored to
// prefetch_trace_sink, so that valgrind does not drop the load as unused): a memory trace
// (valgrind's lackey) then shows which lines were asked for, and when.
#if defined(PHUI_PREFETCH_TRACE)
inline volatile unsigned prefetch_trace_marker = 0;
inline volatile char prefetch_trace_sink = 0;
#endif
inline void prefetch_line(const char* line) {
#if defined(PHUI_PREFETCH_TRACE)
  prefetch_trace_marker = 1;
  prefetch_trace_sink = *static_cast<const volatile char*>(line);
#elif defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  asm volatile("prefetcht0 %0" : : "m"(*line));
#else
  __builtin_prefetch(line, 0, 3);
#endif
}

// Calls hint(address) for each line prefetch(p, bytes) asks for: p + k·64 for every k·64 <
// bytes, then p + bytes − 1. Together they are every line of [p, p + bytes): consecutive
// ones are a line apart, and the last byte's line is the one more that a block starting
// mid-line straddles into (when there is none, that line is asked for twice, which costs
// one hint). No alignment arithmetic: for a constant size the loop unrolls to one hint per
// line, which matters at ~30 hints per vehicle and step.
template <class Hint>
inline void for_each_hint(const void* p, std::size_t bytes, Hint&& hint) {
  if (bytes == 0) return;
  const char* c = static_cast<const char*>(p);
  for (std::size_t off = 0; off < bytes; off += kCacheLine) hint(c + off);
  hint(c + (bytes - 1));
}

inline void prefetch(const void* p, std::size_t bytes = kCacheLine) {
  for_each_hint(p, bytes, [](const char* address) { prefetch_line(address); });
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
