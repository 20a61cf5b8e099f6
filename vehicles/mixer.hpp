#pragma once
// Mixer: (ρ, τ) => rotor speeds, and the (ρ, τ) those speeds really produce.
// (mixer model from VehicleParams, ρ, τ) => (ω_1..ω_4, achievable ρ, τ, saturation)
//
// Rotor i at p_i = (x_i, y_i, 0) in B with spin s_i (+1: counter-clockwise seen from
// above) produces thrust k_f ω_i² along z_B and drag torque −s_i k_m ω_i² about z_B, so
// with u_i = ω_i²
//     ρ = Σ k_f u_i,  τ_x = Σ k_f y_i u_i,  τ_y = −Σ k_f x_i u_i,  τ_z = −Σ s_i k_m u_i,
// i.e. (ρ, τ) = A u with the 4×4 allocation matrix A (X and Plus layouts alike, from
// VehicleParams::rotors).
//
// Saturation, in priority order (each u_i must stay in [ω_min², ω_max²]):
//   1. the collective thrust is clamped to what four rotors can give;
//   2. roll/pitch torque is scaled down (same direction) until it fits at that thrust;
//   3. yaw torque is scaled down until it fits at that thrust and roll/pitch.
// Thrust and roll/pitch are therefore kept exactly whenever they are feasible at all;
// yaw, the axis a quadrotor can least afford and least needs, gives way first.
// Allocation-free.
#include <array>

#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

using Mat4 = Eigen::Matrix4d;
using Vec4 = Eigen::Vector4d;

// Derived once from VehicleParams (constant during a step).
struct MixerModel {
  Mat4 A = Mat4::Zero();      // (ρ, τ_x, τ_y, τ_z) = A · (ω_1², …, ω_4²)
  Mat4 A_inv = Mat4::Zero();  // exact inverse (pseudo-inverse if the layout is singular)
  double u_min = 0.0;         // ω_min² (rad²/s²)
  double u_max = 0.0;         // ω_max²
  bool invertible = false;    // false: the rotor layout cannot produce all four axes
};

MixerModel make_mixer_model(const VehicleParams& p);

struct MixerOutput {
  std::array<double, kNumRotors> rotor_speed_radps{};  // within [ω_min, ω_max]
  double thrust_N = 0.0;                // ρ that these speeds produce (A u)
  Vec3 torque_B_Nm = Vec3::Zero();      // τ that these speeds produce
  double roll_pitch_scale = 1.0;        // fraction of the requested roll/pitch torque kept
  double yaw_scale = 1.0;               // fraction of the requested yaw torque kept
  bool thrust_clamped = false;          // requested ρ outside the rotors' range
  bool saturated = false;               // any of the above limited the request
};

// Non-finite ρ or τ components are treated as zero (and flagged as saturated).
MixerOutput mix(const MixerModel& model, double thrust_N, const Vec3& torque_B_Nm);

// (ρ, τ) produced by given rotor speeds (A ω²): the forward map, for telemetry/tests.
Vec4 wrench_from_rotor_speeds(const MixerModel& model,
                              const std::array<double, kNumRotors>& rotor_speed_radps);

}  // namespace phui
