// lines_of: the cache lines a cache hint asks for are exactly the lines the block touches
// (prefetch itself has no observable effect; what it requests is this span).
#include <gtest/gtest.h>

#include <cstdint>

#include "vehicles/prefetch.hpp"

namespace phui {
namespace {

alignas(64) char buffer[6 * kCacheLine];

TEST(Prefetch, SpanStartsAtTheLineOfTheFirstByteAndEndsAtTheLineOfTheLast) {
  const char* line0 = buffer;
  struct Case {
    std::size_t offset, bytes, first_line, count;
  } cases[] = {
      {0, 64, 0, 1},     // one aligned line
      {0, 65, 0, 2},     // one byte into the next
      {40, 48, 0, 2},    // shorter than a line, across a boundary
      {63, 2, 0, 2},     // two bytes, two lines
      {64, 1, 1, 1},     // the first byte of a line
      {1, 128, 0, 3},    // two lines' worth from mid-line: three
      {100, 28, 1, 1},   // ends on the last byte of its line
      {100, 29, 1, 2},   // … and one byte further
  };
  for (const Case& c : cases) {
    const LineSpan s = lines_of(buffer + c.offset, c.bytes);
    EXPECT_EQ(s.first, line0 + c.first_line * kCacheLine) << "offset " << c.offset << ", " << c.bytes << " bytes";
    EXPECT_EQ(s.count, c.count) << "offset " << c.offset << ", " << c.bytes << " bytes";
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(s.first) % kCacheLine, 0u);
  }
}

TEST(Prefetch, EmptyBlockHasNoLines) {
  EXPECT_EQ(lines_of(buffer + 10, 0).count, 0u);
  prefetch(buffer + 10, 0);  // asks for nothing (and does not touch memory)
}

}  // namespace
}  // namespace phui
