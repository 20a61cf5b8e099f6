// The fast split runs inside the control step: it must not touch the heap (Jolt-style
// "the update allocates nothing"). Counted with the binary's replacement operator new
// (tests/vehicles/alloc_counter.hpp); a correctness property, not a timing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "tests/vehicles/alloc_counter.hpp"
#include "vehicles/wrench_splitter.hpp"

namespace phui {
namespace {

TEST(WrenchSplitterAllocations, FastSplitDoesNotAllocate) {
  // inputs prepared up front: every subset size, bounds active and not, force sensors,
  // the §7 push, degenerate and empty inputs (their fallback paths must not allocate either)
  RingParams ring = paper_ring();
  ring.sensors[3].kind = SensorKind::ForceSensor;
  ring.sensors[3].bits = 3;
  ring.sensors[3].quantum_N = 0.5;
  SplitterParams params;  // solver Fast by default
  ASSERT_EQ(params.solver, SplitSolver::Fast);

  std::vector<SplitInput> inputs;
  for (int n = 0; n <= 8; ++n) {
    for (int k = 0; k < 8; ++k) {
      SplitInput in;
      const double a = 0.7 * k + 0.3 * n;
      in.R_HB = Ry(0.3 * std::sin(a)) * Rx(0.25 * std::cos(1.3 * a));
      in.r << 2.5 * std::cos(a), 2.5 * std::sin(a), 0.3 * std::cos(2 * a), 0.2 * std::sin(3 * a),
          -0.1 * std::cos(a), 0.05 * k;
      in.n_active = n;
      for (int i = 0; i < n; ++i) {
        in.active[i] = (i + k) % 8;
        in.level[i] = static_cast<uint8_t>(k % 8);
      }
      std::sort(in.active.begin(), in.active.begin() + n);
      inputs.push_back(in);
    }
  }
  SplitInput nan_input = inputs[10];
  nan_input.r[0] = std::numeric_limits<double>::quiet_NaN();
  inputs.push_back(nan_input);
  SplitInput bad_index = inputs[10];
  bad_index.active[0] = 42;
  inputs.push_back(bad_index);

  // warm-up call outside the counted region (nothing lazy should exist, but be fair)
  (void)split_wrench(ring, params, inputs[0]);

  int ok = 0;
  double checksum = 0.0;
  const test::AllocationScope scope;
  for (int rep = 0; rep < 10; ++rep) {
    for (const SplitInput& in : inputs) {
      const SplitResult res = split_wrench(ring, params, in);
      ok += res.status == SplitStatus::Ok;
      checksum += res.objective;
    }
  }
  EXPECT_EQ(scope.count(), 0u) << "heap allocations during " << 10 * inputs.size() << " fast splits";
  EXPECT_EQ(ok, 10 * 8 * 8);  // every non-empty valid input solved (the loop was not vacuous)
  EXPECT_TRUE(std::isfinite(checksum));
}

}  // namespace
}  // namespace phui
