#pragma once
// Imu: a MEMS gyro + accelerometer for one simulated vehicle.
// (t, true ω_B, true a_W, true R_WB every physics step) => (ImuSamples at rate_Hz with
// white noise, random-walk bias and a constant turn-on bias)
//
// Model, per sample k at t_k (discrete form of the continuous model used by Kalibr /
// rotors_simulator; Δt = 1/rate_Hz):
//   gyro_B  = ω_B + b_g + (σ_g / √Δt)·n
//   accel_B = R_WBᵀ (a_W + g e3) + b_a + (σ_a / √Δt)·n     (specific force; NWU, z up)
//   b_g(0) ~ N(0, σ_bg0² I3), b_a(0) ~ N(0, σ_ba0² I3)
// with σ_g, σ_a the white-noise densities and σ_bg, σ_ba the bias random walks, which
// advance after every K-th sample (K = bias_update_every_samples, default 10):
//   b_g ← b_g + σ_bg·√(KΔt)·n',   b_a ← b_a + σ_ba·√(KΔt)·n'
// That is the per-sample random walk (K = 1) observed every K samples, held in between:
// Var(b(t) − b(0)) = σ_b² t at each update, as before. Held, the bias misses at most
// σ_b·√(KΔt) of drift, 6e-6 rad/s and 1.4e-4 m/s² at the defaults (500 Hz, K = 10),
// against white noise of 5.8e-3 rad/s and 0.27 m/s² per sample; and a sample draws 6
// normals instead of 12 (the draws were 40 % of a sample's cost).
//
// Sampling (average_physics_steps, default true): sample k is the mean of the truth over
// the physics steps since sample k−1 (those with t_{k−1} < t ≤ t_k, t_k the first physics
// step with t ≥ its slot), stamped with the mean of their times: a boxcar decimation
// filter, as a MEMS IMU's digital low-pass before its output data rate. At the default
// 500 Hz output and 1 kHz physics a sample averages two steps and is stamped half a step
// before the second (the mean of a linearly varying signal is its value there). No motion
// is lost between samples: a 1 ms impact's velocity change is in the accelerometer's
// mean, where a point sample at 500 Hz would miss every other one. The white noise is
// drawn per output sample at σ/√Δt, Δt = 1/rate_Hz: the same as the mean of the 1 kHz
// samples' noise (σ/√(1 ms)/√2). With one physics step per sample (rate_Hz = the physics
// rate) or average_physics_steps false, a sample is the truth at its physics step (a
// zero-order hold), bit for bit the point sampling of before. No latency: the onboard
// IMU is read synchronously. The default output rate is the stack's control rate, at
// which the estimate is read: the estimator takes one sample per control tick. Its error
// in the paper scenarios is that of 1 kHz point samples (docs/performance.md §2,
// session 18).
//
// Default densities: MPU-6000 datasheet × 3 for in-flight vibration (chosen; the paper's
// MK-Quadro IMU is analog, ±2 g / ±300 °/s, and its noise is not given):
//   gyro  0.005 °/s/√Hz (datasheet) = 8.7e-5 rad/s/√Hz  → 2.6e-4 rad/s/√Hz
//   accel 400 µg/√Hz    (datasheet) = 3.9e-3 m/s²/√Hz   → 1.2e-2 m/s²/√Hz
// Bias random walks and turn-on biases (after the usual start-up calibration) are chosen
// in the range of rotors_simulator's ADIS16448 model.
// Deterministic given the seed; allocation-free. Not thread-safe: one per vehicle.
#include <cstdint>
#include <string>

#include "engine/rng.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/sensor_samples.hpp"

namespace phui {

struct ImuParams {
  // output data rate; default 500 Hz = the stack's control rate, which reads the estimate
  double rate_Hz = 500.0;
  // a sample is the mean of the physics steps since the previous one (false: the truth at
  // the sample's step)
  bool average_physics_steps = true;
  double start_time_s = 0.0;  // time of the first sample slot
  bool noise_enabled = true;  // false: exact truth (biases and noise all zero)
  double gravity_mps2 = kGravity_mps2;

  double gyro_noise_density_radps_per_sqrtHz = 2.6e-4;  // σ_g
  double gyro_bias_random_walk_radps2_per_sqrtHz = 4.0e-5;  // σ_bg
  double gyro_initial_bias_sigma_radps = 0.0087;  // σ_bg0 (0.5 °/s residual after calibration)

  double accel_noise_density_mps2_per_sqrtHz = 1.2e-2;  // σ_a
  double accel_bias_random_walk_mps3_per_sqrtHz = 1.0e-3;  // σ_ba
  double accel_initial_bias_sigma_mps2 = 0.1;  // σ_ba0 (≈ 10 mg)

  int bias_update_every_samples = 10;  // K: the bias random walks advance every K samples
};

// "" when valid, else what is wrong, e.g. "imu.rate_Hz: must be > 0 (got 0)".
std::string validate_imu_params(const ImuParams& p);

class alignas(64) Imu {
 public:
  // Throws std::invalid_argument with validate_imu_params()'s message on bad params.
  // seed: typically derive_seed(world_seed, stream::kImu, vehicle_key).
  Imu(const ImuParams& params, uint64_t seed);

  // One physics step: returns true and fills `out` when a sample slot is due at t.
  // Time must not go backwards and the truth must be finite; otherwise returns false
  // (counted in rejected_inputs()).
  bool step(double t_s, const Vec3& omega_B_radps, const Vec3& a_W_mps2, const Mat3& R_WB,
            ImuSample& out);

  // The current true biases (ground truth, for scoring the estimator).
  const Vec3& gyro_bias_B_radps() const { return b_g_; }
  const Vec3& accel_bias_B_mps2() const { return b_a_; }

  const ImuParams& params() const { return params_; }
  double gravity_mps2() const { return gravity_mps2_; }  // params().gravity_mps2, on step()'s lines
  // Cache hint (vehicles/prefetch.hpp; changes nothing): the lines step() touches.
  void prefetch_state() const;
  int64_t sample_count() const { return n_samples_; }
  int64_t rejected_inputs() const { return n_rejected_; }

 private:
  // Layout (the class is 64-byte aligned; what step() reads is copied out of params_,
  // which only the constructor and params() read, after four lines): line 0 what every
  // physics step reads and writes; line 1 the sums it adds to and the white-noise σ; lines
  // 2–3 what only a sample touches. A step between samples touches two lines, a sample four.
  double start_time_s_ = 0.0;   // params_.start_time_s
  double period_s_ = 0.0;
  double gravity_mps2_ = 0.0;   // params_.gravity_mps2
  double last_t_s_ = -1e300;
  int64_t next_slot_ = 0;
  // the truth summed over the physics steps since the last sample, n_sum_ of them (without
  // average_, the sample's step alone)
  double sum_t_s_ = 0.0;
  int n_sum_ = 0;
  bool average_ = true;         // params_.average_physics_steps
  bool noise_enabled_ = true;   // params_.noise_enabled
  Vec3 sum_omega_B_radps_ = Vec3::Zero();
  Vec3 sum_f_B_mps2_ = Vec3::Zero();
  double sigma_g_d_ = 0.0, sigma_a_d_ = 0.0;    // discrete white-noise σ per sample
  Rng rng_;
  Vec3 b_g_ = Vec3::Zero();
  int bias_every_ = 1;          // params_.bias_update_every_samples
  int samples_to_bias_step_ = 1;  // samples until the biases next advance (after that one)
  Vec3 b_a_ = Vec3::Zero();
  int64_t n_samples_ = 0;
  double sigma_bg_d_ = 0.0, sigma_ba_d_ = 0.0;  // discrete bias increment σ per update
  int64_t n_rejected_ = 0;
  ImuParams params_;
};

}  // namespace phui
