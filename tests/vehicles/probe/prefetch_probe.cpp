// Probe for the ctest `prefetch_hints_emitted` (tests/CMakeLists.txt): functions that only
// give cache hints, compiled with the project's flags. The check disassembles this object
// and fails when any of them lost its prefetch instructions: a compiler that deems a
// hint-only function free of effects deletes its body (GCC 12 at -O3 did, for an earlier
// vehicles/prefetch.hpp), and nothing else would notice but the clock.
#include <cstddef>

#include "vehicles/prefetch.hpp"

namespace phui::probe {

struct alignas(64) Object {
  double head[20];
  double tail;
};

void hint_block(const void* p, std::size_t bytes) { prefetch(p, bytes); }
void hint_members(const Object* o) { prefetch_range(o, &o->tail); }
void hint_object(const Object* o) { prefetch_object(o); }

}  // namespace phui::probe
