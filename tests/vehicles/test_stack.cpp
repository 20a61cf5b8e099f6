// Stack::step (observer → split → admittance → tracker → mixer) on the RK4 rigid body
// with motor lag, at 500 Hz: the paper's experiments in miniature.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "tests/vehicles/alloc_counter.hpp"
#include "tests/vehicles/rigid_body_sim.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/trajectory_generator.hpp"

namespace phui {
namespace {

using test::PointForce;
using test::RigidBodySim;

constexpr double kDt = 0.002;

struct Flight {
  VehicleParams p;
  RigidBodySim sim;
  Stack stack;

  explicit Flight(const VehicleParams& params = default_vehicle_params(), Vec3 p0 = Vec3(0, 0, 1))
      : p(params), sim(params, /*motor_lag=*/true), stack(params) {
    sim.set_hover_rotors();
    sim.p_W = p0;
    stack.reset(sim.measurement());
    stack.set_armed(true);
  }
  // one control tick: measure, step the stack, apply the command, step the physics
  const Command& tick(Measurement m) {
    const Command& c = stack.step(m, kDt);
    sim.rotor_cmd = c.motors_enabled ? c.rotor_speed_radps : std::array<double, kNumRotors>{};
    sim.step(kDt);
    return c;
  }
  const Command& tick() { return tick(sim.measurement()); }
};

// Hover holds: no drift, no spurious external wrench, rotors at the hover speed.
TEST(Stack, HoverHolds) {
  Flight f;
  double max_err = 0.0, max_residual = 0.0;
  for (int k = 0; k < 5000; ++k) {
    f.tick();
    max_err = std::max(max_err, (f.sim.p_W - Vec3(0, 0, 1)).norm());
    max_residual = std::max(max_residual, f.stack.telemetry().residual.norm());
    ASSERT_EQ(f.stack.telemetry().flags & (kFlagBadMeasurement | kFlagDisarmed | kFlagPoseInvalid), 0u);
  }
  EXPECT_LT(max_err, 1e-4);
  EXPECT_LT(max_residual, 1e-3);
  const double w_hover = f.sim.hover_rotor_speed();
  for (double w : f.stack.command().rotor_speed_radps) EXPECT_NEAR(w, w_hover, 1e-3 * w_hover);
  EXPECT_TRUE(f.stack.command().motors_enabled);
}

// Paper §7/§9.1 in miniature: s3 (on +Y, pushing along N_3 = −Y) is pressed with 0.6 N
// along its normal for 4 s. The split explains the push as interaction at s3,
// |F̂_int| = 0.6·w/(1 + w) = 0.588 N (w = 50 keeps 1/51 as disturbance, PAPER-NOTES §3),
// the admittance (σ = 0) drives the reference along −Y at F/δ, and the vehicle follows;
// after the release the reference comes to rest at its new place (σ = 0: it stays),
// ∫F_a dt/δ away. With the residual rising as 1 − e^{−K_I t} and the button's bound
// f ≥ F_sa, F̂_int(t) = max(F_sa, 0.588·(1 − e^{−K_I t})) while pressed, so
// ∫F̂_int dt = F_sa·t_1 + 0.588·(T − t_1 − e^{−K_I t_1}/K_I) with 0.588(1 − e^{−K_I t_1}) = F_sa
// (after the release the residual's tail is disturbance: no button is pressed). The body leans against the push (tilt F/mg), so
// the button normal, and with it the push, has a small vertical part: z moves by at most
// (F/mg)·|Δy|.
TEST(Stack, PushAtS3MovesReferenceAlongMinusY) {
  Flight f;
  const int s3 = 2;  // 0-based index of s3
  const SensorParams& sp = f.p.ring.sensors[s3];
  ASSERT_NEAR((sp.normal_B - Vec3(0, -1, 0)).norm(), 0.0, 1e-12);
  const double push_N = 0.6, T_push = 4.0;
  const double w = f.p.splitter.w;
  const double F_int_expected = push_N * w / (1.0 + w);
  f.sim.point_forces.push_back(PointForce{sp.position_B_m, Vec3::Zero()});
  double min_v_a_y = 0.0, max_F_int_err = 0.0, max_F_dis = 0.0, max_F_a_err = 0.0, max_v_a_xz = 0.0;
  int n_split_ok = 0, n_window = 0;
  for (int k = 0; k < 7500; ++k) {  // 15 s
    const double t = k * kDt;
    const bool pressed = t >= 1.0 && t < 1.0 + T_push;
    // a finger pressing along the button's normal, which turns with the body
    f.sim.point_forces[0].F_W_N = pressed ? Vec3(f.sim.R_WB * sp.normal_B * push_N) : Vec3::Zero();
    Measurement m = f.sim.measurement();
    m.ring[s3].active = pressed;
    f.tick(m);
    const StackTelemetry& tel = f.stack.telemetry();
    if (t >= 2.0 && pressed) {  // the observer has caught up (5/K_I = 1 s)
      ++n_window;
      if (tel.split.status == SplitStatus::Ok && tel.split.n_active == 1 && tel.split.sensor[0] == s3) {
        ++n_split_ok;
        max_F_int_err = std::max(max_F_int_err, (tel.split.F_int_B[0] - sp.normal_B * F_int_expected).norm());
      }
      max_F_dis = std::max(max_F_dis, tel.split.F_dis_B.norm());
    }
    if (t >= 4.0 && pressed) {  // and the second-order low-pass (t_f = 0.35 s) too
      max_F_a_err = std::max(max_F_a_err, std::abs(tel.F_a_W.y() + F_int_expected));
      max_v_a_xz = std::max(max_v_a_xz, std::abs(tel.v_a_W.x()));
    }
    min_v_a_y = std::min(min_v_a_y, tel.v_a_W.y());
  }
  const StackTelemetry& tel = f.stack.telemetry();
  std::printf("[metric] s3 push: max |F_int - expected| %.3g N, max |F_dis| %.3g N, min v_a_y %.3f m/s, "
              "final p_a (%.3f, %.3f, %.3f)\n", max_F_int_err, max_F_dis, min_v_a_y, tel.p_a_W.x(),
              tel.p_a_W.y(), tel.p_a_W.z());
  EXPECT_EQ(n_split_ok, n_window);
  // e^{−5}·0.6 N of residual lag, and the leaning body (tilt F/mg) turns the normal a bit
  EXPECT_LT(max_F_int_err, 0.01);
  EXPECT_LT(max_F_dis, 0.02);
  EXPECT_LT(max_F_a_err, 0.01);
  EXPECT_LT(max_v_a_xz, 0.01);
  // the admittance velocity approaches F/δ (μ/δ = 1 s, t_f = 0.35 s) and never exceeds it
  EXPECT_LT(min_v_a_y, -0.9 * F_int_expected);
  EXPECT_GT(min_v_a_y, -F_int_expected - 0.005);
  // released: the reference and the vehicle rest ∫F̂_int dt/δ along −Y
  const double K = f.p.observer.K_I[1], F_sa = sp.activation_N;
  const double t1 = -std::log(1.0 - F_sa / F_int_expected) / K;
  const double impulse = F_sa * t1 + F_int_expected * (T_push - t1 - std::exp(-K * t1) / K);
  const double dy = tel.p_a_W.y();
  EXPECT_NEAR(dy, -impulse / f.p.admittance.delta_Nspm.y(), 0.01);
  EXPECT_NEAR(tel.p_a_W.x(), 0.0, 0.01);
  EXPECT_LT(std::abs(tel.p_a_W.z() - 1.0), push_N / (f.p.mass_kg * f.p.gravity_mps2) * std::abs(dy) + 0.01);
  EXPECT_LT(tel.v_a_W.norm(), 0.01);
  EXPECT_NEAR((f.sim.p_W - tel.p_a_W).norm(), 0.0, 0.01);
  EXPECT_EQ(tel.split.status, SplitStatus::NoneActive);
  EXPECT_FALSE(tel.flags & kFlagReferenceLimited);
}

// Non-finite input: the last command is held exactly, the flag is raised, nothing NaN;
// good samples afterwards resume without a transient (the observer re-anchors).
TEST(Stack, NonFiniteMeasurementHoldsLastCommand) {
  Flight f;
  for (int k = 0; k < 500; ++k) f.tick();
  const Command held = f.stack.command();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  for (int variant = 0; variant < 6; ++variant) {
    Measurement m = f.sim.measurement();
    double dt = kDt;
    switch (variant) {
      case 0: m.p_W_m.x() = nan; break;
      case 1: m.v_W_mps.z() = inf; break;
      case 2: m.R_WB(1, 2) = nan; break;
      case 3: m.omega_B_radps.y() = -inf; break;
      case 4: m.t_s = nan; break;
      case 5: dt = nan; break;
    }
    const Command& c = f.stack.step(m, dt);
    EXPECT_TRUE(f.stack.telemetry().flags & kFlagBadMeasurement) << "variant " << variant;
    EXPECT_EQ(std::memcmp(c.rotor_speed_radps.data(), held.rotor_speed_radps.data(),
                          sizeof(double) * kNumRotors), 0) << "variant " << variant;
    EXPECT_TRUE(c.R_WB_desired.allFinite());
    f.sim.step(kDt);  // the held command keeps flying
  }
  Measurement not_rotation = f.sim.measurement();
  not_rotation.R_WB *= 2.0;
  f.stack.step(not_rotation, kDt);
  EXPECT_TRUE(f.stack.telemetry().flags & kFlagBadMeasurement);
  double max_residual = 0.0;
  for (int k = 0; k < 500; ++k) {
    f.tick();
    EXPECT_FALSE(f.stack.telemetry().flags & kFlagBadMeasurement);
    max_residual = std::max(max_residual, f.stack.telemetry().residual.norm());
  }
  EXPECT_LT(max_residual, 0.01);
  EXPECT_LT((f.sim.p_W - Vec3(0, 0, 1)).norm(), 0.005);
}

// Pose dropout: observer frozen, reference held, attitude still controlled.
TEST(Stack, PoseDropoutFreezesObserverAndHoldsReference) {
  Flight f;
  for (int k = 0; k < 500; ++k) f.tick();
  const Vec6 r_before = f.stack.telemetry().residual;
  const Vec3 p_a_before = f.stack.telemetry().p_a_W;
  for (int k = 0; k < 100; ++k) {  // 0.2 s without pose
    Measurement m = f.sim.measurement();
    m.pose_valid = false;
    m.p_W_m.setConstant(std::numeric_limits<double>::quiet_NaN());
    const Command& c = f.tick(m);
    const StackTelemetry& tel = f.stack.telemetry();
    EXPECT_TRUE(tel.flags & kFlagPoseInvalid);
    EXPECT_FALSE(tel.flags & kFlagBadMeasurement);
    EXPECT_EQ(tel.residual, r_before);
    EXPECT_EQ(tel.p_a_W, p_a_before);
    EXPECT_TRUE(c.motors_enabled);
    for (double w : c.rotor_speed_radps) EXPECT_TRUE(std::isfinite(w));
  }
  double max_residual = 0.0;
  for (int k = 0; k < 1000; ++k) {
    f.tick();
    max_residual = std::max(max_residual, f.stack.telemetry().residual.norm());
  }
  EXPECT_LT(max_residual, 0.01);
  EXPECT_LT((f.sim.p_W - Vec3(0, 0, 1)).norm(), 0.005);
}

// Disarmed: zero rotor speeds, motors off, the reference follows the measured position,
// and arming starts from there without a jump.
TEST(Stack, DisarmedCommandsZeroRotorsAndArmsWithoutJump) {
  VehicleParams p = default_vehicle_params();
  RigidBodySim sim(p, true);
  sim.p_W = Vec3(0.3, -0.2, 0.05);  // standing on the ground (the sim is not stepped)
  Stack stack(p);
  stack.reset(sim.measurement());
  EXPECT_FALSE(stack.armed());
  for (int k = 0; k < 100; ++k) {
    Measurement m = sim.measurement();
    m.t_s = k * kDt;
    m.p_W_m += Vec3(0.001 * k, 0, 0);  // being carried around
    const Command& c = stack.step(m, kDt);
    EXPECT_FALSE(c.motors_enabled);
    for (double w : c.rotor_speed_radps) EXPECT_EQ(w, 0.0);
    EXPECT_TRUE(stack.telemetry().flags & kFlagDisarmed);
    EXPECT_EQ(stack.telemetry().p_a_W, m.p_W_m);
  }
  // take off from where it stands
  sim.p_W += Vec3(0.099, 0, 0);
  sim.t = 100 * kDt;
  TrajectorySpec takeoff;
  takeoff.kind = TrajectoryKind::Takeoff;
  takeoff.position_W_m = Vec3(0, 0, 1.0);
  takeoff.duration_s = 3.0;
  stack.set_trajectory(takeoff, sim.t);
  stack.set_armed(true);
  sim.set_hover_rotors();
  const Command& c = stack.step(sim.measurement(), kDt);
  EXPECT_TRUE(c.motors_enabled);
  EXPECT_NEAR((stack.telemetry().p_a_W - sim.p_W).norm(), 0.0, 1e-9) << "no jump at arming";
  EXPECT_NEAR((stack.telemetry().p_d_W - sim.p_W).norm(), 0.0, 1e-9) << "trajectory starts where it stands";
  for (double w : c.rotor_speed_radps) EXPECT_GE(w, p.omega_min_radps);
  // and it flies the take-off
  sim.rotor_cmd = c.rotor_speed_radps;
  for (int k = 0; k < 2500; ++k) {
    sim.step(kDt);
    sim.rotor_cmd = stack.step(sim.measurement(), kDt).rotor_speed_radps;
  }
  EXPECT_NEAR((sim.p_W - Vec3(0.399, -0.2, 1.0)).norm(), 0.0, 0.01);
  EXPECT_TRUE(stack.telemetry().trajectory_done);
}

// Land: descends at the set speed to z = 0 and reports done.
TEST(Stack, LandReachesGroundAndReportsDone) {
  Flight f(default_vehicle_params(), Vec3(0.5, 0.5, 1.2));
  TrajectorySpec land;
  land.kind = TrajectoryKind::Land;
  land.speed_mps = 0.3;
  f.stack.set_trajectory(land, f.sim.t);
  double max_descent = 0.0;
  bool done = false;
  for (int k = 0; k < 5000 && !done; ++k) {
    f.tick();
    max_descent = std::max(max_descent, -f.sim.v_W.z());
    done = f.stack.telemetry().trajectory_done;
  }
  EXPECT_TRUE(done);
  EXPECT_LT(max_descent, 0.3 * 1.1);
  EXPECT_NEAR(f.sim.p_W.z(), 0.0, 0.02);
}

// Where the observer's subtracted wrench comes from matters with motor lag: during a
// manoeuvre the commanded wrench runs ahead of what the rotors produce, which the
// observer mistakes for an external wrench; the measured applied wrench does not.
TEST(Stack, MeasuredAppliedWrenchRemovesMotorLagError) {
  auto peak_spurious = [](bool measured) {
    VehicleParams p = default_vehicle_params();
    p.observer.use_measured_wrench = measured;
    Flight f(p);
    TrajectorySpec s;
    s.kind = TrajectoryKind::Waypoints;
    s.speed_mps = 1.0;
    s.waypoints_W_m = {Vec3(1.5, -1.0, 1.5), Vec3(0, 0, 1)};
    f.stack.set_trajectory(s, f.sim.t);
    double peak = 0.0;
    for (int k = 0; k < 5000; ++k) {
      f.tick();
      peak = std::max(peak, f.stack.telemetry().residual.head<3>().norm());
    }
    return peak;
  };
  const double commanded = peak_spurious(false), measured = peak_spurious(true);
  std::printf("[metric] spurious |F_ext| during a manoeuvre: commanded wrench %.3g N, measured %.3g N\n",
              commanded, measured);
  EXPECT_LT(measured, 0.3 * commanded);
  EXPECT_LT(measured, 0.02);
}

// Same inputs, same outputs, bit for bit (split_solve_time_us excluded: wall clock).
TEST(Stack, DeterministicAcrossRuns) {
  auto run = [] {
    Flight f;
    TrajectorySpec c;
    c.kind = TrajectoryKind::Circle;
    c.position_W_m = Vec3(0, 0, 1);
    f.stack.set_trajectory(c, 0.0);
    f.sim.F_ext_H = Vec3(0.5, -0.3, 0.1);
    for (int k = 0; k < 2000; ++k) {
      Measurement m = f.sim.measurement();
      m.ring[4].active = (k / 300) % 2 == 1;
      f.tick(m);
    }
    return std::make_pair(f.stack.command(), f.stack.telemetry());
  };
  const auto a = run(), b = run();
  EXPECT_EQ(std::memcmp(a.first.rotor_speed_radps.data(), b.first.rotor_speed_radps.data(),
                        sizeof(double) * kNumRotors), 0);
  EXPECT_EQ(a.second.residual, b.second.residual);
  EXPECT_EQ(a.second.p_a_W, b.second.p_a_W);
  EXPECT_EQ(a.second.f_d_W, b.second.f_d_W);
  EXPECT_EQ(a.second.split.F_dis_B, b.second.split.F_dis_B);
}

// step(m, dt, out): the tick's telemetry goes to the caller's storage, the same values as a
// stack writing its own, and the stack's own storage is left alone; ticks may alternate
// between storages (the World's snapshot and scratch) without changing the command.
TEST(Stack, TelemetryWrittenElsewhereHoldsTheSameTelemetry) {
  Flight own, ext;
  StackTelemetry snapshot, scratch;
  own.sim.F_ext_H = ext.sim.F_ext_H = Vec3(0.4, -0.2, 0.0);
  const StackTelemetry before = ext.stack.telemetry();
  for (int k = 0; k < 600; ++k) {
    Measurement m = own.sim.measurement();
    m.ring[2].active = k >= 200;
    own.tick(m);
    // the same measurement: both stacks see identical input; ext alternates its storages
    const Command& c = ext.stack.step(m, kDt, k % 5 == 4 ? snapshot : scratch);
    ext.sim.rotor_cmd = c.motors_enabled ? c.rotor_speed_radps : std::array<double, kNumRotors>{};
    ext.sim.step(kDt);
    ASSERT_EQ(c.rotor_speed_radps, own.stack.command().rotor_speed_radps) << "tick " << k;
  }
  const StackTelemetry& a = own.stack.telemetry();  // tick 599 wrote `snapshot`
  EXPECT_EQ(snapshot.t_s, a.t_s);
  EXPECT_EQ(snapshot.flags, a.flags);
  EXPECT_EQ(snapshot.residual, a.residual);
  EXPECT_EQ(snapshot.split.n_active, 1);
  EXPECT_EQ(snapshot.split.F_int_B[0], a.split.F_int_B[0]);
  EXPECT_EQ(snapshot.p_a_W, a.p_a_W);
  EXPECT_EQ(snapshot.rotor_speed_radps, a.rotor_speed_radps);
  EXPECT_LT(scratch.t_s, snapshot.t_s);  // tick 598
  EXPECT_EQ(ext.stack.telemetry().t_s, before.t_s);  // its own storage untouched
  EXPECT_EQ(ext.stack.telemetry().residual, before.residual);
}

// Two stacks on one shared VehicleModel fly as a stack with params of its own; retuning one
// (set_params) gives it a new model and leaves the other's params as they were.
TEST(Stack, SharedModelFliesAsOwnParamsAndRetuningDoesNotLeak) {
  const VehicleParams p = default_vehicle_params();
  auto model = std::make_shared<const VehicleModel>(p);
  Flight own, shared_a, shared_b;
  shared_a.stack = Stack(model);
  shared_b.stack = Stack(model);
  for (Flight* f : {&shared_a, &shared_b}) {
    f->stack.reset(f->sim.measurement());
    f->stack.set_armed(true);
  }
  EXPECT_EQ(shared_a.stack.model(), shared_b.stack.model());
  for (int k = 0; k < 300; ++k) {
    own.tick();
    shared_a.tick();
    shared_b.tick();
  }
  EXPECT_EQ(shared_a.stack.command().rotor_speed_radps, own.stack.command().rotor_speed_radps);
  EXPECT_EQ(shared_a.stack.telemetry().residual, own.stack.telemetry().residual);
  VehicleParams tuned = p;
  tuned.tracker.K_p = Vec3::Constant(10.0);
  shared_a.stack.set_params(tuned);
  EXPECT_NE(shared_a.stack.model(), shared_b.stack.model());
  EXPECT_EQ(shared_b.stack.params().tracker.K_p, p.tracker.K_p);
  EXPECT_EQ(shared_a.stack.params().tracker.K_p, tuned.tracker.K_p);
  EXPECT_THROW(Stack(std::shared_ptr<const VehicleModel>{}), std::invalid_argument);
}

// Jolt-style: the step allocates nothing, in steady flight with a push being split.
TEST(Stack, ZeroHeapAllocationsPerStep) {
  Flight f;
  TrajectorySpec c;
  c.kind = TrajectoryKind::Circle;
  c.position_W_m = Vec3(0, 0, 1);
  f.stack.set_trajectory(c, 0.0);
  for (int k = 0; k < 200; ++k) f.tick();
  std::uint64_t allocations = 0;
  for (int k = 0; k < 1000; ++k) {
    Measurement m = f.sim.measurement();
    m.ring[2].active = k % 200 < 100;
    m.ring[3].active = k % 300 < 50;
    f.sim.F_ext_H = m.ring[2].active ? Vec3(0, -1.0, 0) : Vec3::Zero();
    const test::AllocationScope scope;
    const Command& cmd = f.stack.step(m, kDt);
    allocations += scope.count();
    f.sim.rotor_cmd = cmd.rotor_speed_radps;
    f.sim.step(kDt);
  }
  EXPECT_EQ(allocations, 0u);
}

}  // namespace
}  // namespace phui
