#include "vehicles/state_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vehicles/prefetch.hpp"

namespace phui {

namespace {

constexpr double kTimeEps_s = 1e-9;
constexpr double kMaxAbsInput = 1e6;  // larger sensor values are implausible: rejected

std::string got(double x) { return " (got " + std::to_string(x) + ")"; }

// Exp: so(3) → SO(3), Rodrigues: R = I + a [θ]× + b [θ]×², a = sin|θ| / |θ|,
// b = (1 − cos|θ|) / |θ|². Below |θ| = 0.01 rad (every IMU interval: 1 ms at < 10 rad/s)
// a and b come from their Taylor series, whose first omitted terms (|θ|⁸/9!, |θ|⁸/10!)
// are below 3e-22: as exact as sin and cos, without them, the square root or a division.
inline Mat3 so3_exp(const Vec3& theta) {
  const double t2 = theta.squaredNorm();
  double a, b;
  if (t2 < 1e-4) {
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0));
    b = 0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0)));
  } else {
    const double t = std::sqrt(t2);
    const double h = std::sin(0.5 * t);
    a = std::sin(t) / t;
    b = 2.0 * h * h / t2;  // 1 − cos t = 2 sin²(t/2), no cancellation
  }
  const double x = theta.x(), y = theta.y(), z = theta.z();
  Mat3 R;
  // I + a K + b K², K = [θ]×, K² = θθᵀ − |θ|² I
  R(0, 0) = 1.0 + b * (x * x - t2);
  R(1, 1) = 1.0 + b * (y * y - t2);
  R(2, 2) = 1.0 + b * (z * z - t2);
  R(0, 1) = b * x * y - a * z;
  R(1, 0) = b * x * y + a * z;
  R(0, 2) = b * x * z + a * y;
  R(2, 0) = b * x * z - a * y;
  R(1, 2) = b * y * z - a * x;
  R(2, 1) = b * y * z + a * x;
  return R;
}

Mat3 orthonormalized(const Mat3& R) { return Eigen::Quaterniond(R).normalized().toRotationMatrix(); }

template <class Derived>
bool plausible(const Eigen::MatrixBase<Derived>& m) {
  return all_finite(m) && m.cwiseAbs().maxCoeff() <= kMaxAbsInput;
}

// symmetric part, to keep rounding from breaking P = Pᵀ over long runs (in place, one
// mean per pair: Eigen's aliasing-safe P = ½(P + Pᵀ) goes through a temporary)
template <class M>
void symmetrize(M& P) {
  for (int j = 0; j < P.cols(); ++j) {
    for (int i = j + 1; i < P.rows(); ++i) {
      const double m = 0.5 * (P(i, j) + P(j, i));
      P(i, j) = m;
      P(j, i) = m;
    }
  }
}

// symmetrize() of a matrix whose off-diagonal 3×3 blocks are already exact transposes of
// each other (½(a + a) = a): the same result, from its diagonal blocks alone
template <class M>
void symmetrize_diagonal_blocks(M& P) {
  for (int b = 0; b < P.rows(); b += 3) {
    auto D = P.template block<3, 3>(b, b);
    symmetrize(D);
  }
}

}  // namespace

std::string validate_state_estimator_params(const StateEstimatorParams& p) {
  const struct {
    const char* name;
    double value;
    bool strictly_positive;
  } checks[] = {
      {"estimator.gravity_mps2", p.gravity_mps2, true},
      {"estimator.accel_noise_density_mps2_per_sqrtHz", p.accel_noise_density_mps2_per_sqrtHz, false},
      {"estimator.accel_bias_random_walk_mps3_per_sqrtHz", p.accel_bias_random_walk_mps3_per_sqrtHz, false},
      {"estimator.gyro_noise_density_radps_per_sqrtHz", p.gyro_noise_density_radps_per_sqrtHz, false},
      {"estimator.gyro_bias_random_walk_radps2_per_sqrtHz", p.gyro_bias_random_walk_radps2_per_sqrtHz, false},
      {"estimator.pose_position_sigma_m", p.pose_position_sigma_m, true},
      {"estimator.pose_attitude_sigma_rad", p.pose_attitude_sigma_rad, true},
      {"estimator.init_velocity_sigma_mps", p.init_velocity_sigma_mps, true},
      {"estimator.known_velocity_sigma_mps", p.known_velocity_sigma_mps, true},
      {"estimator.init_accel_bias_sigma_mps2", p.init_accel_bias_sigma_mps2, false},
      {"estimator.init_gyro_bias_sigma_radps", p.init_gyro_bias_sigma_radps, false},
      {"estimator.max_pose_delay_s", p.max_pose_delay_s, false},
      {"estimator.pose_timeout_s", p.pose_timeout_s, true},
      {"estimator.imu_timeout_s", p.imu_timeout_s, true},
      {"estimator.max_extrapolation_s", p.max_extrapolation_s, false},
      {"estimator.pose_only_accel_psd_m2ps3", p.pose_only_accel_psd_m2ps3, true},
      {"estimator.pose_only_gyro_psd_rad2ps", p.pose_only_gyro_psd_rad2ps, true},
      {"estimator.omega_lowpass_Hz", p.omega_lowpass_Hz, false},
      {"estimator.accel_lowpass_Hz", p.accel_lowpass_Hz, false},
  };
  for (const auto& c : checks) {
    if (!std::isfinite(c.value) || c.value < 0.0 || (c.strictly_positive && c.value == 0.0)) {
      return std::string(c.name) + (c.strictly_positive ? ": must be > 0" : ": must be >= 0") + got(c.value);
    }
  }
  if (p.pose_attitude_sigma_rad > 0.5) {
    return "estimator.pose_attitude_sigma_rad: must be <= 0.5 rad" + got(p.pose_attitude_sigma_rad);
  }
  return "";
}

void write_state(const StateEstimate& e, Measurement& m) {
  m.t_s = e.t_s;
  m.p_W_m = e.p_W_m;
  m.v_W_mps = e.v_W_mps;
  m.R_WB = e.R_WB;
  m.omega_B_radps = e.omega_B_radps;
  m.pose_valid = e.pose_valid;
}

StateEstimator::StateEstimator(const StateEstimatorParams& params) : params_(params) {
  if (const std::string err = validate_state_estimator_params(params_); !err.empty()) {
    throw std::invalid_argument(err);
  }
  hot_.gravity_mps2 = params_.gravity_mps2;
  hot_.imu_timeout_s = params_.imu_timeout_s;
  hot_.max_pose_delay_s = params_.max_pose_delay_s;
  hot_.max_extrapolation_s = params_.max_extrapolation_s;
  hot_.pose_timeout_s = params_.pose_timeout_s;
  hot_.mode = params_.mode;
  hot_.lowpass = params_.omega_lowpass_Hz > 0.0 || params_.accel_lowpass_Hz > 0.0;
}

void StateEstimator::reset() {
  const StateEstimatorParams p = params_;
  *this = StateEstimator(p);
}

// ---- propagation --------------------------------------------------------------------

bool StateEstimator::interval_uses_imu(const Input& a, const Input& b, double span_s) const {
  return a.valid && b.valid && span_s <= hot_.imu_timeout_s;
}

// (dt, inputs at both ends, biases of the core) => (p, v, R) advanced by dt.
// Rotation with the mean bias-corrected rate; position exact for an acceleration that
// varies linearly over the interval (trapezoid in velocity, 1/3–1/6 weights in position).
void StateEstimator::propagate_mean(double dt, const Input& a, const Input& b, bool use_imu, Vec3& p, Vec3& v,
                                    Mat3& R) const {
  if (!(dt > 0.0)) return;
  if (!use_imu) {  // pose-only: constant velocity, constant attitude
    p += v * dt;
    return;
  }
  const Vec3 g_W = hot_.gravity_mps2 * Vec3::UnitZ();
  const Vec3 w = 0.5 * (a.gyro_B + b.gyro_B) - core_.b_g;
  const Mat3 dR = so3_exp(w * dt);
  const Mat3 R_b = R * dR;
  const Vec3 a_W_a = R * (a.accel_B - core_.b_a) - g_W;
  const Vec3 a_W_b = R_b * (b.accel_B - core_.b_a) - g_W;
  p += v * dt + dt * dt * (a_W_a / 3.0 + a_W_b / 6.0);
  v += 0.5 * dt * (a_W_a + a_W_b);
  R = R_b;
}

// Core prediction to t_to: the mean now, the covariance transition into `pending`.
//   translation, x = (p, v, b_a):  ṗ = v,  v̇ = R (f − b_a) − g e3 + w_a,  ḃ_a = w_ba
//     per sample F = [[I, dt, −½dt² R̄], [0, I, −dt R̄], [0, 0, I]]
//   attitude, (δθ, b_g):  δθ̇ = −[ω]× δθ − δb_g − n_g,  ḃ_g = n_bg
//     per sample Φ = [[Exp(ω̄ dt)ᵀ, −dt I], [0, I]]
void StateEstimator::predict_core(double t_to, const Input& u_to, bool use_imu, const Mean* known) {
  const double dt = t_to - core_.t;
  if (!(dt > 0.0)) {
    core_.u = u_to;
    return;
  }
  if (core_.pending.T > 0.0 && core_.pending.use_imu != use_imu) flush_covariance();
  const Mat3 R_a = core_.R;
  if (known) {
    core_.p = known->p;
    core_.v = known->v;
    core_.R = known->R;
  } else {
    propagate_mean(dt, core_.u, u_to, use_imu, core_.p, core_.v, core_.R);
  }
  Pending& q = core_.pending;
  q.use_imu = use_imu;
  if (use_imu) {
    const Mat3 R_mid = 0.5 * (R_a + core_.R);
    q.G_p += dt * q.G_v - 0.5 * dt * dt * R_mid;
    q.G_v -= dt * R_mid;
    if (!(q.T > 0.0)) q.R_start = R_a;
    q.dtR_sum += dt * core_.R;
  }
  q.T += dt;
  core_.t = t_to;
  core_.u = u_to;
}

// P ← F P Fᵀ + Q over the pending interval T. Q for isotropic white noise over T is the
// single-interval form (rotations leave it unchanged):
//   Q_pp = q T³/3, Q_pv = q T²/2, Q_vv = q T, Q_bb = q_b T;  Q_θθ = q_g T + q_bg T³/3,
//   Q_θb = −q_bg T²/2, Q_bgbg = q_bg T.
void StateEstimator::propagated_covariance(Mat9& P_t, Mat6& P_r) const {
  const Pending& q = core_.pending;
  P_t = core_.P_t;
  P_r = core_.P_r;
  const double T = q.T;
  if (!(T > 0.0)) return;
  const Mat3 I3 = Mat3::Identity();
  const double q_a = q.use_imu ? params_.accel_noise_density_mps2_per_sqrtHz * params_.accel_noise_density_mps2_per_sqrtHz
                               : params_.pose_only_accel_psd_m2ps3;
  const double q_b = params_.accel_bias_random_walk_mps3_per_sqrtHz * params_.accel_bias_random_walk_mps3_per_sqrtHz;
  // F P Fᵀ by 3×3 blocks (F = [[I, T, G_p], [0, I, G_v], [0, 0, I]]; P blocks
  // A = P_pp, B = P_pv, C = P_pb, D = P_vv, E = P_vb, G = P_bb): ~10 3×3 products
  // instead of two dense 9×9 ones.
  const Mat3 A = P_t.block<3, 3>(0, 0), B = P_t.block<3, 3>(0, 3), C = P_t.block<3, 3>(0, 6);
  const Mat3 D = P_t.block<3, 3>(3, 3), E = P_t.block<3, 3>(3, 6), G = P_t.block<3, 3>(6, 6);
  const Mat3 row_p_p = A + T * B.transpose() + q.G_p * C.transpose();  // rows of F·P
  const Mat3 row_p_v = B + T * D + q.G_p * E.transpose();
  const Mat3 row_p_b = C + T * E + q.G_p * G;
  const Mat3 row_v_v = D + q.G_v * E.transpose();
  const Mat3 row_v_b = E + q.G_v * G;
  const Mat3 Ppp = row_p_p + T * row_p_v + row_p_b * q.G_p.transpose() + q_a * T * T * T / 3.0 * I3;
  const Mat3 Ppv = row_p_v + row_p_b * q.G_v.transpose() + q_a * T * T / 2.0 * I3;
  const Mat3 Pvv = row_v_v + row_v_b * q.G_v.transpose() + q_a * T * I3;
  P_t.block<3, 3>(0, 0) = Ppp;
  P_t.block<3, 3>(0, 3) = Ppv;
  P_t.block<3, 3>(3, 0) = Ppv.transpose();
  P_t.block<3, 3>(3, 3) = Pvv;
  P_t.block<3, 3>(0, 6) = row_p_b;
  P_t.block<3, 3>(6, 0) = row_p_b.transpose();
  P_t.block<3, 3>(3, 6) = row_v_b;
  P_t.block<3, 3>(6, 3) = row_v_b.transpose();
  P_t.block<3, 3>(6, 6) = G + q_b * T * I3;
  symmetrize_diagonal_blocks(P_t);  // the off-diagonal blocks were written as transposes

  const double q_g = q.use_imu ? params_.gyro_noise_density_radps_per_sqrtHz * params_.gyro_noise_density_radps_per_sqrtHz
                               : params_.pose_only_gyro_psd_rad2ps;
  const double q_bg = params_.gyro_bias_random_walk_radps2_per_sqrtHz * params_.gyro_bias_random_walk_radps2_per_sqrtHz;
  // Φ P Φᵀ by blocks (Φ = [[Φ_θθ, Φ_θb], [0, I]]; P blocks A = P_θθ, B = P_θb, G = P_bb)
  Mat3 Phi_tt = Mat3::Identity(), Phi_tb = Mat3::Zero();  // pose-only: attitude held
  if (q.use_imu) {
    Phi_tt.noalias() = core_.R.transpose() * q.R_start;
    Phi_tb.noalias() = -(core_.R.transpose() * q.dtR_sum);
  }
  const Mat3 Ar = P_r.block<3, 3>(0, 0), Br = P_r.block<3, 3>(0, 3), Gr = P_r.block<3, 3>(3, 3);
  const Mat3 row_t_t = Phi_tt * Ar + Phi_tb * Br.transpose();
  const Mat3 row_t_b = Phi_tt * Br + Phi_tb * Gr;
  const Mat3 Ptt = row_t_t * Phi_tt.transpose() + row_t_b * Phi_tb.transpose() +
                   (q_g * T + q_bg * T * T * T / 3.0) * I3;
  const Mat3 Ptb = row_t_b - q_bg * T * T / 2.0 * I3;
  P_r.block<3, 3>(0, 0) = Ptt;
  P_r.block<3, 3>(0, 3) = Ptb;
  P_r.block<3, 3>(3, 0) = Ptb.transpose();
  P_r.block<3, 3>(3, 3) = Gr + q_bg * T * I3;
  symmetrize_diagonal_blocks(P_r);
}

void StateEstimator::flush_covariance() {
  propagated_covariance(core_.P_t, core_.P_r);
  core_.pending = Pending{};
}

// Core consumes the oldest buffered IMU sample (with the output's mean after it, if kept).
void StateEstimator::consume_front() {
  const ImuSample& s = buf(0);
  const Input u = input_of(s);
  const bool known = has_mean_after(0);
  ++(known ? stats_.core_means_reused : stats_.core_means_computed);
  predict_core(s.t_s, u, interval_uses_imu(core_.u, u, s.t_s - core_.t), known ? &mean_after(0) : nullptr);
  pop_front();
}

void StateEstimator::pop_front() {
  buf_head_ = (buf_head_ + 1) % kEstimatorImuBuffer;
  --buf_size_;
  if (buf_size_ > 0) front_t_s_ = buf(0).t_s;
}

// Core to time t: whole IMU intervals first, then the part of the straddling interval
// (input interpolated linearly; beyond the newest sample: held, if still fresh).
void StateEstimator::advance_core_to(double t_s) {
  while (buf_size_ > 0 && buf(0).t_s <= t_s + kTimeEps_s) consume_front();
  if (!(t_s > core_.t + kTimeEps_s)) return;
  if (buf_size_ > 0) {
    const ImuSample& next = buf(0);
    const Input b = input_of(next);
    const double span = next.t_s - core_.t;
    const double f = (t_s - core_.t) / span;
    Input u;
    u.gyro_B = core_.u.gyro_B + f * (b.gyro_B - core_.u.gyro_B);
    u.accel_B = core_.u.accel_B + f * (b.accel_B - core_.u.accel_B);
    u.valid = core_.u.valid;
    predict_core(t_s, u, interval_uses_imu(core_.u, b, span));
  } else {
    const bool fresh = have_imu_ && core_.u.valid && (t_s - last_imu_.t_s) <= hot_.imu_timeout_s;
    predict_core(t_s, core_.u, fresh);
  }
}

// ---- measurement update ---------------------------------------------------------------

void StateEstimator::update_core(const PoseSample& s) {
  flush_covariance();
  // translation: z = p_meas, H = [I 0 0];  K = P Hᵀ S⁻¹,  P ← P − K (H P)
  // (the symmetric short form; Joseph's form costs two dense 9×9 products and buys
  // nothing here: S is well conditioned, P is re-symmetrised, and tests check consistency)
  {
    const double r = params_.pose_position_sigma_m * params_.pose_position_sigma_m;
    const Mat3 S = core_.P_t.block<3, 3>(0, 0) + r * Mat3::Identity();
    const Eigen::Matrix<double, 9, 3> PHt = core_.P_t.leftCols<3>();
    const Eigen::Matrix<double, 9, 3> K = PHt * S.inverse();
    const Vec3 y = s.p_W_m - core_.p;
    const Eigen::Matrix<double, 9, 1> dx = K * y;
    core_.p += dx.segment<3>(0);
    core_.v += dx.segment<3>(3);
    core_.b_a += dx.segment<3>(6);
    // coefficient-wise product: for 9×3·3×9 Eigen would pick its blocked GEMM path
    // (rows + depth + cols ≥ 20), whose setup costs more than the 243 multiplications
    core_.P_t.noalias() -= K.lazyProduct(PHt.transpose());
    symmetrize(core_.P_t);
  }
  // attitude (MEKF): z = Log(R̂ᵀ R_meas) ≈ δθ + n, H = [I 0]; R̂ ← R̂ Exp(δθ̂) (same form)
  {
    const double r = params_.pose_attitude_sigma_rad * params_.pose_attitude_sigma_rad;
    const Mat3 S = core_.P_r.block<3, 3>(0, 0) + r * Mat3::Identity();
    const Eigen::Matrix<double, 6, 3> PHt = core_.P_r.leftCols<3>();
    const Eigen::Matrix<double, 6, 3> K = PHt * S.inverse();
    const Vec3 y = so3_log(core_.R.transpose() * s.R_WB);
    const Vec6 dx = K * y;
    core_.R = orthonormalized(core_.R * so3_exp(dx.head<3>()));
    core_.b_g += dx.tail<3>();
    core_.P_r.noalias() -= K.lazyProduct(PHt.transpose());
    symmetrize(core_.P_r);
  }
}

// Output = core mean re-propagated through every buffered (newer) IMU sample, keeping the
// mean after each (for the core, see Mean). No re-orthonormalisation here: the core's R is
// orthonormalised at every update, and the output must stay the core's exact continuation.
void StateEstimator::recompute_output() {
  out_.t = core_.t;
  out_.p = core_.p;
  out_.v = core_.v;
  out_.R = core_.R;
  out_.u = core_.u;
  for (int i = 0; i < buf_size_; ++i) {
    const ImuSample& s = buf(i);
    const Input u = input_of(s);
    propagate_mean(s.t_s - out_.t, out_.u, u, interval_uses_imu(out_.u, u, s.t_s - out_.t), out_.p, out_.v,
                   out_.R);
    out_.t = s.t_s;
    out_.u = u;
    keep_mean_after(i);
  }
}

void StateEstimator::keep_mean_after(int i) {
  if (!has_mean_after(i)) return;
  Mean& m = mean_after(i);
  m.p = out_.p;
  m.v = out_.v;
  m.R = out_.R;
}

// Optional first-order low-pass of ω_B and a_W, one IMU interval dt at a time (called
// only while one is on; it starts from the sample after it was switched on).
void StateEstimator::filter_outputs(const ImuSample& s, double dt) {
  const Vec3 omega = s.gyro_B_radps - core_.b_g;
  const Vec3 accel = out_.R * (s.accel_B_mps2 - core_.b_a) - hot_.gravity_mps2 * Vec3::UnitZ();
  if (!lp_started_) {
    omega_lp_ = omega;
    accel_lp_ = accel;
    lp_started_ = true;
    return;
  }
  if (params_.omega_lowpass_Hz > 0.0) omega_lp_ += (1.0 - std::exp(-2.0 * kPi * params_.omega_lowpass_Hz * dt)) * (omega - omega_lp_);
  if (params_.accel_lowpass_Hz > 0.0) accel_lp_ += (1.0 - std::exp(-2.0 * kPi * params_.accel_lowpass_Hz * dt)) * (accel - accel_lp_);
}

// ---- inputs -----------------------------------------------------------------------------

void StateEstimator::prefetch_state() const {
  prefetch_range(this, &core_.p);
  if (hot_.mode == EstimatorMode::PassThrough) prefetch_object(&truth_);
}

void StateEstimator::prefetch_buffer(int n_samples) const {
  for (int i = buf_size_; i < buf_size_ + n_samples; ++i) {  // the positions the samples take
    prefetch_object(&buf(i));
    if (has_mean_after(i)) prefetch_object(&mean_after(i));  // what keep_mean_after(i) writes
  }
}

void StateEstimator::prefetch_update() const {
  prefetch_range(&core_.p, &params_ + 1);  // the core, then the parameters a pose reads
  for (int i = 0; i < buf_size_; ++i) prefetch_object(&buf(i));
  for (int i = std::max(0, buf_size_ - kEstimatorMeanCache); i < buf_size_; ++i) prefetch_object(&mean_after(i));
}

void StateEstimator::on_imu(const ImuSample& s) {
  if (hot_.mode == EstimatorMode::PassThrough) return;
  if (!std::isfinite(s.t_s) || !plausible(s.gyro_B_radps) || !plausible(s.accel_B_mps2) ||
      (have_imu_ && !(s.t_s > last_imu_.t_s))) {
    ++stats_.imu_rejected;
    return;
  }
  ++stats_.imu_accepted;
  const double t_prev_imu = have_imu_ ? last_imu_.t_s : s.t_s;

  if (initialized_ && s.t_s <= core_.t) {
    // older than the core (a pose was applied at a later time): it only refreshes the input
    // (the buffer is empty then, and the output is the core's mean: its input too)
    core_.u = input_of(s);
    out_.u = core_.u;
    last_imu_ = s;
    have_imu_ = true;
    return;
  }
  if (buf_size_ == kEstimatorImuBuffer) {
    if (initialized_) {
      consume_front();
      ++stats_.imu_forced_core;
    } else {  // before the first pose: keep only the newest samples
      pop_front();
    }
  }
  buf_[(buf_head_ + buf_size_) % kEstimatorImuBuffer].s = s;
  if (++buf_size_ == 1) front_t_s_ = s.t_s;
  last_imu_ = s;
  have_imu_ = true;
  if (!initialized_) return;

  // the core never lags more than max_pose_delay_s behind the newest IMU sample
  while (buf_size_ > 1 && front_t_s_ < s.t_s - hot_.max_pose_delay_s) consume_front();

  // output: one more interval (identical to what recompute_output() would do; out_ is
  // never behind the core, see advance_core_to/recompute_output)
  const Input u = input_of(s);
  const double dt_out = s.t_s - out_.t;
  propagate_mean(dt_out, out_.u, u, interval_uses_imu(out_.u, u, dt_out), out_.p, out_.v, out_.R);
  out_.t = s.t_s;
  out_.u = u;
  keep_mean_after(buf_size_ - 1);
  if (hot_.lowpass) filter_outputs(s, s.t_s - t_prev_imu);
}

void StateEstimator::on_pose(const PoseSample& s) {
  if (hot_.mode == EstimatorMode::PassThrough) return;
  if (!std::isfinite(s.t_s) || !plausible(s.p_W_m) || !is_rotation(s.R_WB)) {
    ++stats_.pose_rejected_bad;
    return;
  }
  const double newest = have_imu_ ? std::max(core_.t, last_imu_.t_s) : core_.t;

  if (!initialized_) {
    // first pose: p and R from it, v = 0, biases 0
    const double t0 = params_.compensate_latency || !have_imu_ ? s.t_s : std::max(s.t_s, last_imu_.t_s);
    initialize(t0, s.p_W_m, Vec3::Zero(), s.R_WB, params_.init_velocity_sigma_mps);
    last_pose_t_s_ = s.t_s;
    ++stats_.pose_accepted;
    return;
  }

  const double t_c = params_.compensate_latency ? s.t_s : std::max(s.t_s, newest);
  if (t_c < core_.t - kTimeEps_s) {
    ++stats_.pose_rejected_old;
    return;
  }
  advance_core_to(t_c);
  update_core(s);
  last_pose_t_s_ = std::max(last_pose_t_s_, s.t_s);
  ++stats_.pose_accepted;
  recompute_output();
}

void StateEstimator::start_at(const StateEstimate& known) {
  if (hot_.mode == EstimatorMode::PassThrough) {
    on_truth(known);
    return;
  }
  if (!std::isfinite(known.t_s) || !plausible(known.p_W_m) || !plausible(known.v_W_mps) || !is_rotation(known.R_WB)) {
    ++stats_.pose_rejected_bad;
    return;
  }
  initialize(known.t_s, known.p_W_m, known.v_W_mps, known.R_WB, params_.known_velocity_sigma_mps);
  last_pose_t_s_ = known.t_s;
}

void StateEstimator::initialize(double t0, const Vec3& p_W_m, const Vec3& v_W_mps, const Mat3& R_WB,
                                double sigma_v_mps) {
  Input prev;  // the newest IMU sample at or before t0 (if recent): the core's input at t0
  while (buf_size_ > 0 && buf(0).t_s <= t0 + kTimeEps_s) {
    if (t0 - buf(0).t_s <= hot_.imu_timeout_s) prev = input_of(buf(0));
    pop_front();
  }
  core_ = Core{};
  core_.t = t0;
  core_.p = p_W_m;
  core_.v = v_W_mps;
  core_.R = orthonormalized(R_WB);
  core_.u = prev;
  const double sp = params_.pose_position_sigma_m, sv = sigma_v_mps;
  const double sb = params_.init_accel_bias_sigma_mps2;
  core_.P_t.diagonal() << sp * sp, sp * sp, sp * sp, sv * sv, sv * sv, sv * sv, sb * sb, sb * sb, sb * sb;
  const double sr = params_.pose_attitude_sigma_rad, sg = params_.init_gyro_bias_sigma_radps;
  core_.P_r.diagonal() << sr * sr, sr * sr, sr * sr, sg * sg, sg * sg, sg * sg;
  initialized_ = true;
  recompute_output();
}

void StateEstimator::on_truth(const StateEstimate& truth) {
  if (hot_.mode != EstimatorMode::PassThrough) return;
  truth_ = truth;
  have_truth_ = true;
}

// ---- output -----------------------------------------------------------------------------

StateEstimate StateEstimator::estimate(double t_s) const {
  StateEstimate e;
  if (hot_.mode == EstimatorMode::PassThrough) {
    if (!have_truth_) {
      e.t_s = t_s;
      return e;
    }
    e = truth_;
    e.pose_valid = truth_.pose_valid && (t_s - truth_.t_s) <= hot_.pose_timeout_s;
    return e;
  }
  e.t_s = t_s;
  if (!initialized_) return e;

  const double dt = std::clamp(t_s - out_.t, 0.0, hot_.max_extrapolation_s);
  const bool imu_fresh = have_imu_ && (t_s - last_imu_.t_s) <= hot_.imu_timeout_s;
  if (imu_fresh) {
    const bool lp_w = hot_.lowpass && lp_started_ && params_.omega_lowpass_Hz > 0.0;
    const bool lp_a = hot_.lowpass && lp_started_ && params_.accel_lowpass_Hz > 0.0;
    e.omega_B_radps = lp_w ? omega_lp_ : Vec3(last_imu_.gyro_B_radps - core_.b_g);
    const Vec3 a_now =
        out_.R * (last_imu_.accel_B_mps2 - core_.b_a) - hot_.gravity_mps2 * Vec3::UnitZ();
    e.accel_W_mps2 = lp_a ? accel_lp_ : a_now;
    // extrapolate with the raw (unfiltered) newest sample: a filter's lag must not leak in
    const Vec3 w_now = last_imu_.gyro_B_radps - core_.b_g;
    if (dt > 0.0) {
      e.p_W_m = out_.p + out_.v * dt + 0.5 * dt * dt * a_now;
      e.v_W_mps = out_.v + dt * a_now;
      e.R_WB = out_.R * so3_exp(w_now * dt);
    } else {  // asked at the newest sample's time (the usual case): nothing to extrapolate
      e.p_W_m = out_.p;
      e.v_W_mps = out_.v;
      e.R_WB = out_.R;
    }
  } else {  // pose-only: constant velocity, rates unknown
    e.p_W_m = out_.p + out_.v * dt;
    e.v_W_mps = out_.v;
    e.R_WB = out_.R;
  }
  e.pose_valid = (t_s - last_pose_t_s_) <= hot_.pose_timeout_s;
  e.gyro_bias_B_radps = core_.b_g;
  e.accel_bias_B_mps2 = core_.b_a;
  return e;
}

Vec3 StateEstimator::position_sigma_m() const {
  Mat9 P_t;
  Mat6 P_r;
  propagated_covariance(P_t, P_r);
  return P_t.diagonal().segment<3>(0).cwiseSqrt();
}
Vec3 StateEstimator::velocity_sigma_mps() const {
  Mat9 P_t;
  Mat6 P_r;
  propagated_covariance(P_t, P_r);
  return P_t.diagonal().segment<3>(3).cwiseSqrt();
}
Vec3 StateEstimator::attitude_sigma_rad() const {
  Mat9 P_t;
  Mat6 P_r;
  propagated_covariance(P_t, P_r);
  return P_r.diagonal().segment<3>(0).cwiseSqrt();
}
Vec3 StateEstimator::gyro_bias_sigma_radps() const {
  Mat9 P_t;
  Mat6 P_r;
  propagated_covariance(P_t, P_r);
  return P_r.diagonal().segment<3>(3).cwiseSqrt();
}

}  // namespace phui
