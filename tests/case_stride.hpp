#pragma once
// case_stride(): how many cases of a long randomised test to step over per case run.
// 1 in normal builds (every case). Under the sanitizers (PHUI_SANITIZE, ~20x slower, and
// CGAL's exact arithmetic much more) every 20th case: those runs look for memory errors and
// undefined behaviour on the same code paths; the statistics (ten thousand cases, bound
// coverage counts) are asserted in full by the normal build, which CI runs first.
//   for (int c = 0; c < 10000; c += case_stride()) ...
//   EXPECT_GT(hits, 2000 / case_stride());
namespace phui::test {

#ifdef PHUI_SANITIZE
constexpr int case_stride() { return 20; }
#else
constexpr int case_stride() { return 1; }
#endif

}  // namespace phui::test
