#pragma once
// NED <-> NWU and FRD <-> FLU: the one place where the MAVLink side's frames meet ours.
//
// This project's world W is North-West-Up and its body B is Forward-Left-Up (paper §2);
// PX4 and ArduPilot use North-East-Down for the world and Forward-Right-Down for the body.
// Both pairs differ by the same axis flip T = diag(1, -1, -1) (a rotation by π about x),
// and T = T^T = T^-1, so every conversion is its own inverse:
//   world vectors (position, velocity, acceleration, force):  v_NED = T v_NWU
//   body vectors (rates ω, body forces, torques):             v_FRD = T v_FLU
//   attitude (R maps body into world):                        R_NED_FRD = T R_NWU_FLU T
//   quaternion (w, x, y, z):                                  q_NED_FRD = (w, x, -y, -z)
//   Euler Z-Y-X angles: roll unchanged, pitch and yaw negated (a nose turned +90° in NWU,
//   i.e. toward West, is yaw -90° in NED).
//   6x6 covariances in (x, y, z, roll, pitch, yaw) order:    C_NED = S C_NWU S,
//     S = diag(1, -1, -1, 1, -1, -1)  (small-angle attitude errors flip like body rates)
// Names say which way they go; both directions exist so call sites read right.
#include <array>

#include "vehicles/linalg.hpp"
#include "vehicles/result.hpp"

namespace phui::mavlink {

// world vectors
Vec3 ned_from_nwu(const Vec3& v_NWU);
Vec3 nwu_from_ned(const Vec3& v_NED);
// body vectors
Vec3 frd_from_flu(const Vec3& v_FLU);
Vec3 flu_from_frd(const Vec3& v_FRD);
// attitude
Mat3 R_NED_FRD_from_R_NWU_FLU(const Mat3& R_NWU_FLU);
Mat3 R_NWU_FLU_from_R_NED_FRD(const Mat3& R_NED_FRD);
Eigen::Quaterniond q_NED_FRD_from_q_NWU_FLU(const Eigen::Quaterniond& q_NWU_FLU);
Eigen::Quaterniond q_NWU_FLU_from_q_NED_FRD(const Eigen::Quaterniond& q_NED_FRD);

// MAVLink quaternion fields (w, x, y, z as float) <-> our attitude R_B^W.
// (R_WB in NWU/FLU) => (unit q of FRD in NED, w >= 0)
std::array<float, 4> mavlink_q_from_R_WB(const Mat3& R_WB);
// (q (w, x, y, z) of FRD in NED) => (R_WB in NWU/FLU); an error if q is not finite or its
// norm is far from 1 (|‖q‖ - 1| > 0.1: not a rotation, not mere float rounding).
Result<Mat3> R_WB_from_mavlink_q(const std::array<float, 4>& q_NED_FRD);

// 6x6 symmetric covariance as MAVLink's 21-float upper triangle, row-major, in
// (x, y, z, roll, pitch, yaw) or (vx, vy, vz, rollspeed, pitchspeed, yawspeed) order.
std::array<float, 21> cov_upper_ned_from_nwu(const std::array<float, 21>& cov_NWU);
std::array<float, 21> cov_upper_nwu_from_ned(const std::array<float, 21>& cov_NED);

}  // namespace phui::mavlink
