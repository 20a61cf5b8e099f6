#pragma once
// Heap-allocation counter of the phui binary (used by `phui stress` to verify that the
// steady-state step allocates nothing). The replacement global operator new/delete live in
// alloc_counter.cpp, the one translation unit that defines them; the cost is one relaxed
// atomic increment per allocation, for every subcommand.
#include <cstdint>

namespace phui::cli {

// Calls of any global operator new / new[] (all overloads) since start-up, over all
// threads. (Bullet's allocations are counted by engine/bullet_heap.hpp.)
std::uint64_t allocation_count();

}  // namespace phui::cli
