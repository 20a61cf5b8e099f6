#pragma once
// RingContactModel (PAPER-NOTES §7): how a contact force on the floating ring presses the
// buttons.  (ring geometry, contact force on the ring F_B) => pressing forces f_i >= 0
//
// Model (docs/ring-model.md):
//   The ring is rigid in its plane (z_B = 0, the buttons' plane) and floats on unilateral
//   radial supports: button i can only push the ring outward, i.e. it carries a
//   compression f_i >= 0 along its inward normal N_i. Static balance of the ring in its
//   plane reads
//       Σ_i f_i · N_i = F_inplane,      F_inplane = (F_x, F_y, 0) of the force in B,
//   and is solved with the two buttons whose (in-plane, unit) normals bracket the
//   direction of F_inplane:
//       f_a = (F × N_b)_z / (N_a × N_b)_z,   f_b = (N_a × F)_z / (N_a × N_b)_z  (sine rule)
//   So a push toward the CoM at a button presses only that button; a push between two
//   buttons presses both in the sine-rule ratio; a pull outward (F pointing away from the
//   CoM) presses the buttons on the far side; a tangential force presses the buttons
//   whose normals are parallel to it.
//   The vertical component and every moment go to the ring mounts (the body) and are not
//   sensed: radial supports all pass through the ring centre, so they carry no moment
//   about z_B, and they have no vertical stiffness.
//   If no adjacent pair brackets F (fewer than two buttons, or a gap of π or more between
//   neighbouring normals), the ring would move until it hit a mount; the model then uses
//   nonnegative least squares over all buttons (exact in 2-D by enumeration: every single
//   button and every pair) and reports the unbalanced rest as `unsupported_B_N`.
//   Normals with an out-of-plane component are projected onto the ring plane; a normal
//   with (almost) no in-plane component carries nothing.
//
// Why statics and not a compliant-ring model: with compliant buttons a push at s3 would
// also press s2 and s4 (by cos 45°), contradicting the paper's experiments, where one
// push at a button activates that button alone. The bracketing solution is the
// statically determinate answer of a ring whose supports only engage in the cone that
// contains the load.
//
// Superposition: the model is applied per contact force and the pressing forces summed,
// so two separate hands (e.g. at s4 and s6) press their own buttons.
//
// Every contact still acts on the rigid body through Bullet (the ring is part of the
// vehicle's compound shape); this model only decides what the buttons feel.
// Thread-safety: const methods are safe to call concurrently. Allocation-free after
// construction.
#include <array>

#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct RingLoad {
  std::array<double, kMaxSensors> f_N{};      // pressing force of each button (>= 0)
  Vec3 unsupported_B_N = Vec3::Zero();        // in-plane force no button could balance
  Vec3 to_mounts_B_N = Vec3::Zero();          // force carried by the mounts (z part + rest)
};

class RingContactModel {
 public:
  explicit RingContactModel(const RingParams& ring);

  int n_sensors() const { return n_; }

  // (contact force on the ring in B) => pressing forces added to `load` (accumulates, so
  // several contacts superpose). Non-finite forces are ignored (counted as unsupported 0).
  void add_contact(const Vec3& F_B_N, RingLoad& load) const;

  // Convenience: the load of a single force.
  RingLoad solve(const Vec3& F_B_N) const {
    RingLoad load;
    add_contact(F_B_N, load);
    return load;
  }

 private:
  void nnls_fallback(const Vec3& F_inplane, RingLoad& load) const;

  int n_ = 0;
  int n_usable_ = 0;                          // sensors with an in-plane normal
  std::array<Vec3, kMaxSensors> n_plane_{};   // unit in-plane normals (zero if unusable)
  std::array<int, kMaxSensors> order_{};      // usable sensors sorted by normal angle
  std::array<double, kMaxSensors> angle_{};   // angle of each sorted normal
};

}  // namespace phui
