#pragma once
// StackTelemetry: every intermediate quantity of one stack step, for plots, logs and
// the web client. Plain data, fixed size, copied out after each step.
#include <array>
#include <cstdint>

#include "vehicles/linalg.hpp"
#include "vehicles/split_result.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// Bit flags of StackTelemetry::flags.
enum StackFlag : uint32_t {
  kFlagBadMeasurement = 1u << 0,   // non-finite measurement: held the last command
  kFlagSplitFallback = 1u << 1,    // split status Degenerate or SolverFailure
  kFlagReferenceLimited = 1u << 2, // admittance speed/accel/offset/geofence limit active
  kFlagMixerSaturated = 1u << 3,   // a rotor hit its speed limit
  kFlagTiltLimited = 1u << 4,      // desired tilt clipped
  kFlagIntegratorClamped = 1u << 5,// anti-windup active
  kFlagDisarmed = 1u << 6,         // motors disabled
  kFlagPoseInvalid = 1u << 7       // pose dropout: observer frozen, hold reference
};

struct StackTelemetry {
  double t_s = 0.0;
  uint32_t flags = 0;

  // 1. residual observer (§5.1): Λ̂_ext = (F̂_ext in H, τ̂_ext in B)
  Vec6 residual = Vec6::Zero();

  // 2. wrench split (§5.2)
  SplitResult split;
  double split_solve_time_us = 0.0;  // wall-clock (0: nothing pressed), NOT deterministic output
  Vec3 F_int_W = Vec3::Zero();       // Σ R_B^W F̂_int_i^B (eq. 38 input)
  Vec3 F_dis_W = Vec3::Zero();       // R_B^W F̂_dis^B (feedforward, eq. 41)

  // 3. admittance (§6.1)
  Vec3 F_a_W = Vec3::Zero();         // low-passed interaction force
  Vec3 p_d_W = Vec3::Zero(), v_d_W = Vec3::Zero(), a_d_W = Vec3::Zero();  // desired
  Vec3 p_a_W = Vec3::Zero(), v_a_W = Vec3::Zero(), a_a_W = Vec3::Zero();  // reference
  double yaw_d_rad = 0.0;            // desired yaw ψ_d
  bool trajectory_done = false;      // the desired trajectory has ended (Land: on the ground)

  // 4-5. tracker (§6.2)
  Vec3 e_p_W = Vec3::Zero(), e_v_W = Vec3::Zero();
  Vec3 e_R = Vec3::Zero(), e_omega = Vec3::Zero();
  Vec3 f_d_W = Vec3::Zero();         // desired force (eq. 41, corrected sign)
  Mat3 R_WB_desired = Mat3::Identity();
  double thrust_cmd_N = 0.0;         // ρ before mixing
  Vec3 torque_cmd_B_Nm = Vec3::Zero();  // τ before mixing

  // 6. mixer
  std::array<double, kNumRotors> rotor_speed_radps{};
  double thrust_mixed_N = 0.0;
  Vec3 torque_mixed_B_Nm = Vec3::Zero();
};

}  // namespace phui
