#pragma once
// Heap-allocation counter for tests (shared by every test of the test_vehicles binary).
// The replacement global operator new/delete live in alloc_counter.cpp (exactly one
// translation unit of the binary); tests only include this header and read the counter:
//
//   const auto before = phui::test::allocation_count();
//   stack.step(m, dt);
//   EXPECT_EQ(phui::test::allocation_count() - before, 0u);
//
// The count covers every thread of the process (relaxed atomic), so measure regions in
// which no other thread of the test allocates.
#include <atomic>
#include <cstdint>

namespace phui::test {

// Number of calls of any global operator new / new[] (all overloads) since start-up.
std::uint64_t allocation_count();

// RAII helper: allocations made between construction and count().
class AllocationScope {
 public:
  AllocationScope() : start_(allocation_count()) {}
  std::uint64_t count() const { return allocation_count() - start_; }

 private:
  std::uint64_t start_;
};

}  // namespace phui::test
