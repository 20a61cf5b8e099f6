#pragma once
// Disturbances the World applies to a vehicle body, and counts as true disturbance.
// (definition, t, R_WB) => (force F_W at point p_B, free torque τ_B, active?)
//
//  - ConstantWrench: a force in H (yaw-only frame) or W and a torque in B, on [start, end)
//    — paper §7: F_ext = (2, −2, 0) N in H from 8.5 s on.
//  - HangingWeight: a mass on a rope at an attachment point. The rope transmits the
//    weight's gravity m_w·g as a tension along a fixed world direction: straight down
//    (−z), or horizontal through a pulley at an azimuth (paper §8). Pendulum dynamics of
//    the weight are ignored (it hangs still, tension = m_w·g): the paper's weights are
//    light and the hover is steady; a swinging weight would be a separate model.
//    The weight adds no mass to the vehicle (only a force through the rope).
//
// Paper §8 numbers, with g = 9.81 m/s²: 87 g → 0.853 N, 221 g → 2.168 N, 443 g → 4.346 N
// along −z; 0.22 / 1.19 / 2.53 N at azimuth −60° in the XY plane; 27 g at 0.375 m from the
// CoM → 0.0993 N·m about x (arm along y, pull down) or about z (arm along x, horizontal
// pull along y).
#include <cstdint>
#include <limits>
#include <string>
#include <variant>

#include "vehicles/linalg.hpp"

namespace phui {

enum class ForceFrame : uint8_t {
  H,  // horizontal frame: W turned by the vehicle's yaw (paper §2); follows the heading
  W   // world frame
};

struct ConstantWrench {
  Vec3 F_N = Vec3::Zero();        // force at the CoM, in `frame`
  ForceFrame frame = ForceFrame::H;
  Vec3 tau_B_Nm = Vec3::Zero();   // torque in B
  double start_s = 0.0;           // active on [start_s, end_s)
  double end_s = std::numeric_limits<double>::infinity();
};

struct HangingWeight {
  double mass_kg = 0.0;
  Vec3 attachment_B_m = Vec3::Zero();     // rope attachment, from the CoM, body frame
  Vec3 pull_direction_W = -Vec3::UnitZ(); // rope direction from the attachment (unit, W)
  double add_s = 0.0;                     // hanging on [add_s, remove_s)
  double remove_s = std::numeric_limits<double>::infinity();
  double gravity_mps2 = kGravity_mps2;
};

// A weight pulling horizontally through a pulley: direction (cos az, sin az, 0) in W.
HangingWeight pulley_weight(double mass_kg, double azimuth_rad, const Vec3& attachment_B_m = Vec3::Zero(),
                            double add_s = 0.0,
                            double remove_s = std::numeric_limits<double>::infinity());
// The mass whose weight is `force_N` (m = F / g), for specs given as forces (§8: 0.22 N …).
double mass_for_force(double force_N, double gravity_mps2 = kGravity_mps2);

using Disturbance = std::variant<ConstantWrench, HangingWeight>;

// "" when valid, else what is wrong, e.g. "hanging_weight.mass_kg: must be >= 0 (got -1)".
std::string validate_disturbance(const Disturbance& d);

// What the World applies this step (zero when inactive). The force acts at point_B_m
// (apply it there in Bullet: F_W at R_WB·point_B_m from the CoM) plus the free torque
// tau_B_Nm. For scoring, the resultant about the CoM is also given, in the paper's frames.
struct DisturbanceWrench {
  bool active = false;
  Vec3 F_W_N = Vec3::Zero();
  Vec3 point_B_m = Vec3::Zero();        // application point from the CoM (0: at the CoM)
  Vec3 tau_B_Nm = Vec3::Zero();         // free torque (not from the force)
  // resultant about the CoM: F_H = R_z(ψ)ᵀ F_W, τ_B = p_B × (R_WBᵀ F_W) + τ_free
  Vec3 F_H_N = Vec3::Zero();
  Vec3 torque_about_com_B_Nm = Vec3::Zero();
};

// (definition, t, attitude) => the wrench at t.
DisturbanceWrench disturbance_wrench(const ConstantWrench& d, double t_s, const Mat3& R_WB);
DisturbanceWrench disturbance_wrench(const HangingWeight& d, double t_s, const Mat3& R_WB);
DisturbanceWrench disturbance_wrench(const Disturbance& d, double t_s, const Mat3& R_WB);

}  // namespace phui
