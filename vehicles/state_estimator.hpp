#pragma once
// StateEstimator: turns raw sensor samples into the state part of the stack's Measurement.
// (ImuSamples, delayed PoseSamples) => (p_W, v_W, R_WB, ω_B, a_W, pose_valid at time t)
//
// Two filters share the IMU stream:
//  - translation: a linear (time-varying) Kalman filter on x = (p_W, v_W, b_a,B), the
//    accelerometer rotated into W as input,  p̈_W = R_WB (f_B − b_a) − g e3 + w,
//    mocap position as the measurement;
//  - attitude: a multiplicative EKF on (R_WB, b_g,B) with the error R = R̂·Exp(δθ),
//    gyro ω_B − b_g as input, mocap attitude as the measurement z = Log(R̂ᵀ R_meas).
// ω_B = gyro − b̂_g (optionally low-passed). The filters are kept separate (the attitude
// error's effect on the rotated accelerometer, g·δθ ≈ 2 mm/s² at default noise, is left
// to the accelerometer-bias state): each is small, fixed-size and allocation-free.
//
// Latency (why a delayed core + output predictor): a PoseSample carries its capture time,
// which is in the past when it arrives. The filter "core" (mean + covariance) runs at the
// capture time of the newest pose, i.e. behind real time; IMU samples newer than the core
// wait in a fixed ring buffer. On a pose the core consumes the buffered IMU samples up to
// the capture time (splitting the IMU interval that straddles it), applies the update,
// and the output is re-propagated (mean only) through the remaining buffered samples to
// now. This is exactly the Kalman filter of an in-order measurement stream, without
// storing a covariance per IMU sample (the alternative, a state+covariance history that is
// rewound, costs ~1 kB per entry). The core never lags more than max_pose_delay_s: older
// IMU samples are consumed anyway, and poses older than the core are rejected (counted).
// The output's mean after each of the newest kEstimatorMeanCache buffered samples is kept:
// it is what the core's mean becomes when it consumes that sample (the same function from
// the same state), so the core copies it instead of propagating the sample again.
//
// Integration: trapezoidal over each IMU interval (rotation with the mean rate, position
// exact for linearly varying acceleration). The covariance is not propagated per IMU
// sample: the transition of each sample is multiplied into 3×3 accumulators (the bias
// coupling of p and v, the attitude error transition), and P ← F P Fᵀ + Q is applied once
// before each pose update. That product is exact; Q is exact too for the isotropic white
// accelerometer and gyro noise (only the bias random walk's cross terms over one pose
// interval, O(q_b T³), are approximated). It costs ~8× less than a 9×9 update at 1 kHz.
// Without IMU samples for imu_timeout_s the
// filters predict with zero acceleration and zero rate and inflated process noise
// (pose-only fallback; ω_B is then reported as 0).
//
// PassThrough mode: on_truth() in, the same values out, bit-exact (noise-free tests).
// Pure C++ (no Bullet): used by the simulated and the hardware backends alike.
// Allocation-free after construction. Not thread-safe: one per vehicle.
#include <array>
#include <cstdint>
#include <string>

#include "vehicles/linalg.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/sensor_samples.hpp"

namespace phui {

inline constexpr int kEstimatorImuBuffer = 128;  // IMU samples newer than the core
// output means kept for the core, one per buffer slot modulo this (the newest samples);
// a divisor of kEstimatorImuBuffer
inline constexpr int kEstimatorMeanCache = 32;
static_assert(kEstimatorImuBuffer % kEstimatorMeanCache == 0);

enum class EstimatorMode : uint8_t {
  Filter,      // Kalman filters on ImuSample/PoseSample
  PassThrough  // truth in (on_truth), truth out
};

// Defaults match the default sensors (engine/imu.hpp, engine/motion_capture.hpp).
struct StateEstimatorParams {
  EstimatorMode mode = EstimatorMode::Filter;
  double gravity_mps2 = kGravity_mps2;

  // sensor noise model (continuous densities, as in ImuParams)
  double accel_noise_density_mps2_per_sqrtHz = 1.2e-2;
  double accel_bias_random_walk_mps3_per_sqrtHz = 1.0e-3;
  double gyro_noise_density_radps_per_sqrtHz = 2.6e-4;
  double gyro_bias_random_walk_radps2_per_sqrtHz = 4.0e-5;
  double pose_position_sigma_m = 0.0005;            // per axis
  double pose_attitude_sigma_rad = 0.1 * kPi / 180.0;  // per axis, body-frame rotation

  // uncertainty at initialisation (first pose: p, R from the pose, v = 0, biases 0)
  double init_velocity_sigma_mps = 1.0;
  // … and when started at a known state (start_at: p, v, R known, biases 0). Small, so that
  // the first poses do not turn their noise into velocity: with σ_v = 1 m/s a pose 1 ms after
  // the start moves v by K_v·σ_p, K_v = σ_v² dt / (2σ_p² + σ_v² dt²) ≈ 670 /s: 0.3 m/s per axis.
  double known_velocity_sigma_mps = 0.01;
  double init_accel_bias_sigma_mps2 = 0.2;
  double init_gyro_bias_sigma_radps = 0.02;

  // timing
  bool compensate_latency = true;  // false: apply each pose as if captured on arrival
  double max_pose_delay_s = 0.05;  // oldest capture age handled; must cover the latency
  double pose_timeout_s = 0.1;     // pose_valid = false this long after the last capture
  double imu_timeout_s = 0.05;     // IMU gap above this → pose-only prediction
  double max_extrapolation_s = 0.05;  // estimate(t) predicts at most this beyond the data

  // pose-only fallback process noise (white acceleration / rate), used without IMU.
  // Chosen: q = 0.5 gives σ_v ≈ 0.075 m/s from 0.5 mm / 120 Hz poses with a bandwidth of
  // (q/r)^(1/4) ≈ 120 rad/s — coarse (m·K_I·σ_v ≈ 0.6 N of observer noise): a fallback only.
  double pose_only_accel_psd_m2ps3 = 0.5;    // (m/s²)²/Hz
  double pose_only_gyro_psd_rad2ps = 1.0;    // (rad/s)²/Hz

  // optional first-order low-pass of the reported ω_B and a_W (0 = off: no lag)
  double omega_lowpass_Hz = 0.0;
  double accel_lowpass_Hz = 0.0;
};

// "" when valid, else what is wrong, e.g. "estimator.pose_timeout_s: must be > 0 (got 0)".
std::string validate_state_estimator_params(const StateEstimatorParams& p);

struct StateEstimate {
  double t_s = 0.0;
  Vec3 p_W_m = Vec3::Zero();
  Vec3 v_W_mps = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 omega_B_radps = Vec3::Zero();
  Vec3 accel_W_mps2 = Vec3::Zero();  // p̈_W (gravity removed)
  bool pose_valid = false;           // false before the first pose and after pose_timeout_s
  // diagnostics (zero in PassThrough)
  Vec3 gyro_bias_B_radps = Vec3::Zero();
  Vec3 accel_bias_B_mps2 = Vec3::Zero();
};

// Copies the estimate into the state fields of a Measurement (t, p, v, R, ω, pose_valid).
void write_state(const StateEstimate& e, Measurement& m);

struct StateEstimatorStats {
  int64_t imu_accepted = 0;
  int64_t imu_rejected = 0;        // non-finite or not strictly increasing in time
  int64_t pose_accepted = 0;
  int64_t pose_rejected_bad = 0;   // non-finite, or R_WB not a rotation
  int64_t pose_rejected_old = 0;   // capture time older than the core (> max_pose_delay_s)
  int64_t imu_forced_core = 0;     // IMU buffer overflowed and pushed the core forward
  int64_t core_means_reused = 0;   // IMU samples the core consumed with the output's mean
  int64_t core_means_computed = 0; // … and with its own propagation (cache overwritten)
};

class StateEstimator {
 public:
  // Throws std::invalid_argument with validate_state_estimator_params()'s message.
  explicit StateEstimator(const StateEstimatorParams& params = {});

  // Back to "no data yet" (keeps params).
  void reset();

  // Feed samples in arrival order. Bad samples are rejected and counted (stats()).
  void on_imu(const ImuSample& s);
  void on_pose(const PoseSample& s);
  // PassThrough mode only (ignored in Filter mode): the true state at truth.t_s.
  void on_truth(const StateEstimate& truth);
  // Starts at a known state (a simulation's initial condition, an on-ground start): p, v,
  // R from `known` at known.t_s, biases 0; σ of a pose for p and R, known_velocity_sigma_mps
  // for v. Replaces any earlier state; buffered IMU samples up to known.t_s are dropped.
  // PassThrough: the same as on_truth.
  void start_at(const StateEstimate& known);

  // The estimate at time t (normally "now"): the newest state, predicted forward with the
  // last IMU sample by at most max_extrapolation_s (never backwards). Never NaN.
  StateEstimate estimate(double t_s) const;

  // 1-σ uncertainty of the core filter at core_time_s() (per axis; diagnostics and tests).
  Vec3 position_sigma_m() const;
  Vec3 velocity_sigma_mps() const;
  Vec3 attitude_sigma_rad() const;
  Vec3 gyro_bias_sigma_radps() const;

  bool initialized() const { return initialized_; }
  double core_time_s() const { return core_.t; }
  const StateEstimatorStats& stats() const { return stats_; }
  const StateEstimatorParams& params() const { return params_; }

  // Cache hints (never change a result): prefetch_state() asks for what every IMU sample
  // touches (parameters, output, bookkeeping, the core's time and biases; the truth in
  // PassThrough); prefetch_buffer(n), once that is in cache, for the buffer slots and the
  // kept output means that the next n IMU samples write; prefetch_update(), once that is
  // in cache, for
  // what a pose arriving now touches besides: the core's mean and covariance, the
  // parameters and the buffered samples.
  void prefetch_state() const;
  void prefetch_buffer(int n_samples) const;
  void prefetch_update() const;

 private:
  using Mat9 = Eigen::Matrix<double, 9, 9>;

  struct Input {  // raw IMU values at a time (interpolated), valid == from a real sample
    Vec3 gyro_B = Vec3::Zero();
    Vec3 accel_B = Vec3::Zero();
    bool valid = false;
  };
  // Transition accumulated since the covariance was last propagated (exact product of the
  // per-sample transitions):  p ← p + T v + G_p b_a,  v ← v + G_v b_a,
  // δθ ← Φ_θθ δθ + Φ_θb δb_g.  The attitude part is kept in closed form: with R_k the
  // attitude after sample k, Φ_θθ = Exp(ω̄_n dt)ᵀ⋯Exp(ω̄_1 dt)ᵀ = R_nᵀ R_0 and
  // Φ_θb = −Σ_k dt_k R_nᵀ R_k, so a sample adds dt_k R_k to `dtR_sum` (9 products, not 54).
  struct Pending {
    double T = 0.0;
    bool use_imu = true;
    Mat3 G_p = Mat3::Zero(), G_v = Mat3::Zero();
    Mat3 R_start = Mat3::Identity();  // R_0: the attitude where the first IMU interval began
    Mat3 dtR_sum = Mat3::Zero();      // Σ dt_k R_k
  };
  // (time, mean, velocity σ) => initialised core and output; IMU samples up to t0 dropped
  void initialize(double t0, const Vec3& p_W_m, const Vec3& v_W_mps, const Mat3& R_WB, double sigma_v_mps);

  struct Core {  // the delayed filter: mean at time t, covariance at t − pending.T
    // read for every IMU sample (the output's propagation uses the biases)
    double t = 0.0;
    Vec3 b_a = Vec3::Zero(), b_g = Vec3::Zero();
    Input u;  // IMU input at t
    // read when the core moves (poses, a full buffer): prefetch_update()
    Vec3 p = Vec3::Zero(), v = Vec3::Zero();
    Mat3 R = Mat3::Identity();
    Mat9 P_t = Mat9::Zero();  // (p, v, b_a)
    Mat6 P_r = Mat6::Zero();  // (δθ, b_g)
    Pending pending;
  };
  struct Output {  // mean only, at the newest IMU time
    double t = 0.0;
    Vec3 p = Vec3::Zero(), v = Vec3::Zero();
    Mat3 R = Mat3::Identity();
    Input u;
  };
  // The output's mean after a buffered IMU sample. The output is the core's mean
  // re-propagated through the buffered samples by the same function from the same state,
  // so when the core consumes a sample its mean is exactly this (bit for bit): it is
  // copied, not propagated a second time (propagate_mean, ~300 instructions).
  struct alignas(64) Mean {  // 120 bytes on exactly two cache lines
    Vec3 p = Vec3::Zero(), v = Vec3::Zero();
    Mat3 R = Mat3::Identity();
  };

  static Input input_of(const ImuSample& s) { return Input{s.gyro_B_radps, s.accel_B_mps2, true}; }
  bool interval_uses_imu(const Input& a, const Input& b, double span_s) const;
  // (dt, inputs at both ends) => p, v, R advanced by dt with the core's biases
  void propagate_mean(double dt, const Input& a, const Input& b, bool use_imu, Vec3& p, Vec3& v,
                      Mat3& R) const;
  void propagated_covariance(Mat9& P_t, Mat6& P_r) const;  // P with `pending` applied
  void flush_covariance();
  // known: the mean at t_to when the output has it (see Mean), else nullptr
  void predict_core(double t_to, const Input& u_to, bool use_imu, const Mean* known = nullptr);
  void advance_core_to(double t_s);
  void consume_front();
  void pop_front();  // drops the oldest buffered sample (keeps front_t_s_)
  void update_core(const PoseSample& s);
  void recompute_output();
  void keep_mean_after(int i);  // out_'s mean as the mean after buffered sample i
  void filter_outputs(const ImuSample& s, double dt);

  const ImuSample& buf(int i) const { return buf_[(buf_head_ + i) % kEstimatorImuBuffer].s; }
  // the output's mean after buffered sample i; valid for the newest kEstimatorMeanCache
  Mean& mean_after(int i) { return means_[(buf_head_ + i) % kEstimatorImuBuffer % kEstimatorMeanCache]; }
  const Mean& mean_after(int i) const { return const_cast<StateEstimator*>(this)->mean_after(i); }
  bool has_mean_after(int i) const { return reuse_output_means_ && i >= buf_size_ - kEstimatorMeanCache; }

  friend struct StateEstimatorTestPeer;  // tests: switch the reuse off, compare bit for bit

  // The parameters every IMU sample or estimate reads, copied from params_ (which only
  // poses, the optional low-pass and the constructor read, and which sits with the cold
  // parts below): one cache line, not the three StateEstimatorParams spans. Session 12:
  // 5 % fewer last-level misses per vehicle-step at 1000 vehicles in a 4 MiB cache model
  // (docs/performance.md §2); bit-identical.
  struct PerSample {
    double gravity_mps2 = kGravity_mps2;
    double imu_timeout_s = 0.0;
    double max_pose_delay_s = 0.0;
    double max_extrapolation_s = 0.0;
    double pose_timeout_s = 0.0;
    EstimatorMode mode = EstimatorMode::Filter;
    bool lowpass = false;  // omega_lowpass_Hz > 0 or accel_lowpass_Hz > 0
  };

  // Layout: what every IMU sample and estimate touches first (prefetch_state), up to the
  // core's head; the rest of the core (prefetch_update), then the cold parts (the
  // parameters, the optional low-pass state, the PassThrough truth) and the buffer.
  PerSample hot_;
  bool initialized_ = false;
  bool have_imu_ = false;
  bool lp_started_ = false;
  bool have_truth_ = false;
  bool reuse_output_means_ = true;
  int buf_head_ = 0;
  int buf_size_ = 0;
  // buf(0).t_s while buf_size_ > 0: every IMU sample compares it with the core's lag limit,
  // and this line is in cache where the oldest sample's is not
  double front_t_s_ = 0.0;
  double last_pose_t_s_ = -1e300;  // capture time of the newest accepted pose
  ImuSample last_imu_;             // newest accepted IMU sample
  Output out_;
  StateEstimatorStats stats_;
  Core core_;
  StateEstimatorParams params_;
  // optional low-passed outputs
  Vec3 omega_lp_ = Vec3::Zero();
  Vec3 accel_lp_ = Vec3::Zero();
  StateEstimate truth_;  // PassThrough
  // one sample per cache line (56 bytes padded to 64): an IMU sample writes one line, and a
  // pose reads one per buffered sample, where packed samples straddle two lines 7 times in 8
  struct alignas(64) Buffered {
    ImuSample s;
  };
  std::array<Buffered, kEstimatorImuBuffer> buf_{};
  std::array<Mean, kEstimatorMeanCache> means_{};
};

}  // namespace phui
