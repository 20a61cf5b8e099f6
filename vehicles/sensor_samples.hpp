#pragma once
// Raw sensor samples as a backend delivers them (simulated sensors in engine/, or the
// hardware link): the input of StateEstimator. Timestamps are the capture times.
#include "vehicles/linalg.hpp"

namespace phui {

// Motion-capture pose (VICON/OptiTrack-like), world frame W (North-West-Up).
struct PoseSample {
  double t_s = 0.0;              // capture time
  Vec3 p_W_m = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
};

// Inertial measurement: gyro rates and specific force (accelerometer), body frame B.
struct ImuSample {
  double t_s = 0.0;
  Vec3 gyro_B_radps = Vec3::Zero();
  Vec3 accel_B_mps2 = Vec3::Zero();  // specific force: R_WBᵀ (a_W + g e3)
};

}  // namespace phui
