#pragma once
// Measurement: what a backend (Bullet plant + simulated sensors, or the hardware link)
// delivers to the stack each control tick. The stack never sees the true state.
#include <array>
#include <cstdint>

#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// One ring sensor's reading. PushButton: active only. ForceSensor: level q >= 0
// (q = 0 means below the first quantum; active == (q > 0)).
struct SensorReading {
  bool active = false;
  uint8_t level = 0;
};

// The wrench the rotors actually produced (after motor lag), if the backend knows it.
struct AppliedWrench {
  bool valid = false;
  double thrust_N = 0.0;            // ρ along z_B
  Vec3 torque_B_Nm = Vec3::Zero();  // τ
};

struct Measurement {
  double t_s = 0.0;
  Vec3 p_W_m = Vec3::Zero();         // position of the CoM in W
  Vec3 v_W_mps = Vec3::Zero();       // velocity in W
  Mat3 R_WB = Mat3::Identity();      // attitude R_B^W
  Vec3 omega_B_radps = Vec3::Zero(); // body rates ω_B
  bool pose_valid = true;            // false while the pose stream has dropped out
  int n_sensors = 0;
  std::array<SensorReading, kMaxSensors> ring{};
  AppliedWrench applied;
};

}  // namespace phui
