#pragma once
// Admittance (paper §6.1, eq. 38-40, PAPER-NOTES §5), with reference limits:
// (admittance params, Σ R_B^W F̂_int_i^B, desired p_d/ṗ_d/p̈_d, dt) => reference p_a/ṗ_a/p̈_a
//
//   F_a = lowpass(Σ R_B^W F̂_int_i^B)                                         (eq. 38)
//   μ p̈_a = F_a + Δ(ṗ_d − ṗ_a) + Σ(p_d − p_a) + μ p̈_d,  Δ = δ I3, Σ = σ I3   (eq. 39-40)
//
// Integration. With the deviation e = p_a − p_d eq. 39 is the linear system
// μ ë + Δ ė + Σ e = F_a, which is integrated exactly per axis (matrix exponential, F_a
// held over the step). p_a = p_d + e then follows p_d exactly when no force acts: with
// σ = 0 a numerically integrated p̈_a would drift away from a moving p_d for good.
// F_a is held at its end-of-step value, a timing offset of dt/2 (1 ms at 500 Hz) against
// the continuous cascade; the transition matrix is cached per (dt, μ, δ, σ).
//
// Limits (a push must never command something unsafe; the paper leaves this open), in
// this order, each raising `limited`:
//   1. input: non-finite force → zero (and `bad_input`); |F| above kMaxInputForce_N → scaled;
//   2. braking: the velocity towards the offset limit / a geofence wall is capped so
//      that the reference can always stop before it at a_lim/2 (the discrete form of
//      v <= sqrt(2·a·distance));
//   3. acceleration: the reference velocity changes by at most a_lim·dt per step, with
//      a_lim = max(max_accel, |p̈_d|) (the trajectory's own acceleration is never cut);
//   4. speed: |ṗ_a| <= v_lim = max(max_speed, |ṗ_d|) — the ABSOLUTE speed, a safety
//      property (a push cannot make the vehicle faster than max_speed), but never below
//      the trajectory's own speed so that an unpushed trajectory is followed unchanged;
//   5. offset |p_a − p_d| <= max_offset and geofence box: position clamped, the outward
//      component of velocity and acceleration removed (after 2. this rarely acts);
//   6. |p̈_a| <= a_lim (the reported acceleration, consistent with the limits above).
// When a velocity limit acts, p_a is re-integrated from the limited velocity (trapezoid).
// Allocation-free; never returns NaN.
#include <array>

#include "vehicles/linalg.hpp"
#include "vehicles/low_pass_filter.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

struct AdmittanceInput {
  Vec3 F_int_W_N = Vec3::Zero();    // Σ R_B^W F̂_int_i^B (eq. 38 input)
  Vec3 p_d_W_m = Vec3::Zero();      // desired trajectory
  Vec3 v_d_W_mps = Vec3::Zero();
  Vec3 a_d_W_mps2 = Vec3::Zero();
};

struct AdmittanceOutput {
  Vec3 F_a_W_N = Vec3::Zero();      // low-passed interaction force
  Vec3 p_a_W_m = Vec3::Zero();      // reference for the tracker
  Vec3 v_a_W_mps = Vec3::Zero();
  Vec3 a_a_W_mps2 = Vec3::Zero();
  bool limited = false;             // any reference limit acted (kFlagReferenceLimited)
  bool bad_input = false;           // the force was not finite and was replaced by zero
};

class Admittance {
 public:
  // Input forces above this magnitude are scaled down to it (a human cannot push
  // harder; it keeps every intermediate finite).
  static constexpr double kMaxInputForce_N = 1e4;

  // Reference at (p_a, v_a) relative to the desired state, filter at rest (F_a = 0).
  void reset(const Vec3& p_a_W_m, const Vec3& v_a_W_mps, const AdmittanceInput& desired);

  // One step of dt_s. dt_s <= 0 or non-finite returns the previous output.
  const AdmittanceOutput& step(const AdmittanceParams& params, const AdmittanceInput& in,
                               double dt_s);

  // Disarmed: the reference sits at the measured position at rest, filter cleared, so
  // that arming starts from where the vehicle is (no jump).
  const AdmittanceOutput& follow(const Vec3& p_W_m, const AdmittanceInput& desired);

  // Pose dropout: the reference stays where it is, at rest; the deviation from p_d is
  // kept consistent so that the reference resumes from there.
  const AdmittanceOutput& hold(const AdmittanceInput& desired);

  // The desired trajectory was replaced: keep p_a and ṗ_a where they are and re-express
  // the deviation relative to the new desired state (no jump of the reference).
  void rebase(const AdmittanceInput& desired);

  const AdmittanceOutput& output() const { return out_; }
  const Vec3& deviation_W_m() const { return e_W_m_; }  // p_a − p_d

 private:
  // exp of the per-axis system matrix for the last (dt, μ, δ, σ): recomputed only when
  // those change (a matrix exponential costs ~1 µs per axis); an axis whose (μ, δ, σ) equal
  // an earlier axis's uses that axis's entry
  struct Transition {
    double dt = -1.0, mu = 0.0, delta = 0.0, sigma = 0.0;
    Mat3 E = Mat3::Identity();
  };
  std::array<Transition, 3> transition_{};

  LowPassFilter filter_;
  Vec3 e_W_m_ = Vec3::Zero();     // p_a − p_d
  Vec3 de_W_mps_ = Vec3::Zero();  // ṗ_a − ṗ_d
  AdmittanceOutput out_;          // last output (p_a, ṗ_a of the previous step)
};

}  // namespace phui
