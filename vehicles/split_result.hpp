#pragma once
// SplitResult: the external wrench split into disturbance and per-sensor interaction
// (paper §5.2), fixed capacity.
#include <array>
#include <cstdint>

#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

enum class SplitStatus : uint8_t {
  Ok,             // solved
  NoneActive,     // nothing active: everything is disturbance (trivial)
  Degenerate,     // NaN/inf/absurd input: everything is disturbance, flagged
  SolverFailure   // the solver did not converge/returned infeasible: all disturbance
};

const char* to_string(SplitStatus s);

// Eigen's Vec3 default constructor leaves its coefficients uninitialised, so `{}` on an
// array of them does not zero it: entries beyond n_active would hold garbage.
inline std::array<Vec3, kMaxSensors> zero_vec3s() {
  std::array<Vec3, kMaxSensors> a;
  a.fill(Vec3::Zero());
  return a;
}

struct SplitResult {
  SplitStatus status = SplitStatus::NoneActive;
  Vec3 F_dis_B = Vec3::Zero();     // F̂_dis^B
  Vec3 tau_dis_B = Vec3::Zero();   // τ̂_dis^B
  int n_active = 0;
  std::array<int, kMaxSensors> sensor{};          // 0-based index of each active sensor
  std::array<Vec3, kMaxSensors> F_int_B = zero_vec3s();  // F̂_int_i^B = f_i N_i (0 beyond n_active)
  std::array<double, kMaxSensors> tau_int_z_B{};  // t_i (Remark 2)
  Vec3 F_int_H = Vec3::Zero();     // resultant Σ R_B^H F̂_int_i^B
  Vec3 tau_int_B = Vec3::Zero();   // resultant Σ (p_i × F̂_int_i^B + t_i e3)
  double objective = 0.0;          // w‖Λ_dis‖² + Σ‖Λ_int_i‖²
  int iterations = 0;
};

// out = in, writing only the per-sensor entries below max(out.n_active, in.n_active): every
// SplitResult holds zeros beyond its n_active (split_wrench's contract), so the rest already
// agree. A result kept in memory that is not in cache (the World's snapshots) is then
// rewritten in a few cache lines instead of all 704 bytes.
void assign_split_result(SplitResult& out, const SplitResult& in);

}  // namespace phui
