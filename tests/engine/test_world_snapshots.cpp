// Snapshot steps (WorldDef::snapshot_every_steps): a World that writes its vehicles'
// snapshots every 10th step only computes the same world as one that writes them every step.
//  - A crowded stress world (crossing pairs that bump, avatars pushing, impacting and pulling
//    with grips; one vehicle's stack at 250 Hz, so that most snapshot steps fall between its
//    ticks) stepped side by side with snapshots every step (1 thread) and every 10th step
//    (2 threads, so that the ticks nobody shows go to two workers' scratch): at every
//    snapshot step every field of every vehicle's snapshot is bit-identical, contacts and
//    grips included; between them the snapshots are left as they were; the events, the
//    stacks' health counts and the world hash are the same. The run must list contacts and
//    grips, and show ticks that fell between snapshot steps, or it would compare nothing.
//  - The vehicle observer runs at snapshot steps only.
//  - A period outside [1, 1e6] is rejected with a message naming the key.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "engine/scenario_world.hpp"
#include "engine/stress_world.hpp"
#include "engine/world.hpp"

namespace phui {
namespace {

Scenario crowded_scenario() {
  StressConfig c;
  c.vehicles = 12;  // 4 columns: crossing pairs, circling and hovering vehicles
  c.avatars = 3;
  c.duration_s = 3.0;
  c.seed = 11;
  c.spacing_m = 1.5;  // the crossing pairs' rings meet after ~2.2 s
  Result<Scenario> sc = make_stress_scenario(c);
  EXPECT_TRUE(sc.ok()) << sc.error();
  Scenario s = sc.value();
  s.vehicles[1].def.nominal.control_rate_Hz = 250.0;  // ticks every 4 steps: 10 is not a multiple
  // a grip for certain: the first avatar (it stands on the -y side of uav2's cell) pulls
  // uav2's ring towards itself, then goes home
  std::vector<ScriptedAction>& script = s.avatars[0].script;
  script.assign(2, ScriptedAction{});
  script[0].vehicle = s.vehicles[2].def.name;
  script[0].action.kind = AvatarActionKind::Pull;
  script[0].action.start_s = 0.3;
  script[0].action.angle_rad = -0.5 * kPi;
  script[0].action.force_N = 3.0;
  script[0].action.duration_s = 1.0;
  script[0].action.follow = true;
  script[1].action.kind = AvatarActionKind::Retreat;
  script[1].action.start_s = 2.6;
  return s;
}

std::unique_ptr<World> build(const Scenario& sc, int snapshot_every, int threads) {
  WorldDef wd = sc.world;
  wd.snapshot_every_steps = snapshot_every;
  wd.threads = threads;
  wd.parallel_min_items = 0;  // 12 vehicles: on the pool, not inline
  auto w = std::make_unique<World>(wd);
  for (size_t i = 0; i < sc.vehicles.size(); ++i) {
    Result<VehicleId> id = add_scenario_vehicle(*w, sc.vehicles[i], i);
    EXPECT_TRUE(id.ok()) << id.error();
  }
  EXPECT_EQ(add_scenario_avatars(*w, sc.avatars), "");
  return w;
}

// every field of two snapshots (split_solve_time_us is wall clock and not compared)
void expect_same(const VehicleSnapshot& a, const VehicleSnapshot& b, const std::string& where) {
#define SAME(field) ASSERT_EQ(a.field, b.field) << where << ": " #field
  SAME(t_s); SAME(armed); SAME(control_tick);
  SAME(p_W_m); SAME(v_W_mps); SAME(R_WB); SAME(omega_B_radps); SAME(a_W_mps2); SAME(omega_dot_B_radps2);
  SAME(measurement.t_s); SAME(measurement.p_W_m); SAME(measurement.v_W_mps); SAME(measurement.R_WB);
  SAME(measurement.omega_B_radps); SAME(measurement.pose_valid); SAME(measurement.n_sensors);
  SAME(measurement.applied.valid); SAME(measurement.applied.thrust_N); SAME(measurement.applied.torque_B_Nm);
  for (int i = 0; i < kMaxSensors; ++i) {
    SAME(measurement.ring[i].active); SAME(measurement.ring[i].level);
    SAME(ring_reading[i].active); SAME(ring_reading[i].level);
  }
  const StackTelemetry& ta = a.telemetry;
  const StackTelemetry& tb = b.telemetry;
#define SAME_T(field) ASSERT_EQ(ta.field, tb.field) << where << ": telemetry." #field
  SAME_T(t_s); SAME_T(flags); SAME_T(residual); SAME_T(split.status); SAME_T(split.n_active);
  SAME_T(split.F_dis_B); SAME_T(split.tau_dis_B); SAME_T(split.F_int_H); SAME_T(split.tau_int_B);
  SAME_T(split.objective); SAME_T(split.iterations);
  for (int k = 0; k < ta.split.n_active; ++k) {
    SAME_T(split.sensor[k]); SAME_T(split.F_int_B[k]); SAME_T(split.tau_int_z_B[k]);
  }
  SAME_T(F_int_W); SAME_T(F_dis_W); SAME_T(F_a_W); SAME_T(p_d_W); SAME_T(v_d_W); SAME_T(a_d_W);
  SAME_T(p_a_W); SAME_T(v_a_W); SAME_T(a_a_W); SAME_T(yaw_d_rad); SAME_T(trajectory_done);
  SAME_T(e_p_W); SAME_T(e_v_W); SAME_T(e_R); SAME_T(e_omega); SAME_T(f_d_W); SAME_T(R_WB_desired);
  SAME_T(thrust_cmd_N); SAME_T(torque_cmd_B_Nm); SAME_T(rotor_speed_radps); SAME_T(thrust_mixed_N);
  SAME_T(torque_mixed_B_Nm);
#undef SAME_T
  SAME(command.rotor_speed_radps); SAME(command.thrust_N); SAME(command.torque_B_Nm);
  SAME(command.R_WB_desired); SAME(command.omega_B_desired_radps); SAME(command.motors_enabled);
  SAME(rotor_speed_radps); SAME(thrust_applied_N); SAME(torque_applied_B_Nm);
  SAME(n_sensors); SAME(ring_force_N); SAME(ring_unsupported_B_N);
  for (const auto& [x, y] : {std::pair{&a.ext_true, &b.ext_true}, std::pair{&a.int_true, &b.int_true},
                             std::pair{&a.dis_true, &b.dis_true}, std::pair{&a.phys_true, &b.phys_true}}) {
    ASSERT_EQ(x->as_vec6(), y->as_vec6()) << where << ": a truth wrench";
    ASSERT_EQ(x->F_W_N, y->F_W_N) << where << ": a truth wrench";
  }
  SAME(n_contacts); SAME(contacts_not_listed);
  for (int k = 0; k < a.n_contacts; ++k) {
    SAME(contacts[k].partner); SAME(contacts[k].on_ring); SAME(contacts[k].grip); SAME(contacts[k].child);
    SAME(contacts[k].point_W_m); SAME(contacts[k].point_B_m); SAME(contacts[k].force_W_N);
  }
  SAME(wind_W_mps);
#undef SAME
}

TEST(WorldSnapshots, SnapshotStepsMatchAWorldThatWritesEveryStep) {
  const Scenario sc = crowded_scenario();
  const std::unique_ptr<World> every = build(sc, 1, 1);
  const std::unique_ptr<World> tenth = build(sc, 10, 2);
  const std::vector<VehicleId> ids = every->vehicle_ids();
  ASSERT_EQ(ids, tenth->vehicle_ids());
  std::vector<WorldEvent> events_every, events_tenth;
  int snapshot_steps = 0, listed_contacts = 0, listed_grips = 0, shown_between_ticks = 0;
  const int64_t steps = std::llround(sc.duration_s / every->dt_s());
  for (int64_t k = 1; k <= steps; ++k) {
    every->step();
    tenth->step();
    every->drain_events(events_every);
    tenth->drain_events(events_tenth);
    ASSERT_EQ(tenth->step_count(), k);
    if (!tenth->snapshot_step(k)) {
      // left as it was at the last snapshot step
      const double t_last = static_cast<double>(k / 10 * 10) * tenth->dt_s();
      for (const VehicleId id : ids) ASSERT_EQ(tenth->vehicle(id).t_s, t_last) << "step " << k;
      continue;
    }
    ++snapshot_steps;
    for (const VehicleId id : ids) {
      const VehicleSnapshot& a = every->vehicle(id);
      const VehicleSnapshot& b = tenth->vehicle(id);
      expect_same(a, b, "step " + std::to_string(k) + ", " + a.name);
      if (HasFatalFailure()) return;
      listed_contacts += b.n_contacts;
      for (int c = 0; c < b.n_contacts; ++c) listed_grips += b.contacts[c].grip;
      if (!b.control_tick) ++shown_between_ticks;
    }
  }
  EXPECT_EQ(snapshot_steps, steps / 10);
  EXPECT_GT(listed_contacts, 0) << "no contact listed at a snapshot step";
  EXPECT_GT(listed_grips, 0) << "no grip listed at a snapshot step";
  EXPECT_GT(shown_between_ticks, 0) << "every snapshot step was a control tick";
  // every tick counted, whichever storage its telemetry went to
  int64_t ticks = 0, saturated = 0;
  for (const VehicleId id : ids) {
    EXPECT_TRUE(every->vehicle_health(id) == tenth->vehicle_health(id)) << every->vehicle(id).name;
    ticks += tenth->vehicle_health(id).control_ticks;
    saturated += tenth->vehicle_health(id).mixer_saturated;
  }
  EXPECT_GT(saturated, 0) << "no failure counted: the counts compared would all be 0";
  // 11 stacks at 500 Hz and one at 250 Hz for 3 s (ticks at steps 2, 4, … and 4, 8, …)
  EXPECT_EQ(ticks, 11 * (steps / 2) + steps / 4);
  ASSERT_EQ(events_every.size(), events_tenth.size());
  for (size_t i = 0; i < events_every.size(); ++i) {
    const WorldEvent& a = events_every[i];
    const WorldEvent& b = events_tenth[i];
    ASSERT_TRUE(a.kind == b.kind && a.step == b.step && a.vehicle == b.vehicle && a.avatar == b.avatar &&
                a.sensor == b.sensor && a.active == b.active && a.level == b.level && a.partner == b.partner)
        << "event " << i;
  }
  EXPECT_EQ(every->state_hash(), tenth->state_hash());  // the last step is a snapshot step
}

void count_call(void* ctx, VehicleId, const VehicleSnapshot& s) {
  auto& seen = *static_cast<std::vector<double>*>(ctx);
  seen.push_back(s.t_s);
}

TEST(WorldSnapshots, ObserverRunsAtSnapshotStepsOnly) {
  WorldDef wd;
  wd.snapshot_every_steps = 5;
  World w(wd);
  VehicleDef d;
  d.name = "a";
  ASSERT_TRUE(w.add_vehicle(d).ok());
  std::vector<double> seen;
  w.set_vehicle_observer(&count_call, &seen);
  w.step_for(0.052);  // 52 steps: snapshot steps 5, 10, …, 50
  ASSERT_EQ(seen.size(), 10u);
  for (size_t i = 0; i < seen.size(); ++i) EXPECT_DOUBLE_EQ(seen[i], 0.005 * static_cast<double>(i + 1));
  EXPECT_DOUBLE_EQ(w.vehicle(w.vehicle_ids()[0]).t_s, 0.050);
  EXPECT_EQ(w.vehicle_health(w.vehicle_ids()[0]).control_ticks, 26);  // 500 Hz: every tick counted
}

TEST(WorldSnapshots, RejectsAPeriodOutsideItsRange) {
  WorldDef d;
  d.snapshot_every_steps = 0;
  EXPECT_EQ(validate_world_def(d), "world.snapshot_every_steps: must be in [1, 1000000] (got 0)");
  EXPECT_THROW(World{d}, std::invalid_argument);
  d.snapshot_every_steps = 1000001;
  EXPECT_EQ(validate_world_def(d), "world.snapshot_every_steps: must be in [1, 1000000] (got 1000001)");
  d.snapshot_every_steps = 1000000;
  EXPECT_EQ(validate_world_def(d), "");
}

}  // namespace
}  // namespace phui
