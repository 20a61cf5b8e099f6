#pragma once
// ResidualObserver (paper §5.1, eq. 15-24, in the corrected frames of PAPER-NOTES §1):
// (mass, inertia, K_I; velocity, attitude, body rates, applied wrench, dt) => Λ̂_ext
// Λ̂_ext = (F̂_ext in H, τ̂_ext in B). Each component follows the true external wrench
// through the first-order low-pass K_I/(s + K_I) (eq. 22). Allocation-free.
//
// Frames. The translational residual is integrated in W with Q_t = m·ṗ_W and integrand
// ρ·R_B^W e3 − m·g·e3 + r_t; the estimate is rotated into H afterwards,
// F̂_ext^H = R_z(ψ)ᵀ r_t. (The paper's form with ṗ_H drops the ψ̇ × ṗ_H term of the
// yaw-rotating frame and is biased whenever the vehicle yaws while moving.) The
// rotational residual uses Q_r = I_B·ω_B with integrand τ − ω×(I_B ω) + r_r
// (eq. 19 with Cᵀζ = −ω×Iω).
//
// Discretisation. Eq. 20, r = K_I (Q − Q(0) − ∫(u + r)), with u the known integrand,
// is equivalent to ṙ = K_I (Λ_ext − r) (eq. 21). Over one step, the momentum balance
// gives the mean external wrench exactly from measured momenta,
//     Λ̄ = (Q_k+1 − Q_k − ∫u dt) / dt            (∫u by the trapezoidal rule),
// and eq. 21 is integrated exactly for Λ_ext held at Λ̄ over the step:
//     r_k+1 = e^{−K_I dt} r_k + (1 − e^{−K_I dt}) Λ̄.
// This is eq. 20 with the integral of r evaluated exactly, so for a constant true wrench
// the step response is 1 − e^{−K_I t} at every sample, independent of dt. Q(0) is the
// momentum of the sample given to reset(): starting with a nonzero velocity gives no
// transient.
#include "vehicles/linalg.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// One sample of what the observer needs. The wrench is the one that acted over the
// interval since the previous sample (its mean): the commanded/achievable (ρ, τ) held by
// the zero-order hold, or the average of two measured applied wrenches.
struct ObserverInput {
  Vec3 v_W_mps = Vec3::Zero();        // ṗ_W
  Mat3 R_WB = Mat3::Identity();       // R_B^W
  Vec3 omega_B_radps = Vec3::Zero();  // ω_B
  double thrust_N = 0.0;              // ρ over the interval
  Vec3 torque_B_Nm = Vec3::Zero();    // τ over the interval
};

class ResidualObserver {
 public:
  // r = 0 and Q(0) = momentum of `in` (eq. 20 with the initial momentum subtracted).
  void reset(const VehicleParams& p, const ObserverInput& in);

  // Keep r but take `in` as the new momentum reference: used after a gap in which the
  // observer could not integrate (pose dropout, bad measurement).
  void reanchor(const VehicleParams& p, const ObserverInput& in);

  // One step of dt_s from the previous sample to `in`. Returns false (and changes
  // nothing) for dt_s <= 0, non-finite input, or before the first reset().
  bool step(const VehicleParams& p, const ObserverInput& in, double dt_s);

  // Λ̂_ext = (R_z(ψ)ᵀ r_t, r_r): force in H (N), torque in B (N·m)   (eq. 24)
  Vec6 estimate() const;
  const Vec3& F_ext_W() const { return r_t_W_; }     // r_t, the force estimate in W
  const Vec3& tau_ext_B() const { return r_r_B_; }   // r_r
  bool initialised() const { return initialised_; }

 private:
  void anchor(const VehicleParams& p, const ObserverInput& in);

  bool initialised_ = false;
  Vec3 r_t_W_ = Vec3::Zero();      // translational residual, W
  Vec3 r_r_B_ = Vec3::Zero();      // rotational residual, B
  Vec3 Q_t_W_prev_ = Vec3::Zero(); // m·ṗ_W at the previous sample
  Vec3 Q_r_B_prev_ = Vec3::Zero(); // I_B·ω_B at the previous sample
  Vec3 z_B_W_prev_ = Vec3::UnitZ();    // R_B^W e3 at the previous sample
  Vec3 gyro_B_prev_ = Vec3::Zero();    // ω × I ω at the previous sample
  Mat3 R_WH_ = Mat3::Identity();       // R_z(ψ) of the latest sample
  double beta_dt_ = -1.0;              // e^{−K_I dt} cached for this dt and K_I
  Vec6 beta_K_ = Vec6::Zero();
  Vec6 beta_ = Vec6::Zero();
};

}  // namespace phui
