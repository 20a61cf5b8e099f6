// Simulated sensors: MotionCapture (rate, latency, noise, dropouts) and Imu (specific
// force, noise, bias random walk), plus the default sensors feeding the default
// StateEstimator at hover (the §8 estimator experiment's situation).
//
// Statistical tolerances: for N independent N(0, σ²) draws the sample mean has standard
// error σ/√N and the sample standard deviation s has s/σ ≈ 1 ± 1/√(2N) (χ²_{N−1}/(N−1)
// has variance 2/(N−1)). Bounds are 4 standard errors (a false failure ~1e-4 per check,
// and the seeds are fixed, so a test either always passes or always fails).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "engine/imu.hpp"
#include "engine/motion_capture.hpp"
#include "vehicles/state_estimator.hpp"

namespace phui {
namespace {

constexpr double kDt = 0.001;  // 1 kHz physics

Mat3 tilted() { return R_from_rpy(0.2, -0.1, 1.0); }

struct Delivery {
  double t_deliver;
  PoseSample s;
};

// Steps a MotionCapture at physics rate dt over [0, T) with a static truth.
std::vector<Delivery> run_mocap(MotionCapture& mc, double T, double dt = kDt, const Vec3& p = Vec3(1, 2, 3),
                                const Mat3& R = tilted()) {
  std::vector<Delivery> out;
  const int64_t n = static_cast<int64_t>(std::llround(T / dt));
  for (int64_t k = 0; k < n; ++k) {
    const double t = static_cast<double>(k) * dt;
    mc.step(t, p, R);
    for (const PoseSample& s : mc.delivered()) out.push_back({t, s});
  }
  return out;
}

// ---- MotionCapture ------------------------------------------------------------------------

TEST(MotionCapture, CapturesAt120HzForAnyPhysicsRate) {
  for (const double dt : {0.001, 1.0 / 240.0, 0.0005}) {
    MocapParams p;
    p.latency_s = 0.0;  // count captures in [0, 10) directly
    MotionCapture mc(p, 1);
    const auto out = run_mocap(mc, 10.0, dt);
    EXPECT_NEAR(static_cast<double>(out.size()), 1200.0, 1.0) << "dt " << dt;
    // slots are k/120 s: every capture is within one physics step after its slot
    for (size_t i = 0; i < out.size(); ++i) {
      const double slot = static_cast<double>(i) / 120.0;
      EXPECT_GE(out[i].s.t_s, slot - 1e-9);
      EXPECT_LT(out[i].s.t_s, slot + dt);
    }
  }
}

TEST(MotionCapture, DeliversAfterTheLatency) {
  MocapParams p;  // latency 5 ms
  MotionCapture mc(p, 2);
  const auto out = run_mocap(mc, 2.0);
  ASSERT_GT(out.size(), 200u);
  for (const Delivery& d : out) {
    EXPECT_GE(d.t_deliver - d.s.t_s, p.latency_s - 1e-9);
    EXPECT_LT(d.t_deliver - d.s.t_s, p.latency_s + kDt);  // the first step after it
  }
  // in flight at any time: ceil(latency·rate) at most
  EXPECT_LE(mc.pending_count(), 1);
  // 20 ms latency at 120 Hz: 3 samples in flight at times
  MocapParams slow;
  slow.latency_s = 0.020;
  MotionCapture mc2(slow, 2);
  int max_pending = 0;
  for (int k = 0; k < 1000; ++k) {
    mc2.step(k * kDt, Vec3::Zero(), Mat3::Identity());
    max_pending = std::max(max_pending, mc2.pending_count());
  }
  EXPECT_EQ(max_pending, 3);
}

TEST(MotionCapture, NoiseSigmaWithinSamplingError) {
  MocapParams p;
  MotionCapture mc(p, 3);
  const Vec3 p0(1, 2, 3);
  const Mat3 R0 = tilted();
  const auto out = run_mocap(mc, 100.0, kDt, p0, R0);
  const double N = static_cast<double>(out.size());
  ASSERT_NEAR(N, 12000.0, 2.0);
  Vec3 mp = Vec3::Zero(), sp = Vec3::Zero(), mr = Vec3::Zero(), sr = Vec3::Zero();
  for (const Delivery& d : out) {
    const Vec3 ep = d.s.p_W_m - p0;
    const Eigen::AngleAxisd aa(R0.transpose() * d.s.R_WB);  // body-frame noise rotation
    const Vec3 er = aa.angle() * aa.axis();
    mp += ep;
    sp += ep.cwiseAbs2();
    mr += er;
    sr += er.cwiseAbs2();
  }
  mp /= N;
  mr /= N;
  for (int i = 0; i < 3; ++i) {
    const double s_p = std::sqrt(sp[i] / N - mp[i] * mp[i]);
    const double s_r = std::sqrt(sr[i] / N - mr[i] * mr[i]);
    EXPECT_NEAR(mp[i], 0.0, 4.0 * p.position_noise_m / std::sqrt(N));
    EXPECT_NEAR(mr[i], 0.0, 4.0 * p.attitude_noise_rad / std::sqrt(N));
    EXPECT_NEAR(s_p / p.position_noise_m, 1.0, 4.0 / std::sqrt(2.0 * N));
    EXPECT_NEAR(s_r / p.attitude_noise_rad, 1.0, 4.0 / std::sqrt(2.0 * N));
  }
}

TEST(MotionCapture, NoiseOffIsExactTruth) {
  MocapParams p;
  p.noise_enabled = false;
  MotionCapture mc(p, 4);
  const auto out = run_mocap(mc, 0.5);
  ASSERT_FALSE(out.empty());
  for (const Delivery& d : out) {
    EXPECT_EQ(d.s.p_W_m, Vec3(1, 2, 3));
    EXPECT_EQ(d.s.R_WB, tilted());
  }
}

TEST(MotionCapture, DropoutWindowsProduceNoSamples) {
  MocapParams p;
  p.dropout_windows = {{2.0, 3.0}};
  MotionCapture mc(p, 5);
  ASSERT_TRUE(mc.add_dropout_window(5.0, 5.5));  // at run time, e.g. a failsafe test
  EXPECT_FALSE(mc.add_dropout_window(6.0, 6.0));  // empty window refused
  const auto out = run_mocap(mc, 10.0);
  for (const Delivery& d : out) {
    EXPECT_FALSE(d.s.t_s >= 2.0 && d.s.t_s < 3.0) << d.s.t_s;
    EXPECT_FALSE(d.s.t_s >= 5.0 && d.s.t_s < 5.5) << d.s.t_s;
  }
  // 1.5 s of the 10 s lost: 180 of 1200 slots (±1 for the edges), counted as dropped
  EXPECT_NEAR(static_cast<double>(mc.dropped_count()), 180.0, 1.0);
  EXPECT_NEAR(static_cast<double>(mc.captured_count()), 1020.0, 1.0);
  EXPECT_TRUE(mc.in_dropout(2.5));
  EXPECT_FALSE(mc.in_dropout(3.0));
}

TEST(MotionCapture, DropoutsDoNotChangeTheNoiseOfOtherSamples) {
  MocapParams a;
  MocapParams b;
  b.dropout_windows = {{1.0, 1.5}};
  MotionCapture ma(a, 6), mb(b, 6);
  const auto oa = run_mocap(ma, 3.0);
  const auto ob = run_mocap(mb, 3.0);
  size_t j = 0;
  for (const Delivery& d : ob) {
    while (j < oa.size() && oa[j].s.t_s < d.s.t_s) ++j;
    ASSERT_LT(j, oa.size());
    EXPECT_EQ(oa[j].s.p_W_m, d.s.p_W_m);
  }
}

TEST(MotionCapture, RandomDropoutsMatchRateAndDuration) {
  // alternating renewal process: gaps ~ Exp(1/λ), dropouts ~ Exp(d̄);
  // long-run fraction of lost slots = d̄ / (1/λ + d̄)
  MocapParams p;
  p.dropout_rate_per_s = 0.5;
  p.dropout_mean_duration_s = 0.2;
  p.latency_s = 0.0;
  MotionCapture mc(p, 7);
  const double T = 4000.0;
  run_mocap(mc, T, 1.0 / 240.0);
  const double slots = static_cast<double>(mc.dropped_count() + mc.captured_count());
  const double fraction = static_cast<double>(mc.dropped_count()) / slots;
  const double expected = 0.2 / (2.0 + 0.2);
  // ≈ T/2.2 = 1818 cycles; each contributes an Exp(0.2 s) dropout (σ = mean) and the
  // total cycle time is itself random: relative standard error ≈ √(2/cycles) ≈ 3.3 %
  const double cycles = T / 2.2;
  EXPECT_NEAR(fraction / expected, 1.0, 4.0 * std::sqrt(2.0 / cycles));
}

TEST(MotionCapture, DeterministicPerSeed) {
  MocapParams p;
  p.dropout_rate_per_s = 1.0;
  MotionCapture a(p, 42), b(p, 42), c(p, 43);
  const auto oa = run_mocap(a, 5.0), ob = run_mocap(b, 5.0), oc = run_mocap(c, 5.0);
  ASSERT_EQ(oa.size(), ob.size());
  for (size_t i = 0; i < oa.size(); ++i) {
    EXPECT_EQ(oa[i].s.t_s, ob[i].s.t_s);
    EXPECT_EQ(oa[i].s.p_W_m, ob[i].s.p_W_m);
    EXPECT_EQ(oa[i].s.R_WB, ob[i].s.R_WB);
  }
  bool differs = oa.size() != oc.size();
  for (size_t i = 0; !differs && i < oa.size(); ++i) differs = oa[i].s.p_W_m != oc[i].s.p_W_m;
  EXPECT_TRUE(differs);
}

TEST(MotionCapture, RejectsBadInputAndParams) {
  MotionCapture mc(MocapParams{}, 8);
  mc.step(0.0, Vec3(std::nan(""), 0, 0), Mat3::Identity());
  EXPECT_EQ(mc.rejected_inputs(), 1);
  mc.step(1.0, Vec3::Zero(), Mat3::Identity());
  mc.step(0.5, Vec3::Zero(), Mat3::Identity());  // time went backwards
  EXPECT_EQ(mc.rejected_inputs(), 2);
  EXPECT_TRUE(mc.delivered().empty());
  MocapParams bad;
  bad.rate_Hz = 0.0;
  EXPECT_NE(validate_mocap_params(bad).find("mocap.rate_Hz"), std::string::npos);
  bad = MocapParams{};
  bad.latency_s = 1.0;  // 120 samples in flight: more than the queue holds
  EXPECT_NE(validate_mocap_params(bad).find("mocap.latency_s"), std::string::npos);
  EXPECT_THROW(MotionCapture(bad, 1), std::invalid_argument);
  bad = MocapParams{};
  bad.dropout_windows = {{1.0, 0.5}};
  EXPECT_NE(validate_mocap_params(bad).find("mocap.dropout_windows[0]"), std::string::npos);
}

// ---- Imu --------------------------------------------------------------------------------------

TEST(Imu, SpecificForceOfTheTruth) {
  ImuParams p;
  p.noise_enabled = false;
  p.rate_Hz = 1000.0;  // a sample per step: each one the truth of its step
  Imu imu(p, 1);
  ImuSample s;
  // at rest, level: f_B = (0, 0, g), ω = 0
  ASSERT_TRUE(imu.step(0.0, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), s));
  EXPECT_NEAR((s.accel_B_mps2 - Vec3(0, 0, kGravity_mps2)).norm(), 0.0, 1e-12);
  EXPECT_EQ(s.gyro_B_radps, Vec3::Zero());
  // at rest, rolled by φ: f_B = R_x(φ)ᵀ g e3 = g (0, sin φ, cos φ)
  const double phi = 0.5;
  ASSERT_TRUE(imu.step(0.001, Vec3(0.1, 0.2, 0.3), Vec3::Zero(), Rx(phi), s));
  EXPECT_NEAR((s.accel_B_mps2 - kGravity_mps2 * Vec3(0, std::sin(phi), std::cos(phi))).norm(), 0.0, 1e-12);
  EXPECT_EQ(s.gyro_B_radps, Vec3(0.1, 0.2, 0.3));
  // free fall: the accelerometer reads zero
  ASSERT_TRUE(imu.step(0.002, Vec3::Zero(), -kGravity_mps2 * Vec3::UnitZ(), tilted(), s));
  EXPECT_NEAR(s.accel_B_mps2.norm(), 0.0, 1e-12);
}

TEST(Imu, SamplesAtItsRate) {
  for (const double rate_Hz : {500.0, 1000.0}) {
    for (const bool average : {true, false}) {
      for (const double dt : {0.001, 0.0005, 0.00025}) {
        ImuParams p;
        p.rate_Hz = rate_Hz;
        p.average_physics_steps = average;
        Imu imu(p, 2);
        ImuSample s;
        int n = 0;
        const int steps = static_cast<int>(std::llround(2.0 / dt));
        for (int k = 0; k < steps; ++k) n += imu.step(k * dt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), s);
        EXPECT_NEAR(n, 2.0 * rate_Hz, 1) << "rate " << rate_Hz << " Hz, dt " << dt << ", average " << average;
      }
    }
  }
}

// truth that varies every step (k: the physics step): rates, acceleration and attitude
Vec3 omega_at(int k) { return Vec3(0.01 * k, -0.02 * k, 0.3 + 0.001 * k * k); }
Vec3 accel_at(int k) { return Vec3(0.5 * std::sin(0.3 * k), -0.2 * k, 1.0 + 0.1 * std::cos(k)); }
Mat3 attitude_at(int k) { return Rx(0.02 * k) * tilted(); }

TEST(Imu, SampleIsTheMeanOfItsPhysicsStepsStampedAtTheirMeanTime) {
  // 500 Hz from 1 kHz steps: sample j averages steps 2j−1 and 2j (the first, step 0 alone)
  ImuParams p;
  p.noise_enabled = false;
  Imu imu(p, 4);
  int n = 0;
  for (int k = 0; k < 40; ++k) {
    ImuSample s;
    const bool sampled = imu.step(k * kDt, omega_at(k), accel_at(k), attitude_at(k), s);
    ASSERT_EQ(sampled, k % 2 == 0) << "step " << k;
    if (!sampled) continue;
    ++n;
    const int first = k == 0 ? 0 : k - 1;
    Vec3 w = Vec3::Zero(), f = Vec3::Zero();
    double t = 0.0;
    for (int i = first; i <= k; ++i) {
      w += omega_at(i);
      f += attitude_at(i).transpose() * (accel_at(i) + kGravity_mps2 * Vec3::UnitZ());
      t += i * kDt;
    }
    const double m = k - first + 1;
    EXPECT_NEAR(s.t_s, t / m, 1e-15) << "step " << k;
    EXPECT_NEAR((s.gyro_B_radps - w / m).norm(), 0.0, 1e-14) << "step " << k;
    EXPECT_NEAR((s.accel_B_mps2 - f / m).norm(), 0.0, 1e-13) << "step " << k;
  }
  EXPECT_EQ(n, 20);
}

TEST(Imu, WithOneStepPerSampleOrWithoutAveragingASampleIsItsStepsTruth) {
  // the zero-order hold: bit for bit the truth of the sample's step, noise included (the
  // same draws), whether averaging is on with one step per sample or off at any rate
  for (const double rate_Hz : {1000.0, 500.0}) {
    ImuParams on, off;
    on.rate_Hz = off.rate_Hz = rate_Hz;
    off.average_physics_steps = false;
    Imu a(on, 9), b(off, 9);
    ImuParams hold = off;
    hold.noise_enabled = false;
    Imu c(hold, 9);
    for (int k = 0; k < 200; ++k) {
      ImuSample sa, sb, sc;
      const bool ya = a.step(k * kDt, omega_at(k), accel_at(k), attitude_at(k), sa);
      const bool yb = b.step(k * kDt, omega_at(k), accel_at(k), attitude_at(k), sb);
      ASSERT_TRUE(c.step(k * kDt, omega_at(k), accel_at(k), attitude_at(k), sc) == yb);
      ASSERT_EQ(ya, yb) << "step " << k;
      if (!yb) continue;
      const Vec3 f = attitude_at(k).transpose() * (accel_at(k) + kGravity_mps2 * Vec3::UnitZ());
      ASSERT_EQ(sb.t_s, k * kDt);
      ASSERT_EQ(sc.gyro_B_radps, omega_at(k)) << "step " << k;
      ASSERT_EQ(sc.accel_B_mps2, f) << "step " << k;
      if (rate_Hz == 1000.0) {
        ASSERT_EQ(sa.t_s, sb.t_s);
        ASSERT_EQ(sa.gyro_B_radps, sb.gyro_B_radps) << "step " << k;
        ASSERT_EQ(sa.accel_B_mps2, sb.accel_B_mps2) << "step " << k;
      }
    }
  }
}

TEST(Imu, AnImpactBetweenSamplesIsInTheAveragedVelocityChange) {
  // a 1 ms, 50 m/s² impact at an odd step (between two 500 Hz samples): the averaged
  // samples integrate to the truth's velocity change, Σ f·(2 ms) = Σ a·(1 ms) (level, no
  // rotation: f − g e3 is the acceleration); a point sample at 500 Hz never sees it
  for (const bool average : {true, false}) {
    ImuParams p;
    p.noise_enabled = false;
    p.average_physics_steps = average;
    Imu imu(p, 5);
    Vec3 dv_truth = Vec3::Zero(), dv_imu = Vec3::Zero();
    for (int k = 1; k <= 20; ++k) {  // (the impact's sample averages steps 11 and 12)
      const Vec3 a = k == 11 ? Vec3(50.0, 0.0, 0.0) : Vec3::Zero();
      dv_truth += a * kDt;
      ImuSample s;
      if (imu.step(k * kDt, Vec3::Zero(), a, Mat3::Identity(), s)) {
        dv_imu += (s.accel_B_mps2 - kGravity_mps2 * Vec3::UnitZ()) * (2.0 * kDt);
      }
    }
    if (average) {
      EXPECT_NEAR((dv_imu - dv_truth).norm(), 0.0, 1e-12);
    } else {
      EXPECT_EQ(dv_imu, Vec3::Zero());
    }
  }
}

TEST(Imu, WhiteNoiseSigmaWithinSamplingError) {
  ImuParams p;
  p.gyro_bias_random_walk_radps2_per_sqrtHz = 0.0;  // constant bias: subtract the truth
  p.accel_bias_random_walk_mps3_per_sqrtHz = 0.0;
  Imu imu(p, 3);
  const double dt = 1.0 / p.rate_Hz;  // a step per sample
  const Vec3 w(0.1, -0.2, 0.3);
  const Mat3 R = tilted();
  const Vec3 f_true = R.transpose() * (kGravity_mps2 * Vec3::UnitZ());
  const int N = 20000;
  Vec3 mg = Vec3::Zero(), sg = Vec3::Zero(), ma = Vec3::Zero(), sa = Vec3::Zero();
  for (int k = 0; k < N; ++k) {
    ImuSample s;
    ASSERT_TRUE(imu.step(k * dt, w, Vec3::Zero(), R, s));
    const Vec3 eg = s.gyro_B_radps - w - imu.gyro_bias_B_radps();
    const Vec3 ea = s.accel_B_mps2 - f_true - imu.accel_bias_B_mps2();
    mg += eg;
    sg += eg.cwiseAbs2();
    ma += ea;
    sa += ea.cwiseAbs2();
  }
  // per-sample σ = density·√rate
  const double sig_g = p.gyro_noise_density_radps_per_sqrtHz * std::sqrt(p.rate_Hz);
  const double sig_a = p.accel_noise_density_mps2_per_sqrtHz * std::sqrt(p.rate_Hz);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(mg[i] / N, 0.0, 4.0 * sig_g / std::sqrt(N));
    EXPECT_NEAR(ma[i] / N, 0.0, 4.0 * sig_a / std::sqrt(N));
    EXPECT_NEAR(std::sqrt(sg[i] / N) / sig_g, 1.0, 4.0 / std::sqrt(2.0 * N));
    EXPECT_NEAR(std::sqrt(sa[i] / N) / sig_a, 1.0, 4.0 / std::sqrt(2.0 * N));
  }
  // the turn-on bias is drawn (and is what the samples carry on average)
  EXPECT_GT(imu.gyro_bias_B_radps().norm(), 0.0);
}

TEST(Imu, BiasRandomWalkGrowsLikeSqrtTime) {
  // b(t) = b0 + random walk: Var(b(t) − b0) = σ_b² t, for the walk advanced every sample
  // (K = 1) and every 10 (the default; T1 and T2 are update times). Over M independent
  // seeds (3 axes each) the sample variance has relative standard error √(2/(3M)).
  for (const int K : {1, 10}) {
    SCOPED_TRACE("bias_update_every_samples = " + std::to_string(K));
    ImuParams p;
    p.gyro_noise_density_radps_per_sqrtHz = 0.0;
    p.accel_noise_density_mps2_per_sqrtHz = 0.0;
    p.bias_update_every_samples = K;
    const int M = 150;
    const double T1 = 2.0, T2 = 8.0;
    double v1g = 0.0, v2g = 0.0, v2a = 0.0;
    for (int m = 0; m < M; ++m) {
      Imu imu(p, derive_seed(99, static_cast<uint64_t>(m)));
      const Vec3 bg0 = imu.gyro_bias_B_radps(), ba0 = imu.accel_bias_B_mps2();
      ImuSample s;
      const int n2 = static_cast<int>(std::llround(T2 / kDt));
      for (int k = 0; k < n2; ++k) {
        imu.step(k * kDt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), s);
        if (k + 1 == static_cast<int>(std::llround(T1 / kDt))) v1g += (imu.gyro_bias_B_radps() - bg0).squaredNorm();
      }
      v2g += (imu.gyro_bias_B_radps() - bg0).squaredNorm();
      v2a += (imu.accel_bias_B_mps2() - ba0).squaredNorm();
    }
    v1g /= 3.0 * M;
    v2g /= 3.0 * M;
    v2a /= 3.0 * M;
    const double tol = 4.0 * std::sqrt(2.0 / (3.0 * M));
    const double sg = p.gyro_bias_random_walk_radps2_per_sqrtHz, sa = p.accel_bias_random_walk_mps3_per_sqrtHz;
    EXPECT_NEAR(v1g / (sg * sg * T1), 1.0, tol);
    EXPECT_NEAR(v2g / (sg * sg * T2), 1.0, tol);
    EXPECT_NEAR(v2a / (sa * sa * T2), 1.0, tol);
  }
}

TEST(Imu, BiasAdvancesAfterEveryKthSampleAndIsHeldBetween) {
  // The samples carry the bias of their time: held for K samples, then one step of the
  // walk; K = 1 is the per-sample walk, draw for draw (a reference written out here: the
  // two turn-on biases, then per sample gyro white, accel white, gyro step, accel step).
  ImuParams p;
  p.rate_Hz = 1000.0;  // a sample per step
  const uint64_t seed = 21;
  {
    p.bias_update_every_samples = 10;
    Imu imu(p, seed);
    Vec3 b = imu.gyro_bias_B_radps();
    ImuSample s;
    for (int k = 0; k < 95; ++k) {
      ASSERT_TRUE(imu.step(k * kDt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), s));
      const bool advanced = imu.gyro_bias_B_radps() != b;
      EXPECT_EQ(advanced, (k + 1) % 10 == 0) << "after sample " << k;
      b = imu.gyro_bias_B_radps();
    }
  }
  p.bias_update_every_samples = 1;
  p.rate_Hz = 1000.0;  // a sample per step
  Imu imu(p, seed);
  Rng ref(seed);
  const double dt = 1.0 / p.rate_Hz;
  auto n3 = [&] { const double x = ref.normal(), y = ref.normal(); return Vec3(x, y, ref.normal()); };
  Vec3 b_g = p.gyro_initial_bias_sigma_radps * n3();
  Vec3 b_a = p.accel_initial_bias_sigma_mps2 * n3();
  const Vec3 omega(0.1, -0.2, 0.3), a_W(0.5, 0.0, -1.0);
  for (int k = 0; k < 200; ++k) {
    ImuSample s;
    ASSERT_TRUE(imu.step(k * kDt, omega, a_W, Mat3::Identity(), s));
    // (the IMU's association: truth + (bias + noise))
    const Vec3 gyro = omega + (b_g + p.gyro_noise_density_radps_per_sqrtHz / std::sqrt(dt) * n3());
    const Vec3 f_B = Mat3::Identity().transpose() * (a_W + p.gravity_mps2 * Vec3::UnitZ());
    const Vec3 accel = f_B + (b_a + p.accel_noise_density_mps2_per_sqrtHz / std::sqrt(dt) * n3());
    b_g += p.gyro_bias_random_walk_radps2_per_sqrtHz * std::sqrt(dt) * n3();
    b_a += p.accel_bias_random_walk_mps3_per_sqrtHz * std::sqrt(dt) * n3();
    ASSERT_EQ(s.gyro_B_radps, gyro) << "sample " << k;
    ASSERT_EQ(s.accel_B_mps2, accel) << "sample " << k;
    ASSERT_EQ(imu.gyro_bias_B_radps(), b_g) << "sample " << k;
    ASSERT_EQ(imu.accel_bias_B_mps2(), b_a) << "sample " << k;
  }
  ImuParams bad;
  bad.bias_update_every_samples = 0;
  EXPECT_NE(validate_imu_params(bad).find("imu.bias_update_every_samples"), std::string::npos);
}

TEST(Imu, DeterministicPerSeedAndRejectsBadInput) {
  Imu a(ImuParams{}, 5), b(ImuParams{}, 5), c(ImuParams{}, 6);
  bool differs = false;
  for (int k = 0; k < 500; ++k) {
    ImuSample sa, sb, sc;
    a.step(k * kDt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), sa);
    b.step(k * kDt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), sb);
    c.step(k * kDt, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), sc);
    ASSERT_EQ(sa.gyro_B_radps, sb.gyro_B_radps);
    ASSERT_EQ(sa.accel_B_mps2, sb.accel_B_mps2);
    differs = differs || sa.gyro_B_radps != sc.gyro_B_radps;
  }
  EXPECT_TRUE(differs);
  ImuSample s;
  EXPECT_FALSE(a.step(1.0, Vec3(INFINITY, 0, 0), Vec3::Zero(), Mat3::Identity(), s));
  EXPECT_FALSE(a.step(0.1, Vec3::Zero(), Vec3::Zero(), Mat3::Identity(), s));  // backwards
  EXPECT_EQ(a.rejected_inputs(), 2);
  ImuParams bad;
  bad.accel_noise_density_mps2_per_sqrtHz = -1.0;
  EXPECT_NE(validate_imu_params(bad).find("imu.accel_noise_density_mps2_per_sqrtHz"), std::string::npos);
  EXPECT_THROW(Imu(bad, 1), std::invalid_argument);
}

// ---- the default sensors feed the default estimator ---------------------------------------

TEST(SensorsToEstimator, HoverWithNoiseMeetsTheObserverBudget) {
  // Hover at 1 m for 60 s (the §8 experiment: the vehicle holds still while weights pull).
  // The residual observer r = K_I (m v − ∫(… + r)) sees velocity error as a high-pass
  // K_I s/(s + K_I) of m·e_v (paper eq. 20): its RMS is the force noise the estimate
  // contributes to F̂_ext. Table 1 allows 0.139 N RMS on x: we require at most a third.
  const MocapParams mp;
  const ImuParams ip;
  MotionCapture mocap(mp, derive_seed(1, stream::kMotionCapture));
  Imu imu(ip, derive_seed(1, stream::kImu));
  StateEstimator est;
  const Vec3 p0(0.5, -0.3, 1.0);
  const Mat3 R0 = Rz(0.7);
  const double m = 1.6, K_I = 5.0, I_z = 0.055, I_xy = 0.030;
  Vec3 integ_F = Vec3::Zero(), integ_t = Vec3::Zero(), ev0 = Vec3::Zero(), ew0 = Vec3::Zero();
  Vec3 sF = Vec3::Zero(), st = Vec3::Zero(), sv = Vec3::Zero(), sw = Vec3::Zero();
  double sR = 0.0;
  int n = 0;
  const double t_score = 10.0;  // after the biases have converged
  for (int k = 0; k <= 60000; ++k) {
    const double t = k * kDt;
    ImuSample s;
    if (imu.step(t, Vec3::Zero(), Vec3::Zero(), R0, s)) est.on_imu(s);
    mocap.step(t, p0, R0);
    for (const PoseSample& ps : mocap.delivered()) est.on_pose(ps);
    if (t < t_score) continue;
    const StateEstimate e = est.estimate(t);
    ASSERT_TRUE(e.pose_valid);
    const Vec3 ev = e.v_W_mps, ew = e.omega_B_radps;
    if (n == 0) {
      ev0 = ev;
      ew0 = ew;
    }
    const Vec3 F = K_I * (m * (ev - ev0) - integ_F);
    integ_F += F * kDt;
    const Vec3 tau = K_I * (Vec3(I_xy, I_xy, I_z).cwiseProduct(ew - ew0) - integ_t);
    integ_t += tau * kDt;
    sF += F.cwiseAbs2();
    st += tau.cwiseAbs2();
    sv += ev.cwiseAbs2();
    sw += ew.cwiseAbs2();
    sR += std::pow(Eigen::AngleAxisd(R0.transpose() * e.R_WB).angle(), 2);
    ++n;
  }
  sF = (sF / n).cwiseSqrt();
  st = (st / n).cwiseSqrt();
  sv = (sv / n).cwiseSqrt();
  sw = (sw / n).cwiseSqrt();
  const double sigma_R = std::sqrt(sR / n / 3.0);
  std::printf("[ hover, default sensors ] sigma_v (%.3g %.3g %.3g) m/s, sigma_R %.3g rad, sigma_w (%.3g %.3g %.3g) rad/s\n",
              sv.x(), sv.y(), sv.z(), sigma_R, sw.x(), sw.y(), sw.z());
  std::printf("[ hover, default sensors ] observer noise F (%.3g %.3g %.3g) N, tau (%.3g %.3g %.3g) N m\n", sF.x(),
              sF.y(), sF.z(), st.x(), st.y(), st.z());
  // theory (see tests/vehicles/test_state_estimator.cpp): σ_v = √(√2 q^(3/4) r^(1/4))
  const double q = std::pow(ip.accel_noise_density_mps2_per_sqrtHz, 2);
  const double r = std::pow(mp.position_noise_m, 2) / mp.rate_Hz;
  const double sigma_v = std::sqrt(std::sqrt(2.0) * std::pow(q, 0.75) * std::pow(r, 0.25));
  const double sigma_w = ip.gyro_noise_density_radps_per_sqrtHz * std::sqrt(ip.rate_Hz);
  const double table1[3] = {0.139, 0.215, 0.303}, table2[3] = {0.027, 0.046, 0.025};
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(sv[i], 1.6 * sigma_v) << "axis " << i;
    EXPECT_LT(sw[i], 1.2 * sigma_w) << "axis " << i;
    EXPECT_LT(sF[i], table1[i] / 3.0) << "axis " << i;
    EXPECT_LT(st[i], table2[i] / 3.0) << "axis " << i;
  }
  EXPECT_LT(sigma_R, mp.attitude_noise_rad);  // filtering beats a single mocap sample
  EXPECT_EQ(est.stats().pose_rejected_old + est.stats().pose_rejected_bad + est.stats().imu_rejected, 0);
}

}  // namespace
}  // namespace phui
