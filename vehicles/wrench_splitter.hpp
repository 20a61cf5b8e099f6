#pragma once
// WrenchSplitter (paper §5.2, eq. 25-37, corrected per PAPER-NOTES §2-4):
// (ring, splitter params, Λ̂_ext, R_B^H, active sensors) => SplitResult
// Splits the estimated external wrench into a disturbance at the CoM and one
// interaction wrench per active sensor, F_int_i^B = f_i N_i, τ_int_i^B = (0, 0, t_i).
#include <array>
#include <cstdint>

#include "vehicles/linalg.hpp"
#include "vehicles/split_result.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct SplitInput {
  Vec6 r = Vec6::Zero();          // Λ̂_ext: F̂_ext in H (N), τ̂_ext in B (N·m)
  Mat3 R_HB = Mat3::Identity();   // R_B^H = R_y(θ) R_x(φ)
  int n_active = 0;
  std::array<int, kMaxSensors> active{};      // 0-based sensor indices, ascending
  std::array<uint8_t, kMaxSensors> level{};   // ForceSensor level q of each active sensor
};

// Allocation-free for SplitSolver::Fast. Never returns NaN: degenerate input gives
// "all disturbance" with status Degenerate.
SplitResult split_wrench(const RingParams& ring, const SplitterParams& params,
                         const SplitInput& input);

}  // namespace phui
