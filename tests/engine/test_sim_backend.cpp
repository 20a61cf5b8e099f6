// SimBackend: a World vehicle behind the Backend interface. An external Stack flying a
// Manual vehicle through SimBackend must be the World's own Stack control exactly.
#include <gtest/gtest.h>

#include "engine/sim_backend.hpp"
#include "engine/world.hpp"
#include "vehicles/stack.hpp"

using namespace phui;

namespace {

struct Flight {
  std::vector<Vec3> p;
  Vec3 F_int_max = Vec3::Zero();
};

AvatarAction push_at(VehicleId v, double t) {
  AvatarAction a;
  a.kind = AvatarActionKind::PushSensor;
  a.sensor = 2;
  a.force_N = 2.0;
  a.duration_s = 1.0;
  a.start_s = t;
  a.vehicle = v;
  a.follow = true;
  return a;
}

AvatarDef hand() {
  AvatarDef a;
  a.home_W_m = Vec3(0.5, 0.5, 1.0);
  return a;
}

}  // namespace

TEST(SimBackend, ExternalStackThroughTheBackendFliesExactlyAsTheWorldsStack) {
  VehicleDef vd;
  vd.sensors.mode = SensorMode::Simulated;  // noise, latency: the estimator in the loop too
  // reference: the World runs the Stack
  World ref;
  const VehicleId rv = ref.add_vehicle(vd).value();
  const AvatarId ra = ref.add_avatar(hand()).value();
  ASSERT_EQ(ref.act(ra, push_at(rv, 0.5)), "");
  // under test: the same vehicle in Manual, its Stack driven through SimBackend
  World w;
  VehicleDef md = vd;
  md.control = VehicleControl::Manual;
  const VehicleId mv = w.add_vehicle(md).value();
  const AvatarId ma = w.add_avatar(hand()).value();
  ASSERT_EQ(w.act(ma, push_at(mv, 0.5)), "");
  SimBackend backend(w, mv);
  Stack stack(vd.nominal);
  stack.set_armed(true);
  stack.reset(backend.measurement(w.time_s()));
  stack.set_trajectory(vd.trajectory, w.time_s());
  const double dt = 1.0 / vd.nominal.control_rate_Hz;

  double max_dev = 0.0, max_push_disp = 0.0;
  const Vec3 p0 = ref.vehicle(rv).p_W_m;
  for (int k = 0; k < 3000; ++k) {  // 3 s
    ref.step();
    w.step();
    if (w.vehicle(mv).control_tick) {
      backend.poll(backend.time_s());
      const Command& c = stack.step(backend.measurement(backend.time_s()), dt);
      backend.apply(c, backend.time_s());
      ASSERT_EQ(backend.last_error(), "");
    }
    max_dev = std::max(max_dev, (w.vehicle(mv).p_W_m - ref.vehicle(rv).p_W_m).norm());
    max_push_disp = std::max(max_push_disp, (ref.vehicle(rv).p_W_m - p0).norm());
  }
  EXPECT_GT(max_push_disp, 0.1);  // the push really moved it
  EXPECT_EQ(max_dev, 0.0);        // bit-identical: same measurement, same command latency
  EXPECT_EQ(backend.kind(), BackendKind::Sim);
  EXPECT_TRUE(backend.status(backend.time_s()).connected);
}

TEST(SimBackend, RefusesStackControlledOrUnknownVehicles) {
  World w;
  const VehicleId v = w.add_vehicle(VehicleDef{}).value();
  EXPECT_THROW(SimBackend(w, v), std::invalid_argument);
  EXPECT_THROW(SimBackend(w, VehicleId{7, 0}), std::invalid_argument);
}
