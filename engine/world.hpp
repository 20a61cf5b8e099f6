#pragma once
// World: the Bullet world of ring-equipped quadrotors, human avatars and disturbances,
// with ground truth for scoring every estimate. The API used by scenarios, the runner,
// the server and the stress runner.
//
// One step() is one physics step of WorldDef::physics_dt_s, in gz-sim phases:
//   1. PreUpdate   (writes): apply queued commands; start due avatar actions; avatar arm
//                  and grip forces; motor lag from the current commands; rotor forces;
//                  disturbances, wind drag, rotor drag, ground effect
//   2. Update      btDiscreteDynamicsWorld::stepSimulation(dt, 0): exactly one step of dt
//                  (maxSubSteps = 0), forces applied just before, cleared by Bullet after
//   3. PostUpdate  (read-only on Bullet): contact manifolds → contact forces
//                  (appliedImpulse / dt) → ring model → button readings; ground truth;
//                  sensors → state estimate; on a control tick the vehicle's Stack runs
//                  and its Command drives the motors from the next step on; events
//   The per-vehicle part of the next PreUpdate may run at the end of a vehicle's
//   PostUpdate instead (WorldDef::pre_update_ahead; writes that vehicle's body forces
//   only), with the same result: a command for the vehicle or a new avatar undoes it.
//
// Ground truth, in the residual's convention (F in H, τ in B about the CoM), evaluated
// for the step just taken from the forces that acted in it (pre-step pose):
//   the plant obeys  m_t a = m_t g_W + ρ R e3 + F_phys,
//                    I_t ω̇ = −ω × I_t ω + τ_rot + τ_phys
//   (F_phys, τ_phys: contacts, grip, disturbances, airframe and rotor drag, ground-effect
//   surplus; ρ, τ_rot: the rotor wrench really applied, after motor lag). The stack models
//   the vehicle with m_n, I_n, g_n, so the wrench a perfect observer would estimate is
//     Λ_ext_true: F_W = m_n a + m_n g_n e3 − ρ R e3,   τ_B = I_n ω̇ + ω × I_n ω − τ_rot,
//   computed exactly from the forces (no finite differences): with no mismatch it is
//   (F_phys, τ_phys); a mass/inertia mismatch adds its share.
//     Λ_int_true: the wrench of the avatars' contacts and grips (force in H, torque about
//   the CoM in B), with the list of contact points;  Λ_dis_true = Λ_ext_true − Λ_int_true.
//
// Lifetime and threads: not thread-safe; one thread owns a World (the server steps it on
// its physics thread and forwards its clients' commands there). Inside step(), with
// WorldDef::threads > 1, the per-vehicle parts of PreUpdate (pre-step state; motors,
// rotor, disturbance and drag forces on the vehicle's own body — the avatars' grip forces
// stay on the calling thread between the two) and of PostUpdate (ring model, truth,
// sensors, estimator, stack) fan out to the World's own thread pool, the latter after the
// calling thread has read Bullet's manifolds into per-vehicle buffers; events are emitted afterwards in slot
// order, so every output is the same for any thread count. Ids are small values;
// a removed object's id is stale and rejected. References returned by vehicle()/avatar()
// stay valid until that object is removed and are updated in place by step() (a vehicle's
// at its snapshot steps: WorldDef::snapshot_every_steps).
// Determinism: the same defs, calls and seed give bit-identical results (fixed iteration
// order by slot, Bullet's sequential-impulse solver without randomised order, sorted
// overlapping pairs, seeded sub-streams per vehicle name). state_hash() covers every
// deterministic output (not StackTelemetry::split_solve_time_us, which is wall-clock).
// Allocation: step() allocates nothing in steady state (fixed capacities, reserved
// vectors); add_*/remove_*/act/set_* may allocate.
// Profiling: set_profiling(K) times every K-th step stage by stage (engine/world_profile.hpp);
// wall-clock only, never part of state_hash() or any other output.
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "engine/avatar.hpp"
#include "engine/world_def.hpp"
#include "engine/world_profile.hpp"
#include "vehicles/command.hpp"
#include "vehicles/linalg.hpp"
#include "vehicles/measurement.hpp"
#include "vehicles/result.hpp"
#include "vehicles/stack_telemetry.hpp"
#include "vehicles/vehicle_model.hpp"

namespace phui {

inline constexpr int kMaxContactsPerVehicle = 32;  // listed contact points (sums never truncate)
inline constexpr int kMaxContactPartners = 16;     // tracked for began/ended events

// What a vehicle touches.
enum class ContactPartnerKind : uint8_t { Ground, Vehicle, Avatar };
const char* to_string(ContactPartnerKind k);

struct ContactPartner {
  ContactPartnerKind kind = ContactPartnerKind::Ground;
  VehicleId vehicle;  // kind == Vehicle
  AvatarId avatar;    // kind == Avatar
  friend bool operator==(const ContactPartner&, const ContactPartner&) = default;
};

// One contact point on a vehicle during the last step.
struct VehicleContact {
  ContactPartner partner;
  bool on_ring = false;            // on the ring (presses buttons) or elsewhere (body, arms)
  bool grip = false;               // an avatar's grip (Pull), not a Bullet contact
  int child = -1;                  // compound child: 0 body, 1..4 arms, 5.. ring segments
  Vec3 point_W_m = Vec3::Zero();
  Vec3 point_B_m = Vec3::Zero();   // from the CoM
  Vec3 force_W_N = Vec3::Zero();   // acting ON this vehicle (normal + friction)
};

// A wrench in the residual's convention.
struct TruthWrench {
  Vec3 F_H_N = Vec3::Zero();       // force in H
  Vec3 tau_B_Nm = Vec3::Zero();    // torque about the CoM in B
  Vec3 F_W_N = Vec3::Zero();       // the same force in W
  Vec6 as_vec6() const {           // (F_H, τ_B), comparable to StackTelemetry::residual
    Vec6 r;
    r << F_H_N, tau_B_Nm;
    return r;
  }
};

// One named block of the memory a vehicle's step uses (World::vehicle_memory).
struct MemoryRegion {
  std::string name;      // "slot.header", "snapshot", "estimator", ...
  uintptr_t address = 0;
  size_t bytes = 0;
};

// A vehicle's stack over all its control ticks so far (World::vehicle_health), counted on
// every tick whatever WorldDef::snapshot_every_steps. A failure: a non-finite value, a bad
// measurement, a split fallback or mixer saturation; tilt limits and pose dropouts are
// counted alongside but are not failures on their own.
struct VehicleHealth {
  int64_t control_ticks = 0;
  int64_t non_finite = 0;       // ticks with a NaN/inf in the true state, command or residual
  int64_t bad_measurement = 0;  // kFlagBadMeasurement
  int64_t split_fallback = 0;   // kFlagSplitFallback
  int64_t mixer_saturated = 0;  // kFlagMixerSaturated
  int64_t tilt_limited = 0;     // kFlagTiltLimited
  int64_t pose_invalid = 0;     // kFlagPoseInvalid
  double first_failure_t_s = -1.0;  // time of the first tick with a failure; -1: none yet
  bool failed() const { return first_failure_t_s >= 0.0; }
  friend bool operator==(const VehicleHealth&, const VehicleHealth&) = default;
};

// Everything about one vehicle after a step (after its last snapshot step when
// WorldDef::snapshot_every_steps > 1: every field then describes that step).
struct VehicleSnapshot {
  VehicleId id;
  std::string name;
  double t_s = 0.0;                          // time after the last step
  bool armed = false;
  VehicleControl control = VehicleControl::Stack;

  // true state after the last step (CoM in W, R_WB = R_B^W, ω in B)
  Vec3 p_W_m = Vec3::Zero();
  Vec3 v_W_mps = Vec3::Zero();
  Mat3 R_WB = Mat3::Identity();
  Vec3 omega_B_radps = Vec3::Zero();
  Vec3 a_W_mps2 = Vec3::Zero();              // acceleration during the last step (from forces)
  Vec3 omega_dot_B_radps2 = Vec3::Zero();

  // stack side (updated on control ticks)
  bool control_tick = false;                 // the stack ran at the end of the last step
  Measurement measurement;                   // what the stack saw at its last tick
  StackTelemetry telemetry;                  // every stage of its last tick
  Command command;                           // the command driving the motors now

  // rotors (actual, after lag) and the wrench they applied in the last step
  std::array<double, kNumRotors> rotor_speed_radps{};
  double thrust_applied_N = 0.0;
  Vec3 torque_applied_B_Nm = Vec3::Zero();

  // ring: true pressing force of each button (ring model) and the sensor's reading
  int n_sensors = 0;
  std::array<double, kMaxSensors> ring_force_N{};
  std::array<SensorReading, kMaxSensors> ring_reading{};
  Vec3 ring_unsupported_B_N = Vec3::Zero();  // in-plane load no button could balance

  // ground truth (see the header comment)
  TruthWrench ext_true;                      // Λ_ext_true (nominal-model sense)
  TruthWrench int_true;                      // Λ_int_true (avatars' contacts and grips)
  TruthWrench dis_true;                      // Λ_dis_true = Λ_ext_true − Λ_int_true
  TruthWrench phys_true;                     // F_phys, τ_phys (all non-rotor forces, no
                                             // mismatch share)
  int n_contacts = 0;
  std::array<VehicleContact, kMaxContactsPerVehicle> contacts{};
  int contacts_not_listed = 0;               // beyond kMaxContactsPerVehicle (still summed)
  Vec3 wind_W_mps = Vec3::Zero();
};

struct AvatarSnapshot {
  AvatarId id;
  std::string name;
  double t_s = 0.0;
  Vec3 hand_p_W_m = Vec3::Zero();
  Vec3 hand_v_W_mps = Vec3::Zero();
  double hand_radius_m = 0.0;
  Vec3 target_W_m = Vec3::Zero();            // where the arm pulls the hand
  Vec3 arm_force_W_N = Vec3::Zero();         // the arm's force on the hand (capped)
  bool arm_force_capped = false;
  AvatarPhase phase = AvatarPhase::Idle;
  bool has_action = false;
  AvatarAction action;                       // current (or last) action
  int queued_actions = 0;                    // waiting for their start time
  bool in_contact = false;
  Vec3 contact_force_W_N = Vec3::Zero();     // force the hand exerts on what it touches
  bool gripping = false;
  Vec3 grip_force_W_N = Vec3::Zero();        // force of the grip on the vehicle
  // display body
  Vec3 body_W_m = Vec3::Zero();
  double body_yaw_rad = 0.0;
  double body_height_m = 0.0;
  double body_radius_m = 0.0;
};

enum class WorldEventKind : uint8_t {
  ButtonChanged,      // vehicle, sensor (1-based), active, level
  ContactBegan,       // vehicle, partner
  ContactEnded,       // vehicle, partner
  ActionStarted,      // avatar, action
  ActionFinished,     // avatar, action (its last phase completed)
  ActionInterrupted   // avatar, action (replaced by a newer one)
};
const char* to_string(WorldEventKind k);

struct WorldEvent {
  WorldEventKind kind = WorldEventKind::ButtonChanged;
  double t_s = 0.0;
  int64_t step = 0;
  VehicleId vehicle;
  AvatarId avatar;
  int sensor = 0;                   // 1-based
  bool active = false;
  uint8_t level = 0;
  ContactPartner partner;
  AvatarActionKind action = AvatarActionKind::PushSensor;
};

// "" when valid, else what is wrong ("world.physics_dt_s: must be in (0, 0.05] (got 0)").
std::string validate_world_def(const WorldDef& def);

class World {
 public:
  // Throws std::invalid_argument with validate_world_def()'s message on a bad def.
  explicit World(const WorldDef& def = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  // ---- objects (immediate; call between steps) ----
  // Validates the def (params, control rate an integer number of physics steps, unique
  // name, sensors, disturbances, trajectory) and adds the vehicle at the current time.
  Result<VehicleId> add_vehicle(const VehicleDef& def);
  bool remove_vehicle(VehicleId id);  // false: unknown/stale id
  Result<AvatarId> add_avatar(const AvatarDef& def);
  bool remove_avatar(AvatarId id);

  // ---- commands (validated now, applied at the next step boundary, in call order) ----
  // Each returns "" or an error naming what is wrong.
  std::string act(AvatarId avatar, const AvatarAction& action);
  std::string clear_actions(AvatarId avatar);  // drops queued (not yet started) actions
  std::string set_trajectory(VehicleId id, const TrajectorySpec& spec);
  std::string set_params(VehicleId id, const VehicleParams& nominal);  // the stack's params
  std::string set_armed(VehicleId id, bool armed);
  std::string add_disturbance(VehicleId id, const Disturbance& d);
  std::string clear_disturbances(VehicleId id);
  // Hardware-in-the-loop button presses (paper §7: the forces were virtual, the buttons
  // were pressed on the real ring). On [from_s, to_s) the sensors in `mask` (bit i: sensor
  // i + 1) read active — PushButton level 1, ForceSensor `level` (clamped to its range) —
  // whatever their true force; the true ring forces (ring_force_N, ground truth) are
  // untouched. The forced reading is the sensor's reading: ButtonChanged events, the
  // snapshot and the stack's Measurement all show it. Immediate (not queued); windows
  // may overlap. Returns "" or an error (unknown id, empty mask, bad window).
  std::string add_button_override(VehicleId id, uint32_t mask, double from_s, double to_s, uint8_t level = 1);
  std::string clear_button_overrides(VehicleId id);
  // VehicleControl::Manual vehicles only: rotor speed commands (through the motor lag)
  std::string set_manual_rotor_speeds(VehicleId id, const std::array<double, kNumRotors>& omega_radps,
                                      bool motors_enabled = true);

  // ---- per-vehicle observer ----
  // (ctx, vehicle, its snapshot) called on the World's thread pool for every live vehicle
  // right after the vehicle's part of each snapshot step (every step by default:
  // WorldDef::snapshot_every_steps; its snapshot is final for the step and
  // still in that worker's cache): concurrently for different vehicles, in slot order
  // within a worker, and on the same worker for the same vehicle every step. It must
  // touch only what belongs to that vehicle (a per-vehicle record of the caller's), must
  // not call the World and must not throw. For reading telemetry of many vehicles without a
  // serial pass over all snapshots after the step. nullptr: none (the default).
  using VehicleObserver = void (*)(void* ctx, VehicleId id, const VehicleSnapshot& snapshot);
  void set_vehicle_observer(VehicleObserver fn, void* ctx);

  // ---- stepping ----
  void step();                        // one physics step
  void step_for(double seconds);      // round(seconds / dt) steps (none if <= 0 or not finite)
  double time_s() const;              // step_count() · dt, no accumulated rounding
  int64_t step_count() const { return steps_; }
  double dt_s() const { return def_.physics_dt_s; }
  const WorldDef& def() const { return def_; }

  // ---- reading ----
  bool has_vehicle(VehicleId id) const;
  const VehicleSnapshot& vehicle(VehicleId id) const;    // throws std::invalid_argument
  const VehicleSnapshot* find_vehicle(VehicleId id) const;  // nullptr if unknown
  const VehicleHealth& vehicle_health(VehicleId id) const;  // throws std::invalid_argument
  // the step is one whose snapshots are written (WorldDef::snapshot_every_steps)
  bool snapshot_step(int64_t step_count) const { return step_count % def_.snapshot_every_steps == 0; }
  std::optional<VehicleId> vehicle_by_name(std::string_view name) const;
  std::vector<VehicleId> vehicle_ids() const;            // in slot order
  int vehicle_count() const { return n_vehicles_; }
  // distinct models the vehicles' stacks (nominal params) and plants (true params) hold:
  // equal params share one (diagnostics; see vehicles/vehicle_model.hpp)
  int vehicle_model_count() const;
  // the vehicle's definition as added (params as set by set_params since)
  const VehicleDef& vehicle_def(VehicleId id) const;     // throws std::invalid_argument

  bool has_avatar(AvatarId id) const;
  const AvatarSnapshot& avatar(AvatarId id) const;       // throws std::invalid_argument
  const AvatarSnapshot* find_avatar(AvatarId id) const;
  std::optional<AvatarId> avatar_by_name(std::string_view name) const;
  std::vector<AvatarId> avatar_ids() const;
  int avatar_count() const { return n_avatars_; }

  // ---- events (accumulate until drained) ----
  const std::vector<WorldEvent>& events() const { return events_; }
  void drain_events(std::vector<WorldEvent>& out);  // appends, then clears (keeps capacity)
  void clear_events() { events_.clear(); }
  uint64_t events_dropped() const { return events_dropped_; }

  // FNV-1a over every deterministic output of all vehicles and avatars, in slot order.
  uint64_t state_hash() const;

  // vehicle pre-updates done ahead and used (WorldDef::pre_update_ahead), and undone
  int64_t pre_updates_ahead() const { return ahead_used_; }
  int64_t pre_updates_undone() const { return ahead_undone_; }

  // ---- profiling (wall clock; never part of any output) ----
  // Times every `sample_every`-th step stage by stage (0: off, the default) and resets
  // the profile. Cheap when off (one branch per stage).
  void set_profiling(int sample_every);
  const WorldProfile& profile() const { return profile_; }
  int threads() const;  // the pool's size (WorldDef::threads)
  // The blocks of a vehicle's state by address (its slot's header, snapshot and definition,
  // plant, Bullet body and broadphase proxy, stack, ring model and sensor, mocap, IMU,
  // estimator, wind): for tools that attribute memory traffic to objects
  // (tools/pages_per_step.py --by-object). Addresses only; empty for an unknown id.
  std::vector<MemoryRegion> vehicle_memory(VehicleId id) const;

 private:
  struct Impl;
  struct VehicleSlot;
  struct AvatarSlot;
  struct QueuedCommand;

  VehicleSlot* slot(VehicleId id);
  const VehicleSlot* slot(VehicleId id) const;
  AvatarSlot* slot(AvatarId id);
  const AvatarSlot* slot(AvatarId id) const;
  void push_event(const WorldEvent& e);
  // the model for these params (a stack's nominal, a plant's true ones): one already held
  // when the params are equal (the swarm's stacks and plants share one copy), else a new
  // one; models nothing holds any more are dropped here
  std::shared_ptr<const VehicleModel> vehicle_model_for(const VehicleParams& params);
  void apply_queued_commands();
  void reserve_pairs();  // Bullet's free blocks topped up for WorldDef::reserve_pairs pairs
  void pre_update();
  void post_update();
  struct WorkerProfile;
  struct WorkerReport;
  struct WorkerScratch;
  // the per-vehicle parts of PreUpdate and PostUpdate for slots [begin, end) (pool tasks,
  // run on pool worker `worker`)
  static void pre_update_vehicles_state(void* world, int begin, int end, int worker);
  static void pre_update_vehicles_forces(void* world, int begin, int end, int worker);
  static void pre_update_vehicles(void* world, int begin, int end, int worker);  // both, fused
  void pre_update_slots(int begin, int end, bool state, bool forces);
  static void pre_step_state(VehicleSlot& s);
  void pre_step_forces(VehicleSlot& s, double t) const;
  void clear_contacts(VehicleSlot& s, int64_t post_step) const;
  void pre_step_ahead(VehicleSlot& s, double t);
  void undo_ahead(VehicleSlot& s);
  static void post_update_vehicles(void* world, int begin, int end, int worker);
  void post_update_vehicle(VehicleSlot& s, double t, WorkerProfile* prof, WorkerScratch& scratch);
  void post_update_truth(VehicleSlot& s, double t, const Vec3& p_W, const Mat3& R_WB, const Vec3& v_W,
                         const Vec3& omega_B, const Vec3& a_W) const;
  static void count_tick(VehicleHealth& h, double t, uint32_t flags, const Vec3& p_W, const Vec3& v_W,
                         const Mat3& R_WB, double thrust_cmd_N, const Vec6& residual);
  void post_update_readings(VehicleSlot& s, double t);
  // cache hints for a vehicle coming up in a loop (vehicles/prefetch.hpp; never change a
  // result): its slot's hot lines first, the objects the slot points to once the slot is
  // in cache, what those point to last (a few vehicles ahead, one level per vehicle)
  void prefetch_vehicle_slot(const VehicleSlot& s, bool post) const;
  void prefetch_vehicle_parts(const VehicleSlot& s, bool post, int64_t step = 0, bool ahead = false) const;
  // the snapshot will show the telemetry of a control tick at step count `step` (a
  // snapshot step comes before the vehicle's next tick)
  bool snapshot_shows_tick(const VehicleSlot& s, int64_t step) const;
  static void prefetch_vehicle_deep(const VehicleSlot& s, int64_t step, double t_s);

  WorldDef def_;
  std::unique_ptr<Impl> impl_;  // Bullet objects
  std::vector<std::unique_ptr<VehicleSlot>> vehicles_;
  std::vector<std::unique_ptr<AvatarSlot>> avatars_;
  std::vector<QueuedCommand> queue_;
  std::vector<WorldEvent> events_;
  // the stacks' and plants' models, one per distinct params in use (vehicle_model_for)
  std::vector<std::shared_ptr<const VehicleModel>> vehicle_models_;
  uint64_t events_dropped_ = 0;
  int64_t steps_ = 0;
  int n_vehicles_ = 0;
  int n_avatars_ = 0;
  int n_ahead_ = 0;         // vehicles whose pre-update for step steps_ is done (ahead_step)
  bool ahead_now_ = false;  // this post-update does the next pre-update (pre_update_ahead)
  int64_t ahead_used_ = 0, ahead_undone_ = 0;
  VehicleObserver observer_ = nullptr;  // set_vehicle_observer
  void* observer_ctx_ = nullptr;
  // profiling (set_profiling)
  int profile_every_ = 0;
  bool profile_step_ = false;   // the current step is timed
  WorldProfile profile_;
  std::vector<WorkerProfile> worker_profiles_;  // one per pool worker (merged after a step)
  std::vector<WorkerReport> worker_reports_;    // one per pool worker (read after the fan-out)
  std::vector<WorkerScratch> worker_scratch_;   // one per pool worker (ticks no snapshot shows)
  bool snapshot_now_ = false;                   // this post-update writes the snapshots
};

}  // namespace phui
