// The World's sensor pipeline against its model, step by step: a vehicle's measurement at
// each control tick is what its own IMU, mocap and estimator give when they are fed the
// vehicle's true state of every physics step (the snapshot's truth), one step at a time —
// the IMU sample first, then the poses delivered at that step. The World feeds the
// estimator its IMU samples in batches (at ticks, pose deliveries and when its pending
// samples are full); this holds it to the same calls in the same order, bit for bit, at
// 500, 250 and 100 Hz stacks (1, 3 and 9 samples between ticks, the last more than fit).
#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "engine/imu.hpp"
#include "engine/motion_capture.hpp"
#include "engine/rng.hpp"
#include "engine/world.hpp"
#include "vehicles/state_estimator.hpp"

namespace phui {
namespace {

// One vehicle's sensors and estimator, built as the World builds them (World::add_vehicle)
struct ReferenceSensors {
  std::unique_ptr<Imu> imu;
  std::unique_ptr<MotionCapture> mocap;
  std::unique_ptr<StateEstimator> estimator;
  double g_imu = 0.0;

  ReferenceSensors(const WorldDef& wd, const VehicleDef& d) {
    const uint64_t key = stable_hash(d.name);
    ImuParams ip = d.sensors.imu;
    ip.noise_enabled = ip.noise_enabled && d.sensors.noise;
    ip.start_time_s = 0.0;
    ip.gravity_mps2 = wd.gravity_W_mps2.norm();
    g_imu = ip.gravity_mps2;
    MocapParams mp = d.sensors.mocap;
    mp.noise_enabled = mp.noise_enabled && d.sensors.noise;
    mp.start_time_s = 0.0;
    StateEstimatorParams ep = d.sensors.estimator;
    ep.mode = EstimatorMode::Filter;
    imu = std::make_unique<Imu>(ip, derive_seed(wd.seed, stream::kImu, key));
    mocap = std::make_unique<MotionCapture>(mp, derive_seed(wd.seed, stream::kMotionCapture, key));
    estimator = std::make_unique<StateEstimator>(ep);
    StateEstimate truth;
    truth.t_s = 0.0;
    truth.p_W_m = d.p_W_m;
    truth.v_W_mps = d.v_W_mps;
    truth.R_WB = d.R_WB;
    truth.omega_B_radps = d.omega_B_radps;
    truth.pose_valid = true;
    estimator->start_at(truth);
  }

  // (the vehicle's truth after a step, world gravity) => IMU sample, then the poses
  void step(const VehicleSnapshot& sn, const Vec3& g_W) {
    mocap->step(sn.t_s, sn.p_W_m, sn.R_WB);
    ImuSample s;
    const Vec3 a_for_imu = sn.a_W_mps2 - g_W - g_imu * Vec3::UnitZ();
    if (imu->step(sn.t_s, sn.omega_B_radps, a_for_imu, sn.R_WB, s)) estimator->on_imu(s);
    for (const PoseSample& ps : mocap->delivered()) estimator->on_pose(ps);
  }
};

TEST(WorldSensors, MeasurementIsTheEstimatorFedEveryStep) {
  WorldDef wd;
  wd.seed = 11;
  World w(wd);
  std::vector<VehicleDef> defs;
  std::vector<VehicleId> ids;
  std::vector<ReferenceSensors> refs;
  const double rates[] = {500.0, 250.0, 100.0};
  for (int i = 0; i < 3; ++i) {
    VehicleDef d;
    d.name = std::string("v").append(std::to_string(i));
    d.p_W_m = Vec3(2.0 * i, 0.0, 1.0);
    d.trajectory.position_W_m = d.p_W_m + Vec3(0.3, -0.2, 0.4);  // it flies: the truth moves
    d.nominal.control_rate_Hz = rates[i];
    const auto id = w.add_vehicle(d);
    ASSERT_TRUE(id) << id.error();
    defs.push_back(d);
    ids.push_back(id.value());
    refs.emplace_back(wd, d);
  }
  int ticks = 0, poses_between_ticks = 0;
  for (int k = 0; k < 1500; ++k) {
    w.step();
    for (size_t i = 0; i < ids.size(); ++i) {
      const VehicleSnapshot& sn = w.vehicle(ids[i]);
      refs[i].step(sn, wd.gravity_W_mps2);
      if (!sn.control_tick) {
        poses_between_ticks += !refs[i].mocap->delivered().empty();
        continue;
      }
      ++ticks;
      Measurement m;
      write_state(refs[i].estimator->estimate(sn.t_s), m);
      const Measurement& got = sn.measurement;
      ASSERT_EQ(got.t_s, m.t_s) << defs[i].name << " step " << k;
      ASSERT_EQ(got.p_W_m, m.p_W_m) << defs[i].name << " step " << k;
      ASSERT_EQ(got.v_W_mps, m.v_W_mps) << defs[i].name << " step " << k;
      ASSERT_EQ(got.R_WB, m.R_WB) << defs[i].name << " step " << k;
      ASSERT_EQ(got.omega_B_radps, m.omega_B_radps) << defs[i].name << " step " << k;
      ASSERT_EQ(got.pose_valid, m.pose_valid) << defs[i].name << " step " << k;
    }
  }
  EXPECT_EQ(ticks, 750 + 375 + 150);
  EXPECT_GT(poses_between_ticks, 100) << "poses must also arrive between ticks";
  // the estimates are estimates: close to the truth, not equal to it
  const VehicleSnapshot& s0 = w.vehicle(ids[0]);
  EXPECT_LT((s0.measurement.p_W_m - s0.p_W_m).norm(), 0.01);
  EXPECT_NE(s0.measurement.p_W_m, s0.p_W_m);
}

}  // namespace
}  // namespace phui
