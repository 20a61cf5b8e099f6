#pragma once
// Command: what the stack asks of a backend each control tick. A Bullet plant uses
// rotor_speed_radps; a PX4 link uses the desired attitude and thrust; the paper's own
// firmware mode uses thrust and torques.
#include <array>

#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct Command {
  std::array<double, kNumRotors> rotor_speed_radps{};  // mixer output (saturated)
  double thrust_N = 0.0;               // ρ actually achievable after mixing
  Vec3 torque_B_Nm = Vec3::Zero();     // τ actually achievable after mixing
  Mat3 R_WB_desired = Mat3::Identity();  // R_Bd^W from the tracker (eq. 42-43)
  Vec3 omega_B_desired_radps = Vec3::Zero();
  bool motors_enabled = false;         // false: the backend must stop the rotors
};

}  // namespace phui
