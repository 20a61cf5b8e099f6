// Per-step cost of the simulated sensors, the wind and the state estimator: what each
// vehicle adds to a 1 kHz physics step (the targets: one vehicle ≥ 300× real time,
// i.e. ≈ 3 µs per physics step for everything).
#include <benchmark/benchmark.h>

#include "engine/imu.hpp"
#include "engine/motion_capture.hpp"
#include "engine/wind.hpp"
#include "vehicles/state_estimator.hpp"

namespace phui {
namespace {

constexpr double kDt = 0.001;

// MotionCapture::step at 1 kHz (a 120 Hz capture every ~8 steps, 5 ms latency)
void BM_MotionCaptureStep(benchmark::State& state) {
  MotionCapture mc(MocapParams{}, 1);
  const Vec3 p(1, 2, 3);
  const Mat3 R = R_from_rpy(0.1, 0.2, 0.3);
  int64_t k = 0;
  for (auto _ : state) {
    mc.step(static_cast<double>(k++) * kDt, p, R);
    benchmark::DoNotOptimize(mc.delivered().size());
  }
}
BENCHMARK(BM_MotionCaptureStep);

// Imu::step at 1 kHz (a sample every step)
void BM_ImuStep(benchmark::State& state) {
  Imu imu(ImuParams{}, 1);
  const Mat3 R = R_from_rpy(0.1, 0.2, 0.3);
  ImuSample s;
  int64_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(imu.step(static_cast<double>(k++) * kDt, Vec3(0.1, 0, 0), Vec3::Zero(), R, s));
  }
}
BENCHMARK(BM_ImuStep);

// Wind::step with Dryden turbulence at 1 kHz
void BM_WindStep(benchmark::State& state) {
  WindParams p;
  p.mean_W_mps = Vec3(3, 0, 0);
  p.wind_speed_at_6m_mps = 5.0;
  Wind w(p, 1);
  for (auto _ : state) benchmark::DoNotOptimize(w.step(kDt));
}
BENCHMARK(BM_WindStep);

// One physics step of the estimator side: on_imu every step, on_pose at 120 Hz with 5 ms
// latency, estimate() every other step (a 500 Hz stack)
void BM_StateEstimatorStep(benchmark::State& state) {
  MotionCapture mc(MocapParams{}, 1);
  Imu imu(ImuParams{}, 2);
  StateEstimator est;
  const Vec3 p(1, 2, 3);
  const Mat3 R = R_from_rpy(0.1, 0.2, 0.3);
  // pre-generate samples so that only the estimator is timed
  constexpr int kN = 1 << 14;
  std::vector<ImuSample> imus(kN);
  std::vector<std::vector<PoseSample>> poses(kN);
  for (int k = 0; k < kN; ++k) {
    imu.step(k * kDt, Vec3(0.1, 0, 0), Vec3::Zero(), R, imus[k]);
    mc.step(k * kDt, p, R);
    poses[k].assign(mc.delivered().begin(), mc.delivered().end());
  }
  int64_t k = 0;
  double t_offset = 0.0;
  for (auto _ : state) {
    const int i = static_cast<int>(k % kN);
    if (i == 0 && k > 0) {
      t_offset += kN * kDt;
    }
    ImuSample s = imus[i];
    s.t_s += t_offset;
    est.on_imu(s);
    for (PoseSample ps : poses[i]) {
      ps.t_s += t_offset;
      est.on_pose(ps);
    }
    if (k % 2 == 0) benchmark::DoNotOptimize(est.estimate(s.t_s));
    ++k;
  }
}
BENCHMARK(BM_StateEstimatorStep);

}  // namespace
}  // namespace phui

BENCHMARK_MAIN();
