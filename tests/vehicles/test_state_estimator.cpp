// StateEstimator on a known smooth trajectory (a 1 m circle at 1 m/s with a vertical
// oscillation, roll/pitch tilts and a steady yaw rate, all differentiated analytically),
// fed by simulated noisy IMU and delayed motion-capture samples.
//
// Error bounds come from the noise levels and the filter bandwidth (continuous-time
// Kalman–Bucy steady state; pose sampling at f_m ≫ filter bandwidth, so the measurement
// noise density is r = σ²/f_m):
//   position/velocity (double integrator, accel white noise q = σ_a²):
//     P_pp = √2 q^(1/4) r^(3/4),   P_vv = √2 q^(3/4) r^(1/4)
//   attitude (single integrator, gyro white noise q_g = σ_g²):  P_θθ = √(q_g r_θ)
//   rates: ω = gyro − b̂_g, so σ_ω = σ_g √f_imu (white noise per sample).
// The bias states and the trajectory add a little; the tests allow 1.6× above and require
// at least 0.5× (the noise is really there and the filter is consistent with it).
//
// The noise is simulated here, with the same model as engine/imu and engine/motion_capture
// (test_vehicles does not link the engine; engine/rng.hpp is header-only).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <deque>

#include "engine/rng.hpp"
#include "vehicles/state_estimator.hpp"

namespace phui {

// switches the core's reuse of the output's means off (the reference for the reuse test)
struct StateEstimatorTestPeer {
  static void set_reuse_output_means(StateEstimator& e, bool on) { e.reuse_output_means_ = on; }
};

namespace {

constexpr double kImuRate_Hz = 1000.0;
constexpr double kDt = 1.0 / kImuRate_Hz;
constexpr double kPoseRate_Hz = 120.0;

struct Truth {
  Vec3 p, v, a;
  Mat3 R;
  Vec3 w_B;
};

// p = (r cos Ωt, r sin Ωt, 1.5 + A sin νt); R = Rz(ψ) Ry(θ) Rx(φ) with sinusoidal φ, θ and
// ψ = ψ̇ t; ω_B = φ̇ e1 + θ̇ Rxᵀ e2 + ψ̇ (Ry Rx)ᵀ e3.
Truth trajectory(double t, double speed_scale = 1.0) {
  const double r = 1.0, W = 1.0 * speed_scale, A = 0.2, nu = 0.7 * speed_scale;
  Truth x;
  x.p = Vec3(r * std::cos(W * t), r * std::sin(W * t), 1.5 + A * std::sin(nu * t));
  x.v = Vec3(-r * W * std::sin(W * t), r * W * std::cos(W * t), A * nu * std::cos(nu * t));
  x.a = Vec3(-r * W * W * std::cos(W * t), -r * W * W * std::sin(W * t), -A * nu * nu * std::sin(nu * t));
  const double phi = 0.15 * std::sin(1.3 * t), phid = 0.15 * 1.3 * std::cos(1.3 * t);
  const double th = 0.12 * std::sin(0.9 * t + 0.5), thd = 0.12 * 0.9 * std::cos(0.9 * t + 0.5);
  const double psi = 0.5 * t, psid = 0.5;
  x.R = Rz(psi) * Ry(th) * Rx(phi);
  x.w_B = phid * Vec3::UnitX() + thd * Rx(phi).transpose() * Vec3::UnitY() +
          psid * (Ry(th) * Rx(phi)).transpose() * Vec3::UnitZ();
  return x;
}

Mat3 exp_so3(const Vec3& v) {
  const double a = v.norm();
  return a < 1e-300 ? Mat3::Identity() : Mat3(Eigen::AngleAxisd(a, v / a).toRotationMatrix());
}
double angle_between(const Mat3& A, const Mat3& B) { return Eigen::AngleAxisd(A.transpose() * B).angle(); }

struct SimConfig {
  bool noise = true;
  double latency_s = 0.005;
  double dropout_start_s = -1.0, dropout_end_s = -1.0;  // no pose captures in [start, end)
  bool imu = true;
  double speed_scale = 1.0;
};

// Noise model of the default sensors (StateEstimatorParams defaults describe the same).
struct Sensors {
  explicit Sensors(const SimConfig& c, uint64_t seed) : cfg(c), rng(seed) {}
  ImuSample imu(double t, const Truth& x) {
    ImuSample s;
    s.t_s = t;
    s.gyro_B_radps = x.w_B;
    s.accel_B_mps2 = x.R.transpose() * (x.a + kGravity_mps2 * Vec3::UnitZ());
    if (cfg.noise) {
      s.gyro_B_radps += b_g + p.gyro_noise_density_radps_per_sqrtHz / std::sqrt(kDt) * n3();
      s.accel_B_mps2 += b_a + p.accel_noise_density_mps2_per_sqrtHz / std::sqrt(kDt) * n3();
      b_g += p.gyro_bias_random_walk_radps2_per_sqrtHz * std::sqrt(kDt) * n3();
      b_a += p.accel_bias_random_walk_mps3_per_sqrtHz * std::sqrt(kDt) * n3();
    }
    return s;
  }
  PoseSample pose(double t, const Truth& x) {
    PoseSample s;
    s.t_s = t;
    s.p_W_m = x.p;
    s.R_WB = x.R;
    if (cfg.noise) {
      s.p_W_m += p.pose_position_sigma_m * n3();
      s.R_WB = x.R * exp_so3(p.pose_attitude_sigma_rad * n3());
    }
    return s;
  }
  Vec3 n3() { return Vec3(rng.normal(), rng.normal(), rng.normal()); }

  SimConfig cfg;
  StateEstimatorParams p;  // the noise levels (defaults)
  Rng rng;
  Vec3 b_g = Vec3(0.006, -0.004, 0.003);  // turn-on biases the filter must find
  Vec3 b_a = Vec3(0.08, -0.05, 0.10);
};

struct RunStats {
  Vec3 rms_p = Vec3::Zero(), rms_v = Vec3::Zero(), rms_w = Vec3::Zero();
  double max_v = 0.0;                // largest velocity error on any axis
  double rms_angle = 0.0;            // |Log(Rᵀ R̂)| RMS (3 axes together)
  Vec3 rms_F = Vec3::Zero();         // m·K_I high-pass of e_v: observer force noise, N
  Vec3 rms_tau = Vec3::Zero();       // I·K_I high-pass of e_ω: observer torque noise, N·m
  double lag_s = 0.0;                // −<e_p·v>/<|v|²>: positive = estimate behind truth
  Vec3 sigma_v_filter = Vec3::Zero();
  Vec3 sigma_theta_filter = Vec3::Zero();
  int n = 0;
};

// Runs [0, T] at 1 kHz and scores the estimate at every step after t_score_s.
RunStats run(StateEstimator& est, const SimConfig& cfg, double T, double t_score_s, uint64_t seed = 7) {
  Sensors sensors(cfg, seed);
  std::deque<std::pair<double, PoseSample>> in_flight;  // (delivery time, sample)
  int64_t next_slot = 0;
  RunStats st;
  const double m = 1.6, K_I = 5.0;
  const Vec3 I_B(0.030, 0.030, 0.055);
  Vec3 hp_v_int = Vec3::Zero(), hp_w_int = Vec3::Zero(), ev0 = Vec3::Zero(), ew0 = Vec3::Zero();
  double ev_dot_v = 0.0, v2 = 0.0;
  const int64_t N = static_cast<int64_t>(std::llround(T / kDt));
  for (int64_t k = 0; k <= N; ++k) {
    const double t = static_cast<double>(k) * kDt;
    const Truth x = trajectory(t, cfg.speed_scale);
    if (cfg.imu) est.on_imu(sensors.imu(t, x));
    if (t + 1e-9 >= static_cast<double>(next_slot) / kPoseRate_Hz) {
      next_slot = static_cast<int64_t>(std::floor((t + 1e-9) * kPoseRate_Hz)) + 1;
      const PoseSample s = sensors.pose(t, x);  // noise drawn even for dropped slots
      if (!(t >= cfg.dropout_start_s && t < cfg.dropout_end_s)) in_flight.emplace_back(t + cfg.latency_s, s);
    }
    while (!in_flight.empty() && in_flight.front().first <= t + 1e-9) {
      est.on_pose(in_flight.front().second);
      in_flight.pop_front();
    }
    if (t < t_score_s) continue;
    const StateEstimate e = est.estimate(t);
    const Vec3 ep = e.p_W_m - x.p, ev = e.v_W_mps - x.v, ew = e.omega_B_radps - x.w_B;
    if (st.n == 0) {
      ev0 = ev;
      ew0 = ew;
    }
    st.rms_p += ep.cwiseAbs2();
    st.rms_v += ev.cwiseAbs2();
    st.max_v = std::max(st.max_v, ev.cwiseAbs().maxCoeff());
    st.rms_w += ew.cwiseAbs2();
    st.rms_angle += std::pow(angle_between(x.R, e.R_WB), 2);
    // residual observer with a perfect model sees only the estimation error:
    // r = K_I (m e_v − ∫ r dt)  (paper eq. 20): a high-pass K_I s/(s + K_I) of m·e_v
    const Vec3 F = K_I * (m * (ev - ev0) - hp_v_int);
    hp_v_int += F * kDt;
    const Vec3 tau = K_I * (I_B.cwiseProduct(ew - ew0) - hp_w_int);
    hp_w_int += tau * kDt;
    st.rms_F += F.cwiseAbs2();
    st.rms_tau += tau.cwiseAbs2();
    ev_dot_v += ep.dot(x.v);
    v2 += x.v.squaredNorm();
    ++st.n;
  }
  st.rms_p = (st.rms_p / st.n).cwiseSqrt();
  st.rms_v = (st.rms_v / st.n).cwiseSqrt();
  st.rms_w = (st.rms_w / st.n).cwiseSqrt();
  st.rms_angle = std::sqrt(st.rms_angle / st.n);
  st.rms_F = (st.rms_F / st.n).cwiseSqrt();
  st.rms_tau = (st.rms_tau / st.n).cwiseSqrt();
  st.lag_s = -ev_dot_v / v2;
  st.sigma_v_filter = est.velocity_sigma_mps();
  st.sigma_theta_filter = est.attitude_sigma_rad();
  return st;
}

struct Theory {
  double sigma_p, sigma_v, sigma_theta, sigma_w;
};
Theory theory(const StateEstimatorParams& p) {
  const double q = std::pow(p.accel_noise_density_mps2_per_sqrtHz, 2);
  const double r = std::pow(p.pose_position_sigma_m, 2) / kPoseRate_Hz;
  const double qg = std::pow(p.gyro_noise_density_radps_per_sqrtHz, 2);
  const double rt = std::pow(p.pose_attitude_sigma_rad, 2) / kPoseRate_Hz;
  return Theory{std::sqrt(std::sqrt(2.0) * std::pow(q, 0.25) * std::pow(r, 0.75)),
                std::sqrt(std::sqrt(2.0) * std::pow(q, 0.75) * std::pow(r, 0.25)), std::pow(qg * rt, 0.25),
                p.gyro_noise_density_radps_per_sqrtHz * std::sqrt(kImuRate_Hz)};
}

TEST(StateEstimator, TracksCircleWithTiltsWithinNoiseDerivedBounds) {
  StateEstimator est;
  const RunStats st = run(est, SimConfig{}, 40.0, 10.0);
  const Theory th = theory(est.params());
  std::printf("[ estimator ] theory: sigma_p %.3g m, sigma_v %.3g m/s, sigma_theta %.3g rad, sigma_w %.3g rad/s\n",
              th.sigma_p, th.sigma_v, th.sigma_theta, th.sigma_w);
  std::printf("[ estimator ] measured rms_p (%.3g %.3g %.3g) m, rms_v (%.3g %.3g %.3g) m/s\n", st.rms_p.x(),
              st.rms_p.y(), st.rms_p.z(), st.rms_v.x(), st.rms_v.y(), st.rms_v.z());
  std::printf("[ estimator ] measured sigma_R %.3g rad/axis (%.4f deg), rms_w (%.3g %.3g %.3g) rad/s\n",
              st.rms_angle / std::sqrt(3.0), st.rms_angle / std::sqrt(3.0) * 180.0 / kPi, st.rms_w.x(),
              st.rms_w.y(), st.rms_w.z());
  std::printf("[ estimator ] observer noise from estimation: F (%.3g %.3g %.3g) N, tau (%.3g %.3g %.3g) N m\n",
              st.rms_F.x(), st.rms_F.y(), st.rms_F.z(), st.rms_tau.x(), st.rms_tau.y(), st.rms_tau.z());
  std::printf("[ estimator ] filter sigma_v (%.3g %.3g %.3g), lag %.3g ms\n", st.sigma_v_filter.x(),
              st.sigma_v_filter.y(), st.sigma_v_filter.z(), st.lag_s * 1e3);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(st.rms_p[i], 1.6 * th.sigma_p) << "axis " << i;
    EXPECT_GT(st.rms_p[i], 0.5 * th.sigma_p) << "axis " << i;
    EXPECT_LT(st.rms_v[i], 1.6 * th.sigma_v) << "axis " << i;
    EXPECT_GT(st.rms_v[i], 0.5 * th.sigma_v) << "axis " << i;
    EXPECT_LT(st.rms_w[i], 1.2 * th.sigma_w) << "axis " << i;
    EXPECT_GT(st.rms_w[i], 0.8 * th.sigma_w) << "axis " << i;
    // the filter's own uncertainty agrees with its real error (consistency)
    EXPECT_NEAR(st.rms_v[i] / st.sigma_v_filter[i], 1.0, 0.5) << "axis " << i;
    // paper Table 1/2: F̂_ext RMSE 0.139/0.215/0.303 N, τ̂_ext ≥ 0.025 N·m: the state
    // estimate may use at most half of the smallest budget
    EXPECT_LT(st.rms_F[i], 0.5 * 0.139) << "axis " << i;
    EXPECT_LT(st.rms_tau[i], 0.5 * 0.025) << "axis " << i;
  }
  EXPECT_LT(st.rms_angle / std::sqrt(3.0), 1.6 * th.sigma_theta);
  EXPECT_GT(st.rms_angle / std::sqrt(3.0), 0.5 * th.sigma_theta);
  // no lag: a 5 ms delay uncompensated would show as ~ms here
  EXPECT_LT(std::abs(st.lag_s), 0.3e-3);
}

TEST(StateEstimator, FindsGyroAndAccelerometerBiases) {
  StateEstimator est;
  SimConfig cfg;
  Sensors ref(cfg, 7);  // same initial biases as run() uses
  run(est, cfg, 60.0, 59.0);
  const StateEstimate e = est.estimate(60.0);
  // random walks after 60 s: σ_bg √60 ≈ 3e-4 rad/s, σ_ba √60 ≈ 8e-3 m/s² (sim side)
  EXPECT_LT((e.gyro_bias_B_radps - ref.b_g).norm(), 2e-3);
  EXPECT_LT((e.accel_bias_B_mps2 - ref.b_a).norm(), 0.05);
}

TEST(StateEstimator, LatencyCompensationRemovesLag) {
  SimConfig cfg;
  cfg.latency_s = 0.030;  // a slow link makes the effect obvious
  StateEstimatorParams with;
  StateEstimatorParams without;
  without.compensate_latency = false;
  StateEstimator a(with), b(without);
  const RunStats sa = run(a, cfg, 20.0, 5.0);
  const RunStats sb = run(b, cfg, 20.0, 5.0);
  std::printf("[ latency 30 ms ] compensated: rms_p %.3g m, lag %.3g ms; uncompensated: rms_p %.3g m, lag %.3g ms\n",
              sa.rms_p.norm(), sa.lag_s * 1e3, sb.rms_p.norm(), sb.lag_s * 1e3);
  const Theory th = theory(with);
  // compensated: as good as without latency (the output predictor bridges 30 ms of IMU)
  EXPECT_LT(sa.rms_p.maxCoeff(), 2.0 * th.sigma_p);
  EXPECT_LT(std::abs(sa.lag_s), 0.5e-3);
  // uncompensated: the filter trusts 30-ms-old positions and lags by a large part of it
  EXPECT_GT(sb.lag_s, 5e-3);
  EXPECT_GT(sb.rms_p.norm(), 10.0 * sa.rms_p.norm());
}

TEST(StateEstimator, PoseValidFallsAfterTimeoutAndRecovers) {
  StateEstimatorParams p;
  StateEstimator est(p);
  SimConfig cfg;
  cfg.dropout_start_s = 5.0;
  cfg.dropout_end_s = 5.5;
  // run up to a time and look at the estimate there
  auto at = [&](double T) {
    StateEstimator e(p);
    run(e, cfg, T, T);
    return std::make_pair(e.estimate(T), trajectory(T));
  };
  // the last capture before 5.0 s is at 4.9917 s (120 Hz slots)
  const double last_capture = std::floor(5.0 * kPoseRate_Hz - 1e-9) / kPoseRate_Hz;
  EXPECT_TRUE(at(4.99).first.pose_valid);
  EXPECT_TRUE(at(last_capture + p.pose_timeout_s - 0.003).first.pose_valid);
  EXPECT_FALSE(at(last_capture + p.pose_timeout_s + 0.003).first.pose_valid);
  const auto mid = at(5.45);
  EXPECT_FALSE(mid.first.pose_valid);
  // IMU dead reckoning for 0.45 s with estimated biases: bounded drift
  EXPECT_LT((mid.first.p_W_m - mid.second.p).norm(), 0.02);
  // first sample after the dropout is captured at 5.5 s, delivered at 5.505 s
  EXPECT_FALSE(at(5.5 + cfg.latency_s - 0.002).first.pose_valid);
  EXPECT_TRUE(at(5.5 + cfg.latency_s + 0.001).first.pose_valid);
  // and the position error is back to noise level within 0.3 s
  const auto after = at(5.8);
  EXPECT_LT((after.first.p_W_m - after.second.p).norm(), 5.0 * theory(p).sigma_p * std::sqrt(3.0));
}

TEST(StateEstimator, PassThroughIsExact) {
  StateEstimatorParams p;
  p.mode = EstimatorMode::PassThrough;
  StateEstimator est(p);
  EXPECT_FALSE(est.estimate(0.0).pose_valid);
  for (int k = 0; k < 500; ++k) {
    const double t = 0.00137 * k;
    const Truth x = trajectory(t);
    StateEstimate in;
    in.t_s = t;
    in.p_W_m = x.p;
    in.v_W_mps = x.v;
    in.R_WB = x.R;
    in.omega_B_radps = x.w_B;
    in.accel_W_mps2 = x.a;
    in.pose_valid = true;
    est.on_truth(in);
    est.on_imu(ImuSample{t, Vec3(1, 2, 3), Vec3(4, 5, 6)});  // ignored in pass-through
    const StateEstimate out = est.estimate(t);
    ASSERT_EQ(out.t_s, in.t_s);
    for (int i = 0; i < 3; ++i) {
      ASSERT_EQ(out.p_W_m[i], in.p_W_m[i]);
      ASSERT_EQ(out.v_W_mps[i], in.v_W_mps[i]);
      ASSERT_EQ(out.omega_B_radps[i], in.omega_B_radps[i]);
      ASSERT_EQ(out.accel_W_mps2[i], in.accel_W_mps2[i]);
      for (int j = 0; j < 3; ++j) ASSERT_EQ(out.R_WB(i, j), in.R_WB(i, j));
    }
    ASSERT_TRUE(out.pose_valid);
  }
  // stale truth: pose_valid falls after pose_timeout_s
  EXPECT_FALSE(est.estimate(0.00137 * 499 + p.pose_timeout_s + 0.01).pose_valid);
  Measurement m;
  write_state(est.estimate(0.5), m);
  EXPECT_EQ(m.p_W_m, trajectory(0.00137 * 499).p);
}

TEST(StateEstimator, NoiseFreeFilterConvergesToTruth) {
  // exact sensors: the only errors left are the filter's discretisation (trapezoid at
  // 1 kHz: O(jerk·Δt³) per step, corrected by every pose) and the initial transient
  StateEstimator est;
  SimConfig cfg;
  cfg.noise = false;
  Sensors s(cfg, 1);
  const RunStats st = run(est, cfg, 20.0, 10.0);
  (void)s;
  std::printf("[ noise-free ] rms_p %.3g m, rms_v %.3g m/s, rms angle %.3g rad\n", st.rms_p.maxCoeff(),
              st.rms_v.maxCoeff(), st.rms_angle);
  EXPECT_LT(st.rms_p.maxCoeff(), 1e-7);
  EXPECT_LT(st.rms_v.maxCoeff(), 1e-6);
  EXPECT_LT(st.rms_angle, 1e-7);
  // with zero bias in the sensors the bias states stay near zero
  EXPECT_LT(est.estimate(20.0).gyro_bias_B_radps.norm(), 1e-6);
  EXPECT_LT(est.estimate(20.0).accel_bias_B_mps2.norm(), 1e-5);
}

// start_at: the filters begin at a known state (as a simulation's initial condition). With
// v known to σ_v = known_velocity_sigma_mps the first poses cannot move v by more than the
// sensors justify. Bound on the largest error over the first 0.2 s: the unknown
// accelerometer bias (|b_a| = 0.14 m/s² here) integrates to ≤ 0.03 m/s before the filter
// has found it, plus 4× the steady-state σ_v (theory(), ~4 mm/s). With σ_v = 1 m/s instead,
// the pose 8 ms after the start turns its position noise into velocity with the gain
// K_v = σ_v² dt / (2σ_p² + σ_v² dt²) ≈ 120 s⁻¹: σ_p = 0.5 mm gives ≈ 0.06 m/s per axis
// (1σ; the largest of 3 axes and several poses is more), however well v was known.
TEST(StateEstimator, StartAtAKnownStateKeepsPoseNoiseOutOfTheVelocity) {
  auto max_v_error_after_start = [](double sigma_v_mps) {
    StateEstimatorParams p;
    p.known_velocity_sigma_mps = sigma_v_mps;
    StateEstimator est(p);
    const Truth x0 = trajectory(0.0);
    StateEstimate known;
    known.t_s = 0.0;
    known.p_W_m = x0.p;
    known.v_W_mps = x0.v;
    known.R_WB = x0.R;
    known.pose_valid = true;
    est.start_at(known);
    EXPECT_TRUE(est.initialized());
    EXPECT_EQ(est.estimate(0.0).v_W_mps, x0.v);
    EXPECT_LE(est.velocity_sigma_mps().maxCoeff(), sigma_v_mps * (1.0 + 1e-12));
    SimConfig cfg;
    return run(est, cfg, 0.2, 0.0).max_v;
  };
  const double known = max_v_error_after_start(StateEstimatorParams{}.known_velocity_sigma_mps);
  const double loose = max_v_error_after_start(1.0);
  std::printf("[ start_at ] largest v error over the first 0.2 s: %.4f m/s (sigma_v 0.01), %.4f m/s (sigma_v 1)\n",
              known, loose);
  EXPECT_LT(known, 0.03 + 4.0 * theory(StateEstimatorParams{}).sigma_v);
  EXPECT_GT(loose, 0.06);

  // bad input is rejected and counted; the estimator stays uninitialised
  StateEstimator est;
  StateEstimate bad;
  bad.v_W_mps = Vec3(std::nan(""), 0.0, 0.0);
  est.start_at(bad);
  EXPECT_FALSE(est.initialized());
  EXPECT_EQ(est.stats().pose_rejected_bad, 1);
}

TEST(StateEstimator, RejectsBadSamplesAndNeverReturnsNaN) {
  StateEstimator est;
  const double nan = std::nan("");
  est.on_pose(PoseSample{0.0, Vec3(0, 0, 1), Mat3::Identity()});
  ASSERT_TRUE(est.initialized());
  est.on_imu(ImuSample{0.001, Vec3(nan, 0, 0), Vec3(0, 0, 9.81)});
  est.on_imu(ImuSample{0.002, Vec3::Zero(), Vec3(0, 0, 1e30)});
  est.on_imu(ImuSample{0.003, Vec3::Zero(), Vec3(0, 0, 9.81)});
  est.on_imu(ImuSample{0.003, Vec3::Zero(), Vec3(0, 0, 9.81)});  // not increasing in time
  EXPECT_EQ(est.stats().imu_rejected, 3);
  EXPECT_EQ(est.stats().imu_accepted, 1);
  est.on_pose(PoseSample{0.004, Vec3(nan, 0, 0), Mat3::Identity()});
  est.on_pose(PoseSample{0.004, Vec3::Zero(), 2.0 * Mat3::Identity()});  // not a rotation
  Mat3 reflection = Mat3::Identity();
  reflection(2, 2) = -1.0;
  est.on_pose(PoseSample{0.004, Vec3::Zero(), reflection});
  EXPECT_EQ(est.stats().pose_rejected_bad, 3);
  const StateEstimate e = est.estimate(0.004);
  EXPECT_TRUE(e.p_W_m.allFinite() && e.v_W_mps.allFinite() && e.R_WB.allFinite() && e.omega_B_radps.allFinite());
  EXPECT_NEAR(e.p_W_m.z(), 1.0, 1e-6);
  EXPECT_THROW(StateEstimator(StateEstimatorParams{.pose_timeout_s = 0.0}), std::invalid_argument);
  StateEstimatorParams bad;
  bad.pose_position_sigma_m = -1.0;
  EXPECT_NE(validate_state_estimator_params(bad).find("estimator.pose_position_sigma_m"), std::string::npos);
}

TEST(StateEstimator, RejectsPosesOlderThanTheCore) {
  StateEstimator est;  // max_pose_delay_s = 0.05
  est.on_pose(PoseSample{0.0, Vec3::Zero(), Mat3::Identity()});
  for (int k = 1; k <= 200; ++k) est.on_imu(ImuSample{k * kDt, Vec3::Zero(), Vec3(0, 0, kGravity_mps2)});
  est.on_pose(PoseSample{0.2 - 0.03, Vec3::Zero(), Mat3::Identity()});  // 30 ms old: fine
  EXPECT_EQ(est.stats().pose_accepted, 2);
  est.on_pose(PoseSample{0.2 - 0.08, Vec3::Zero(), Mat3::Identity()});  // 80 ms: too old
  EXPECT_EQ(est.stats().pose_rejected_old, 1);
  EXPECT_LE(est.core_time_s(), 0.2);
  EXPECT_GE(est.core_time_s(), 0.2 - est.params().max_pose_delay_s - kDt);
}

TEST(StateEstimator, PoseOnlyFallbackEstimatesVelocity) {
  // no IMU at all (e.g. a hardware link without one): velocity from positions alone
  StateEstimator est;
  SimConfig cfg;
  cfg.imu = false;
  cfg.speed_scale = 0.3;  // slow circle: 0.3 m/s, 0.09 m/s²
  const RunStats st = run(est, cfg, 30.0, 10.0);
  // constant-velocity model, white acceleration q: σ_v = √(√2 q^(3/4) r^(1/4)) (see top) is
  // the filter's modelled variance; the real motion accelerates far less than q assumes,
  // so the actual error is the noise-driven part only: an upper bound, not an estimate.
  const double q = est.params().pose_only_accel_psd_m2ps3;
  const double r = std::pow(est.params().pose_position_sigma_m, 2) / kPoseRate_Hz;
  const double sigma_v = std::sqrt(std::sqrt(2.0) * std::pow(q, 0.75) * std::pow(r, 0.25));
  std::printf("[ pose-only ] rms_p %.3g m, rms_v %.3g m/s (theory %.3g)\n", st.rms_p.maxCoeff(), st.rms_v.maxCoeff(),
              sigma_v);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(st.rms_v[i], sigma_v) << "axis " << i;
    EXPECT_LT(st.rms_p[i], 2.0 * est.params().pose_position_sigma_m) << "axis " << i;
  }
  EXPECT_EQ(est.estimate(30.0).omega_B_radps, Vec3::Zero());
  EXPECT_TRUE(est.estimate(30.0).pose_valid);
}

TEST(StateEstimator, OmegaLowPassReducesNoiseAsDesigned) {
  // first-order low-pass y += α(x − y), α = 1 − e^(−2π f_c Δt), on white noise:
  // Var(y)/Var(x) = α / (2 − α)
  StateEstimatorParams p;
  p.omega_lowpass_Hz = 20.0;
  StateEstimator raw, lp(p);
  Rng rng(3);
  const double sigma = 0.01;
  double s_raw = 0.0, s_lp = 0.0;
  int n = 0;
  raw.on_pose(PoseSample{0.0, Vec3::Zero(), Mat3::Identity()});
  lp.on_pose(PoseSample{0.0, Vec3::Zero(), Mat3::Identity()});
  for (int k = 1; k <= 20000; ++k) {
    const ImuSample s{k * kDt, sigma * Vec3(rng.normal(), rng.normal(), rng.normal()), Vec3(0, 0, kGravity_mps2)};
    raw.on_imu(s);
    lp.on_imu(s);
    if (k % 8 == 0) {  // keep the pose stream alive (and the biases near zero)
      raw.on_pose(PoseSample{k * kDt, Vec3::Zero(), Mat3::Identity()});
      lp.on_pose(PoseSample{k * kDt, Vec3::Zero(), Mat3::Identity()});
    }
    if (k < 1000) continue;
    s_raw += raw.estimate(k * kDt).omega_B_radps.squaredNorm();
    s_lp += lp.estimate(k * kDt).omega_B_radps.squaredNorm();
    ++n;
  }
  const double alpha = 1.0 - std::exp(-2.0 * kPi * 20.0 * kDt);
  EXPECT_NEAR(std::sqrt(s_lp / s_raw), std::sqrt(alpha / (2.0 - alpha)), 0.1 * std::sqrt(alpha / (2.0 - alpha)));
}

// The core takes its mean after each IMU sample from the output (which computed it from
// the same state with the same function) instead of propagating it again. That is a cache:
// the estimates must equal, bit for bit, those of an estimator that propagates everything
// itself: with short and long latencies (long: more buffered samples than the cache
// keeps, so the oldest are propagated again), IMU gaps (pose-only intervals, where the
// core and output predict without the IMU) and poses newer than every IMU sample (which
// leave the core ahead of the IMU stream: without latency compensation and with IMU
// samples that arrive later than the poses).
TEST(StateEstimator, CoreReusesTheOutputsMeansBitForBit) {
  struct Case {
    double latency_s;
    bool compensate;
    double imu_gap_start_s, imu_gap_end_s;
    int imu_delay_steps;
  };
  for (const Case& c : {Case{0.005, true, 1.0, 1.2, 0}, Case{0.045, true, 0.7, 0.8, 0},
                        Case{0.012, false, 1.3, 1.35, 0}, Case{0.002, false, 1.3, 1.35, 15}}) {
    StateEstimatorParams p;
    p.compensate_latency = c.compensate;
    StateEstimator with(p), without(p);
    StateEstimatorTestPeer::set_reuse_output_means(without, false);
    SimConfig cfg;
    Sensors sensors(cfg, 11);
    std::deque<std::pair<double, PoseSample>> in_flight;
    std::deque<ImuSample> imu_in_flight;
    int64_t next_slot = 0;
    int64_t differing = 0;
    for (int64_t k = 0; k <= 2500; ++k) {
      const double t = static_cast<double>(k) * kDt;
      const Truth x = trajectory(t, 2.0);
      const ImuSample imu = sensors.imu(t, x);
      if (!(t >= c.imu_gap_start_s && t < c.imu_gap_end_s)) imu_in_flight.push_back(imu);
      const int delay_steps = t < 1.0 ? c.imu_delay_steps : 0;  // late IMU samples, then on time
      while (!imu_in_flight.empty() && imu_in_flight.front().t_s <= t - delay_steps * kDt + 1e-9) {
        with.on_imu(imu_in_flight.front());
        without.on_imu(imu_in_flight.front());
        imu_in_flight.pop_front();
      }
      if (t + 1e-9 >= static_cast<double>(next_slot) / kPoseRate_Hz) {
        next_slot = static_cast<int64_t>(std::floor((t + 1e-9) * kPoseRate_Hz)) + 1;
        in_flight.emplace_back(t + c.latency_s, sensors.pose(t, x));
      }
      while (!in_flight.empty() && in_flight.front().first <= t + 1e-9) {
        with.on_pose(in_flight.front().second);
        without.on_pose(in_flight.front().second);
        in_flight.pop_front();
      }
      const StateEstimate a = with.estimate(t), b = without.estimate(t);
      const bool same = a.p_W_m == b.p_W_m && a.v_W_mps == b.v_W_mps && a.R_WB == b.R_WB &&
                        a.omega_B_radps == b.omega_B_radps && a.accel_W_mps2 == b.accel_W_mps2 &&
                        a.gyro_bias_B_radps == b.gyro_bias_B_radps && a.accel_bias_B_mps2 == b.accel_bias_B_mps2 &&
                        a.pose_valid == b.pose_valid;
      if (!same) ++differing;
    }
    SCOPED_TRACE("latency " + std::to_string(c.latency_s));
    EXPECT_EQ(differing, 0);
    EXPECT_EQ(with.position_sigma_m(), without.position_sigma_m());
    EXPECT_EQ(with.attitude_sigma_rad(), without.attitude_sigma_rad());
    // the reuse really happened (and, with the long latency, the fallback too)
    // the reuse really happened where it can: the core consumes the oldest buffered
    // samples, the cache keeps the newest, so beyond ~kEstimatorMeanCache samples of
    // latency the core propagates them itself; while the poses are newer than the IMU
    // samples nothing is buffered for the core
    EXPECT_EQ(without.stats().core_means_reused, 0);
    if (c.latency_s > kEstimatorMeanCache * kDt) {
      EXPECT_GT(with.stats().core_means_computed, 2000);
    } else if (c.imu_delay_steps > 0) {  // the core is ahead of the late IMU samples until 1 s
      EXPECT_GT(with.stats().core_means_reused, 500);
      EXPECT_EQ(with.stats().core_means_computed, 0);
    } else {
      EXPECT_GT(with.stats().core_means_reused, 2000);
      EXPECT_EQ(with.stats().core_means_computed, 0);
    }
    EXPECT_EQ(with.stats().pose_accepted, without.stats().pose_accepted);
    EXPECT_GT(with.stats().pose_accepted, 250);
  }
}

}  // namespace
}  // namespace phui
