// The stress world generator and the bare-Bullet reference.
//  - Layout: hover / circle / crossing pairs on the grid as documented, crossing partners in
//    the same row, every trajectory inside the vehicle's two cells; avatars' scripts target
//    only the cells around their home and are a function of the seed alone.
//  - Bad configs are rejected with the option named.
//  - A template scenario supplies the vehicle and the world, its own vehicles are dropped.
//  - BareBulletWorld: the same bodies at hover rotor speed neither climb nor sink (thrust
//    4 k_f ω_h² = m g), i.e. the reference applies the rotor forces and steps the bodies.
//  - StressRunner: summary counts are consistent (ticks = vehicles · duration · rate).
//  - Its snapshots at the telemetry rows' steps only (stress_snapshot_every) change no
//    result: the same hashes, failures and counts as with snapshots every step; the period
//    chosen is the rows' when their steps are ticks, else every tick, else every step.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "engine/bare_bullet_world.hpp"
#include "engine/stress_world.hpp"

namespace phui {
namespace {

StressConfig config(int n, int m) {
  StressConfig c;
  c.vehicles = n;
  c.avatars = m;
  c.duration_s = 10.0;
  c.profile_every = 0;
  return c;
}

TEST(StressScenario, GridRolesAndCrossingPairs) {
  const StressConfig c = config(10, 0);  // 4 columns, rows of 4, 4, 2
  const Scenario sc = make_stress_scenario(c).value();
  ASSERT_EQ(sc.vehicles.size(), 10u);
  EXPECT_EQ(sc.world.threads, 1);
  for (int i = 0; i < 10; ++i) {
    const VehicleDef& d = sc.vehicles[static_cast<size_t>(i)].def;
    const Vec3 cell(c.spacing_m * (i % 4), c.spacing_m * (i / 4), c.altitude_m);
    EXPECT_EQ(d.nominal.control_rate_Hz, 500.0);
    EXPECT_EQ(d.nominal.admittance.sigma_Npm, Vec3::Constant(c.sigma_Npm));
    switch (i % 4) {
      case 0:
        EXPECT_EQ(d.trajectory.kind, TrajectoryKind::Hover) << i;
        EXPECT_LT((d.p_W_m - cell).norm(), 1e-12);
        break;
      case 1:
        EXPECT_EQ(d.trajectory.kind, TrajectoryKind::Circle) << i;
        // starts on its circle, which stays inside the cell
        EXPECT_NEAR((d.p_W_m - d.trajectory.position_W_m).norm(), 0.5 * d.trajectory.diameter_m, 1e-12);
        EXPECT_LT(0.5 * d.trajectory.diameter_m + (d.trajectory.position_W_m - cell).norm(), 0.5 * c.spacing_m);
        break;
      default: {
        ASSERT_EQ(d.trajectory.kind, TrajectoryKind::Waypoints) << i;
        const int partner = i % 4 == 2 ? i + 1 : i - 1;
        const Vec3 pcell(c.spacing_m * (partner % 4), c.spacing_m * (partner / 4), c.altitude_m);
        EXPECT_EQ(partner / 4, i / 4) << "partners share a row";
        // shuttles between the two cells on a line 0.2 m beside the centres (the partner's
        // line is 0.2 m to the other side: 0.4 m apart, the rings overlap when they meet)
        const Vec3& first = d.trajectory.waypoints_W_m.front();
        EXPECT_NEAR((first - pcell).x(), 0.0, 1e-12);
        EXPECT_NEAR(std::abs((first - pcell).y()), 0.2, 1e-12);
        ASSERT_GE(d.trajectory.waypoints_W_m.size(), 2u);
        EXPECT_LT((d.trajectory.waypoints_W_m[1] - d.p_W_m).norm(), 1e-12);
      }
    }
  }
  // vehicles 8, 9: a crossing pair in the last row (both exist and share the row)
  EXPECT_EQ(sc.vehicles[8].def.trajectory.kind, TrajectoryKind::Hover);  // role 0
  EXPECT_EQ(sc.vehicles[9].def.trajectory.kind, TrajectoryKind::Circle);  // role 1
}

// Every reference a vehicle may fly lies inside its geofence: a fence smaller than the grid
// clamps the reference of every vehicle outside it to the fence, and they all fly there.
TEST(StressScenario, GeofenceHoldsTheWholeGrid) {
  const Scenario sc = make_stress_scenario(config(1000, 0)).value();  // 32 x 32 cells of 2 m
  auto inside = [](const Box3& b, const Vec3& p) {
    return (p.array() >= b.min_W_m.array()).all() && (p.array() <= b.max_W_m.array()).all();
  };
  for (const ScenarioVehicle& v : sc.vehicles) {
    const Box3& fence = v.def.nominal.admittance.geofence;
    const double r = v.def.trajectory.kind == TrajectoryKind::Circle ? 0.5 * v.def.trajectory.diameter_m : 0.0;
    EXPECT_TRUE(inside(fence, v.def.p_W_m)) << v.def.name;
    EXPECT_TRUE(inside(fence, v.def.trajectory.position_W_m + Vec3(r, r, 0)) &&
                inside(fence, v.def.trajectory.position_W_m - Vec3(r, r, 0)))
        << v.def.name;
    for (const Vec3& w : v.def.trajectory.waypoints_W_m) EXPECT_TRUE(inside(fence, w)) << v.def.name;
  }
}

TEST(StressScenario, LoneCrossingVehicleHovers) {
  // 3 vehicles, 2 columns: vehicle 2 (role "cross A") has no partner in its row
  const Scenario sc = make_stress_scenario(config(3, 0)).value();
  EXPECT_EQ(sc.vehicles[2].def.trajectory.kind, TrajectoryKind::Hover);
}

TEST(StressScenario, AvatarScriptsAreLocalAndSeeded) {
  StressConfig c = config(100, 5);
  const Scenario a = make_stress_scenario(c).value();
  const Scenario b = make_stress_scenario(c).value();
  c.seed = 2;
  const Scenario other = make_stress_scenario(c).value();
  ASSERT_EQ(a.avatars.size(), 5u);
  bool any_difference = false;
  for (size_t j = 0; j < a.avatars.size(); ++j) {
    const ScenarioAvatar& av = a.avatars[j];
    ASSERT_FALSE(av.script.empty());
    ASSERT_EQ(av.script.size(), b.avatars[j].script.size());
    double last = -1.0;
    for (size_t k = 0; k < av.script.size(); ++k) {
      const ScriptedAction& s = av.script[k];
      EXPECT_EQ(s.vehicle, b.avatars[j].script[k].vehicle);
      EXPECT_EQ(s.action.start_s, b.avatars[j].script[k].action.start_s);
      EXPECT_GT(s.action.start_s, last) << "in time order";
      last = s.action.start_s;
      EXPECT_LT(s.action.start_s, c.duration_s);
      if (k % 2 == 1) {  // every action is followed by a retreat home
        EXPECT_EQ(s.action.kind, AvatarActionKind::Retreat);
        continue;
      }
      EXPECT_NE(s.action.kind, AvatarActionKind::Retreat);
      // the target is the home cell, a row neighbour, or one of the three below
      const ScenarioVehicle* v = a.find_vehicle(s.vehicle);
      ASSERT_NE(v, nullptr);
      const Vec3 d = v->def.p_W_m - av.def.home_W_m;  // home: half a cell south of its cell
      EXPECT_LE(std::abs(d.x()), c.spacing_m + 1e-9);
      EXPECT_NEAR(std::abs(d.y()), 0.5 * c.spacing_m, 0.2 + 1e-9);  // crossing lanes ±0.2 m
    }
    if (j < other.avatars.size() && (other.avatars[j].script.size() != av.script.size() ||
                                     other.avatars[j].script[0].action.start_s != av.script[0].action.start_s))
      any_difference = true;
  }
  EXPECT_TRUE(any_difference) << "another seed gives other scripts";
}

TEST(StressScenario, RejectsBadConfigNamingTheOption) {
  StressConfig c = config(0, 0);
  EXPECT_EQ(make_stress_scenario(c).error(), "vehicles: must be in [1, 100000] (got 0)");
  c = config(10, -1);
  EXPECT_EQ(make_stress_scenario(c).error(), "avatars: must be in [0, 10000] (got -1)");
  c = config(10, 0);
  c.duration_s = std::nan("");
  EXPECT_EQ(make_stress_scenario(c).error(), "duration: must be in (0, 1e6] s (got nan)");
  c = config(10, 0);
  c.threads = 0;
  EXPECT_EQ(make_stress_scenario(c).error(), "threads: must be in [1, 64] (got 0)");
  c = config(10, 0);
  c.control_rate_Hz = 300.0;  // not 1000 / integer: the World rejects it, naming the vehicle
  const Scenario sc = make_stress_scenario(c).value();
  Result<std::unique_ptr<StressRunner>> r = StressRunner::create(sc, c);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.error().find("vehicles[0]"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("control_rate_Hz"), std::string::npos) << r.error();
  c = config(100000, 0);
  c.spacing_m = 100.0;  // 317 columns of 100 m do not fit a 500 m ground
  EXPECT_NE(make_stress_scenario(c).error().find("does not fit the ground"), std::string::npos);
}

TEST(StressScenario, TemplateScenarioSuppliesVehicleAndWorld) {
  Scenario base;
  base.source = "template.json";
  base.world.physics_dt_s = 0.002;
  base.world.seed = 99;
  ScenarioVehicle v;
  v.def.name = "proto";
  v.def.nominal.mass_kg = 2.0;
  v.def.sensors.mode = SensorMode::Truth;
  base.vehicles.push_back(v);
  base.vehicles.push_back(v);
  StressConfig c = config(5, 0);
  c.seed_given = false;
  c.control_rate_Hz = 250.0;
  const Scenario sc = make_stress_scenario(c, &base).value();
  EXPECT_EQ(sc.world.physics_dt_s, 0.002);  // not given: the template's
  EXPECT_EQ(sc.world.seed, 99u);
  ASSERT_EQ(sc.vehicles.size(), 5u);
  for (const ScenarioVehicle& x : sc.vehicles) {
    EXPECT_EQ(x.def.nominal.mass_kg, 2.0);
    EXPECT_EQ(x.def.sensors.mode, SensorMode::Truth);
    EXPECT_NE(x.def.name, "proto");
  }
}

TEST(BareBulletWorld, HoverThrustHoldsHeight) {
  // rotors at hover speed: Σ k_f ω_h² = m g, no drag, no controller: a = 0 exactly up to
  // rounding, so after 1 s the height is unchanged to well below a millimetre
  const Scenario sc = make_stress_scenario(config(9, 0)).value();
  std::vector<VehicleDef> defs;
  for (const ScenarioVehicle& v : sc.vehicles) defs.push_back(v.def);
  BareBulletWorld bare(sc.world, defs);
  EXPECT_EQ(bare.vehicle_count(), 9);
  const double z0 = bare.mean_height_m();
  for (int k = 0; k < 1000; ++k) bare.step();
  EXPECT_NEAR(bare.mean_height_m(), z0, 1e-6);
}

TEST(StressRunner, CountsAreConsistent) {
  StressConfig c = config(6, 1);
  c.duration_s = 0.5;
  c.threads = 2;
  const Scenario sc = make_stress_scenario(c).value();
  const StressSummary s = StressRunner::create(sc, c).value()->run();
  EXPECT_EQ(s.steps, 500);
  EXPECT_DOUBLE_EQ(s.sim_s, 0.5);
  EXPECT_EQ(s.control_ticks, 6 * 250);  // 500 Hz stacks over 0.5 s
  EXPECT_EQ(s.vehicles, 6);
  EXPECT_EQ(s.threads, 2);
  for (const VehicleFailure& f : s.failures) {  // saturation may happen; NaN must not
    EXPECT_EQ(f.health.non_finite, 0) << f.vehicle;
    EXPECT_EQ(f.health.bad_measurement, 0) << f.vehicle;
  }
  EXPECT_GT(s.rss_after_MiB, 0.0);
  const nlohmann::json j = s.to_json();
  EXPECT_EQ(j["counts"]["control_ticks"], 1500);
  EXPECT_TRUE(j["stages"].contains("stack_stages"));
}

TEST(StressRunner, SnapshotsAtTheRowsStepsChangeNoResult) {
  StressConfig c = config(12, 3);
  c.duration_s = 3.0;
  c.seed = 11;
  c.spacing_m = 1.5;  // the crossing pairs bump after ~2.2 s
  c.threads = 2;
  c.parallel_min_items = 0;
  const Scenario sc = make_stress_scenario(c).value();
  const StressSummary rows = StressRunner::create(sc, c).value()->run();
  c.snapshot_every_step = true;
  const StressSummary every = StressRunner::create(sc, c).value()->run();
  EXPECT_EQ(rows.snapshot_every_steps, 10);  // 100 Hz rows, 1 kHz physics, 500 Hz stacks
  EXPECT_EQ(every.snapshot_every_steps, 1);
  EXPECT_GT(rows.contacts_vehicle_vehicle, 0);
  EXPECT_GT(rows.button_presses, 0);
  EXPECT_EQ(rows.telemetry_hash, every.telemetry_hash);
  EXPECT_EQ(rows.world_hash, every.world_hash);
  EXPECT_EQ(rows.control_ticks, every.control_ticks);
  EXPECT_EQ(rows.events, every.events);
  ASSERT_EQ(rows.failures.size(), every.failures.size());
  for (size_t i = 0; i < rows.failures.size(); ++i) {
    EXPECT_EQ(rows.failures[i].vehicle, every.failures[i].vehicle);
    EXPECT_TRUE(rows.failures[i].health == every.failures[i].health) << rows.failures[i].vehicle;
  }
  EXPECT_EQ(rows.to_json()["config"]["snapshot_every_steps"], 10);
}

TEST(StressRunner, SnapshotPeriodCoversEveryRowStep) {
  EXPECT_EQ(stress_snapshot_every(0.001, 500.0, 100.0), 10);   // rows every 5th tick
  EXPECT_EQ(stress_snapshot_every(0.001, 500.0, 50.0), 20);
  EXPECT_EQ(stress_snapshot_every(0.001, 250.0, 100.0), 4);    // rows at ticks between multiples of 10
  EXPECT_EQ(stress_snapshot_every(0.001, 500.0, 30.0), 2);     // 33.3 steps: rows at any tick
  EXPECT_EQ(stress_snapshot_every(0.001, 500.0, 1000.0), 2);   // a row at every tick
  EXPECT_EQ(stress_snapshot_every(0.002, 500.0, 100.0), 5);    // a tick every step
  EXPECT_EQ(stress_snapshot_every(0.001, 300.0, 100.0), 1);    // not a whole number of steps
  EXPECT_EQ(stress_snapshot_every(0.001, 0.0, 100.0), 1);
}

}  // namespace
}  // namespace phui
