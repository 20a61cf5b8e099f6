#pragma once
// Definition structs of the simulated world (Box2D style): default-initialised, every
// default documented, validated once when the object is created (World::add_*).
//   WorldDef    — the Bullet world (step, gravity, ground, seed, capacities, threads)
//   VehicleDef  — one ring-equipped quadrotor: nominal params (what its stack believes),
//                 plant params (the true rigid body), pose, trajectory, sensors, plant
//                 options (rotor drag, ground effect, collision geometry)
//   AvatarDef   — one scripted human: a hand on a spring-damper arm, a display body
//   AvatarAction— one scripted action of an avatar (push, impact, pull, release, retreat)
// Ids (VehicleId, AvatarId) are small values, never pointers; a removed object's id
// becomes stale (its generation no longer matches) and is rejected by the World.
#include <cstdint>
#include <limits>
#include <optional>
#include <string>

#include <vector>

#include "engine/disturbance.hpp"
#include "engine/imu.hpp"
#include "engine/motion_capture.hpp"
#include "engine/wind.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/state_estimator.hpp"
#include "vehicles/trajectory_spec.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// ---- ids -------------------------------------------------------------------------------

struct VehicleId {
  int32_t index = -1;       // slot in the world (reused after removal)
  uint32_t generation = 0;  // incremented each time the slot is reused
  bool valid() const { return index >= 0; }
  friend bool operator==(const VehicleId&, const VehicleId&) = default;
};

struct AvatarId {
  int32_t index = -1;
  uint32_t generation = 0;
  bool valid() const { return index >= 0; }
  friend bool operator==(const AvatarId&, const AvatarId&) = default;
};

// ---- world -----------------------------------------------------------------------------

// When the World runs a vehicle's pre-update ahead (WorldDef::pre_update_ahead).
enum class PreUpdateAhead : uint8_t {
  Never,
  WithThreads,  // when WorldDef::threads > 1 (the default)
  Always
};

inline constexpr int kMaxSnapshotEverySteps = 1000000;  // WorldDef::snapshot_every_steps

struct WorldDef {
  double physics_dt_s = 0.001;                        // fixed physics step (1 kHz)
  Vec3 gravity_W_mps2 = Vec3(0.0, 0.0, -kGravity_mps2);  // true gravity (W = North-West-Up)
  bool ground = true;                                 // a static ground at z = 0
  double ground_half_extent_m = 500.0;                // the ground is a box, not an infinite
                                                      // plane (an infinite AABB would pair
                                                      // with every vehicle in the broadphase)
  double ground_friction = 0.8;
  uint64_t seed = 1;                                  // root of every noise stream
  // wind (engine/wind.hpp): mean + Dryden turbulence + gusts; every vehicle draws its own
  // turbulence stream (seeded from the world seed and its name). Default: still air.
  WindParams wind;
  int solver_iterations = 10;                         // Bullet sequential-impulse iterations
  int reserve_vehicles = 16;                          // capacities reserved up front; more
  int reserve_avatars = 8;                            // objects are allowed (add_* allocates)
  // simultaneous collision pairs (vehicle–vehicle, vehicle–avatar) whose Bullet memory is
  // kept free for the step, topped up after each add_vehicle / add_avatar, so that pairs
  // forming in the step allocate nothing (engine/bullet_pair_reserve.hpp); -1: one per
  // vehicle and avatar in the world, and one more (a vehicle on the ground)
  int reserve_pairs = -1;
  int event_capacity = 1 << 16;                       // undrained events beyond this are
                                                      // dropped (and counted)
  // Threads for the per-vehicle work of a step (ring model, ground truth, sensors,
  // estimator, stack) — engine/thread_pool.hpp; the Bullet step and everything that reads
  // Bullet's contacts stay on the calling thread. Results are bit-identical for any count
  // (disjoint per-vehicle data; which thread runs a vehicle never matters). 1: no thread
  // is started.
  int threads = 1;
  // Passes over fewer vehicles or bodies than this run on the calling thread alone: below
  // it a second thread costs more in hand-offs (8 per step) than it saves. Measured, wall
  // time per vehicle-step of `phui stress --threads 2 --parallel-min 0` against
  // `--threads 1` (medians of 5–9): 1 vehicle 13.7 vs 1.7 µs, 10 vehicles 2.3 vs 1.3,
  // 30 1.4 vs 1.3, 64 1.20 vs 1.28, 100 1.14 vs 1.39. 0: every pass uses the threads
  // (tests of the parallel paths in small worlds). Results are the same either way.
  int parallel_min_items = 64;
  // Ahead: without avatars, each vehicle's pre-update of the next step (pre-step state,
  // motors, rotor forces, disturbances, drag) runs at the end of its post-update, while its
  // slot, plant and body are still in cache, instead of in a pass of its own at the start
  // of the next step: the same computation on the same state, so the same bits. A command
  // for a vehicle before that step, or an avatar added, undoes it and it runs the normal
  // way; vehicles in wind always run it the normal way. Measured (`phui stress`, wall per
  // vehicle-step, alternating runs, medians of 5–7): with 2 threads it saves a hand-off to
  // the pool per step, 0.83 -> 0.78 µs at 100 vehicles and 0.98 -> 0.95 µs at 1000; with
  // one thread it is no faster (1000 vehicles: 1.24 either way) or slower (100: 0.93 ->
  // 0.97 µs), so by default it is used with threads only.
  PreUpdateAhead pre_update_ahead = PreUpdateAhead::WithThreads;
  // Vehicle snapshots (World::vehicle) are written at the steps whose step count is a
  // multiple of this, and the vehicle observer is called at those steps only; between them
  // a snapshot is left as it was, describing its last snapshot step (its t_s says which).
  // Every step's work is done the same, so results do not depend on it: a snapshot at a
  // snapshot step is bit-identical to the one with 1, and World::vehicle_health counts
  // every control tick. A control tick whose measurement and telemetry no snapshot will
  // show writes them into a per-thread scratch instead (which tick a snapshot will show is
  // decided at the tick from the vehicle's control rate: after set_params changes that rate,
  // snapshots until the vehicle's next tick may show an older tick's measurement and
  // telemetry, whose t_s says so). 1 (the default): every step. For
  // readers that read at a lower rate (the stress runner: its telemetry rate, 100 Hz =
  // every 10 steps): at 1000 vehicles a snapshot is ~23 of the ~110 cache lines a
  // vehicle-step touches (docs/performance.md §2).
  int snapshot_every_steps = 1;
};

// ---- vehicle ---------------------------------------------------------------------------

// How the plant is driven.
enum class VehicleControl : uint8_t {
  Stack,  // the vehicle's Stack runs at nominal.control_rate_Hz (the normal case)
  Manual  // rotor speed commands come from World::set_manual_rotor_speeds (tests, benchmarks)
};

// What the stack sees of the vehicle's state.
enum class SensorMode : uint8_t {
  Truth,     // exact true state (StateEstimator in PassThrough): physics tests
  Simulated  // motion capture + IMU with their noise/latency, fused by the StateEstimator
};

struct SensorsDef {
  SensorMode mode = SensorMode::Simulated;
  MocapParams mocap;                  // engine/motion_capture.hpp (120 Hz, 5 ms, 0.5 mm)
  ImuParams imu;                      // engine/imu.hpp (500 Hz, each sample the mean of its
                                      // physics steps; MPU-6000-like); gravity is set from the world
  StateEstimatorParams estimator;     // vehicles/state_estimator.hpp (mode is set from `mode`)
  // false: mocap and IMU noise off (timing, latency and dropouts still apply)
  bool noise = true;
};

// Options of the simulated rigid body that VehicleParams does not describe.
struct PlantDef {
  // collision geometry (B = CoM frame; the ring from VehicleParams::ring)
  Vec3 body_half_extents_m = Vec3(0.09, 0.09, 0.05);  // central box (frame, battery, Odroid)
  double arm_half_width_m = 0.012;                     // arms: thin boxes from the centre to
                                                       // each rotor
  int ring_segments = 32;                              // capsules approximating the torus
  double friction = 1.0;                               // Bullet friction of the vehicle
                                                       // (combined friction = product)
  double restitution = 0.0;

  // first-order motor lag from VehicleParams::motor_tau_s and speed limits from
  // omega_min/max_radps; motors start at hover speed (the plant's m g / 4 k_f) when true,
  // else at rest
  bool start_rotors_at_hover = true;

  // rotor drag (blade flapping / induced drag, linear in ω): per rotor
  //   F_i = −k_rd · ω_i · (I − z_B z_Bᵀ) v_rel_i,  v_rel_i = velocity of the hub − wind
  bool rotor_drag = false;
  double rotor_drag_Ns_per_m_radps = 1.5e-4;  // k_rd (chosen: ≈ 0.3 N/(m/s) at hover)

  // ground effect (Cheeseman & Bennett 1955): thrust gain 1/(1 − (R_p / 4 z)²) with z the
  // hub height above the ground, clamped to ground_effect_max_gain
  bool ground_effect = false;
  double prop_radius_m = 0.127;        // 10" propeller
  double ground_effect_max_gain = 1.5;
};

struct VehicleDef {
  std::string name = "uav";
  // What the stack believes (mass, inertia, gains, ring...). Validated by the World.
  VehicleParams nominal = default_vehicle_params();
  // The true plant (mass/inertia mismatch is one of the paper's disturbances). Unset:
  // the plant is the nominal vehicle.
  std::optional<VehicleParams> plant;

  // initial state (W; R_WB = R_B^W; ω in B)
  Vec3 p_W_m = Vec3(0.0, 0.0, 1.0);
  Mat3 R_WB = Mat3::Identity();
  Vec3 v_W_mps = Vec3::Zero();
  Vec3 omega_B_radps = Vec3::Zero();

  // desired trajectory (TrajectorySpec's default: hover at (0, 0, 1))
  TrajectorySpec trajectory;
  bool armed = true;
  VehicleControl control = VehicleControl::Stack;

  SensorsDef sensors;
  PlantDef plant_def;

  // airframe drag in the wind (engine/wind.hpp, quadratic in the relative air speed)
  bool airframe_drag = true;
  DragParams drag;
  // constant wrenches and hanging weights (engine/disturbance.hpp), from their start times
  std::vector<Disturbance> disturbances;
};

// ---- avatars ---------------------------------------------------------------------------

struct AvatarDef {
  std::string name = "human";
  double hand_radius_m = 0.04;     // a fist
  double hand_mass_kg = 0.5;       // effective mass of hand + forearm at the contact
  // Coulomb friction of the hand (combined with the vehicle's 1.0 by product). Low on
  // purpose: a following hand is tied to the ring point through the arm target, which makes
  // it far stiffer tangentially than a real wrist; with μ >= 0.2 the friction couples the
  // ring's roll wobble into the push (measured at μ = 0.2: the contact force fluctuates 25 %
  // more, the vertical force 60 % more; at 0.6 the hand loses the ring), with μ <= 0.1 the
  // push is within 5 % of a frictionless one (docs/ring-model.md).
  double hand_friction = 0.1;
  // compliant contact of the hand (skin and flesh): Bullet soft contact, series with the
  // (rigid) ring; a rigid hand would turn every touch into a one-step impulse spike
  double contact_stiffness_Npm = 5000.0;
  double contact_damping_Nspm = 50.0;
  // Arm impedance F = K (x_t − x) + D (v_t − v), capped at max_force_N (human arm:
  // stiffness a few hundred N/m). damping_Nspm < 0: D = 2 ζ sqrt(K m) with ζ = damping_ratio.
  double stiffness_Npm = 300.0;
  double damping_Nspm = -1.0;
  double damping_ratio = 0.7;
  double max_force_N = 30.0;       // the arm never pushes harder (bounded contact forces)
  double max_hand_speed_mps = 1.0; // how fast the target moves while reaching
  double standoff_m = 0.05;        // reach/back-off distance outside the contact point
  double approach_timeout_s = 3.0; // a reach that has not arrived by then presses anyway
  // grip (Pull): hand and ring point joined by a stiff spring-damper
  double grip_stiffness_Npm = 3000.0;
  double grip_damping_ratio = 0.7;

  Vec3 home_W_m = Vec3(1.0, 0.0, 1.0);  // standby position of the hand (Retreat goes here)

  // display only (no collision): a capsule standing at body_W_m, turned to the hand
  Vec3 body_W_m = Vec3(1.5, 0.0, 0.0);  // feet
  double body_height_m = 1.75;
  double body_radius_m = 0.2;
};

enum class AvatarActionKind : uint8_t {
  PushSensor,  // push button `sensor` (1-based) of `vehicle` along its inward normal
  PushAngle,   // push the ring of `vehicle` at angle `angle_rad` (in B) toward the CoM
  PushPoint,   // push at `point_W_m` along `direction_W` (a vehicle is optional)
  Impact,      // hit the ring of `vehicle` at `angle_rad` with `speed_mps`
  Pull,        // grab the ring of `vehicle` at `angle_rad` and pull outward with `force_N`
  Release,     // let go: back off by standoff_m from the contact and hold there
  Retreat      // go back to home_W_m
};

const char* to_string(AvatarActionKind k);

struct AvatarAction {
  AvatarActionKind kind = AvatarActionKind::PushSensor;
  double start_s = 0.0;            // absolute world time; starts at the first step boundary
                                   // with t >= start_s (an action interrupts the current one)
  VehicleId vehicle;               // target vehicle (PushPoint: optional, needed for follow)
  int sensor = 1;                  // PushSensor: 1-based button number
  double angle_rad = 0.0;          // PushAngle, Impact, Pull: ring angle in B (0 = x_B)
  Vec3 point_W_m = Vec3::Zero();   // PushPoint: point on the surface to push
  Vec3 direction_W = -Vec3::UnitX();  // PushPoint: push direction (normalised by the World)
  double force_N = 2.0;            // target contact force (push, pull)
  double duration_s = 1.0;         // how long the press is held from the first touch, or
                                   // the pull from the grip; infinity: until the next action
  double speed_mps = 1.0;          // Impact: hand speed at launch
  bool follow = false;             // keep pushing the same ring point while the vehicle moves
                                   // (else the press target is frozen in W when it starts)
};

}  // namespace phui
