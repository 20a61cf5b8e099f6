// for_each_hint: the lines a cache hint asks for are exactly the lines the block touches
// (prefetch itself has no observable effect; what it requests is this set).
#include <gtest/gtest.h>

#include <cstdint>
#include <set>

#include "vehicles/prefetch.hpp"

namespace phui {
namespace {

alignas(64) char buffer[6 * kCacheLine];

// (offset, bytes) => the buffer lines (indices) prefetch(buffer + offset, bytes) asks for
std::set<std::size_t> hinted_lines(std::size_t offset, std::size_t bytes) {
  std::set<std::size_t> lines;
  for_each_hint(buffer + offset, bytes, [&](const char* a) {
    lines.insert(static_cast<std::size_t>(reinterpret_cast<std::uintptr_t>(a) - reinterpret_cast<std::uintptr_t>(buffer)) /
                 kCacheLine);
  });
  return lines;
}

TEST(Prefetch, HintsEveryLineOfTheBlockAndNoOther) {
  struct Case {
    std::size_t offset, bytes, first_line, last_line;
  } cases[] = {
      {0, 64, 0, 0},     // one aligned line
      {0, 65, 0, 1},     // one byte into the next
      {40, 48, 0, 1},    // shorter than a line, across a boundary
      {63, 2, 0, 1},     // two bytes, two lines
      {64, 1, 1, 1},     // the first byte of a line
      {1, 128, 0, 2},    // two lines' worth from mid-line: three
      {100, 28, 1, 1},   // ends on the last byte of its line
      {100, 29, 1, 2},   // … and one byte further
      {10, 300, 0, 4},   // several lines from mid-line
  };
  for (const Case& c : cases) {
    std::set<std::size_t> expected;
    for (std::size_t l = c.first_line; l <= c.last_line; ++l) expected.insert(l);
    EXPECT_EQ(hinted_lines(c.offset, c.bytes), expected) << "offset " << c.offset << ", " << c.bytes << " bytes";
  }
}

TEST(Prefetch, EmptyBlockHasNoHints) {
  EXPECT_TRUE(hinted_lines(10, 0).empty());
  prefetch(buffer + 10, 0);  // asks for nothing (and does not touch memory)
}

}  // namespace
}  // namespace phui
