#include "engine/world.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <variant>

#include "engine/bullet_convert.hpp"
#include "engine/bullet_heap.hpp"
#include "engine/bullet_pair_reserve.hpp"
#include "engine/pooled_constraint_solver.hpp"
#include "engine/pooled_dynamics_world.hpp"
#include "vehicles/prefetch.hpp"
#include "engine/ring_contact_model.hpp"
#include "engine/ring_sensor.hpp"
#include "engine/rng.hpp"
#include "engine/thread_pool.hpp"
#include "engine/vehicle_plant.hpp"
#include "engine/vehicle_shape.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/state_estimator.hpp"
#include "vehicles/trajectory_generator.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui {

namespace {

// collision filter groups (bits above Bullet's predefined filters)
constexpr int kGroupVehicle = 1 << 6;
constexpr int kGroupHand = 1 << 7;
constexpr int kGroupGround = 1 << 8;
constexpr int kGroupDisplay = 1 << 9;
constexpr int kMaskVehicle = kGroupVehicle | kGroupHand | kGroupGround;
constexpr int kMaskHand = kGroupVehicle | kGroupHand | kGroupGround;
constexpr int kMaskGround = kGroupVehicle | kGroupHand;

// btCollisionObject::userIndex: what the object is; userIndex2: its slot
enum EntityKind : int { kEntityNone = 0, kEntityVehicle = 1, kEntityHand = 2, kEntityGround = 3 };

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

// (R_WH = R_WH_of(R_WB), F_W, τ_B) => the wrench with F_H = R_z(ψ)ᵀ F_W
TruthWrench make_truth(const Mat3& R_WH, const Vec3& F_W, const Vec3& tau_B) {
  TruthWrench w;
  w.F_W_N = F_W;
  w.F_H_N = R_WH.transpose() * F_W;
  w.tau_B_Nm = tau_B;
  return w;
}

// (pool of shared immutable copies, which one matches, how to make one) => the matching
// copy, made and kept when there is none; copies that nobody but the pool holds any more
// are dropped first (the vehicle models, the airframe drags)
template <class T, class Matches, class Make>
std::shared_ptr<const T> shared_copy(std::vector<std::shared_ptr<const T>>& pool, Matches matches, Make make) {
  std::erase_if(pool, [](const std::shared_ptr<const T>& p) { return p.use_count() == 1; });
  for (const auto& p : pool) {
    if (matches(*p)) return p;
  }
  return pool.emplace_back(make());
}

using Clock = std::chrono::steady_clock;
int64_t ns_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count();
}

// FNV-1a over raw bytes of doubles/integers
struct Hasher {
  uint64_t h = 0xCBF29CE484222325ull;
  void bytes(const void* p, size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (size_t i = 0; i < n; ++i) {
      h ^= c[i];
      h *= 0x100000001B3ull;
    }
  }
  void add(double x) { bytes(&x, sizeof x); }
  void add(int64_t x) { bytes(&x, sizeof x); }
  void add(uint64_t x) { bytes(&x, sizeof x); }
  void add(int x) { add(static_cast<int64_t>(x)); }
  void add(uint32_t x) { add(static_cast<uint64_t>(x)); }
  void add(bool x) { add(static_cast<int64_t>(x ? 1 : 0)); }
  template <class Derived>
  void add(const Eigen::MatrixBase<Derived>& m) {
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      for (Eigen::Index c = 0; c < m.cols(); ++c) add(static_cast<double>(m(r, c)));
    }
  }
  template <class T, size_t N>
  void add(const std::array<T, N>& a) {
    for (const auto& x : a) add(x);
  }
};

// The collision dispatcher of the World: processes the overlapping pairs in the order of
// btDispatcherInfo::m_deterministicOverlappingPairs (sorted by the proxies' unique ids with
// Bullet's own predicate and quickSort, so the order — and every result — is the same as
// Bullet's sorted path), but with an index buffer that is kept between steps: Bullet's
// btHashedOverlappingPairCache::processAllOverlappingPairs allocates that buffer anew on
// every step that has any overlapping pair (a hand near a vehicle, two vehicles close),
// which made the steady-state step allocate.
struct PairIndex {  // Bullet's MyPairIndex (btOverlappingPairCache.cpp, not in its headers)
  int m_orgIndex;
  int m_uidA0;
  int m_uidA1;
};
struct PairIndexOrder {  // Bullet's MyPairIndeSortPredicate, verbatim in effect
  bool operator()(const PairIndex& a, const PairIndex& b) const {
    return a.m_uidA0 > b.m_uidA0 || (a.m_uidA0 == b.m_uidA0 && a.m_uidA1 > b.m_uidA1);
  }
};

class SortedPairDispatcher : public btCollisionDispatcher {
 public:
  explicit SortedPairDispatcher(btCollisionConfiguration* config) : btCollisionDispatcher(config) {
    indices_.reserve(256);
  }
  void dispatchAllCollisionPairs(btOverlappingPairCache* pairs, const btDispatcherInfo& info, btDispatcher*) override {
    // (overlapping pairs) => near callback on each, in sorted order (no allocation once the
    // buffer has seen the largest number of pairs)
    btBroadphasePairArray& pa = pairs->getOverlappingPairArray();
    indices_.resize(pa.size());
    for (int i = 0; i < indices_.size(); ++i) {
      const btBroadphasePair& p = pa[i];
      indices_[i].m_uidA0 = p.m_pProxy0 ? p.m_pProxy0->m_uniqueId : -1;
      indices_[i].m_uidA1 = p.m_pProxy1 ? p.m_pProxy1->m_uniqueId : -1;
      indices_[i].m_orgIndex = i;
    }
    indices_.quickSort(PairIndexOrder());
    btNearCallback near = getNearCallback();
    for (int i = 0; i < indices_.size(); ++i) (*near)(pa[indices_[i].m_orgIndex], *this, info);
  }

 private:
  btAlignedObjectArray<PairIndex> indices_;
};

}  // namespace

const char* to_string(ContactPartnerKind k) {
  switch (k) {
    case ContactPartnerKind::Ground: return "ground";
    case ContactPartnerKind::Vehicle: return "vehicle";
    case ContactPartnerKind::Avatar: return "avatar";
  }
  return "unknown";
}

const char* to_string(WorldEventKind k) {
  switch (k) {
    case WorldEventKind::ButtonChanged: return "button_changed";
    case WorldEventKind::ContactBegan: return "contact_began";
    case WorldEventKind::ContactEnded: return "contact_ended";
    case WorldEventKind::ActionStarted: return "action_started";
    case WorldEventKind::ActionFinished: return "action_finished";
    case WorldEventKind::ActionInterrupted: return "action_interrupted";
  }
  return "unknown";
}

std::string validate_world_def(const WorldDef& d) {
  if (!std::isfinite(d.physics_dt_s) || d.physics_dt_s <= 0.0 || d.physics_dt_s > 0.05) {
    return "world.physics_dt_s: must be in (0, 0.05] (got " + num(d.physics_dt_s) + ")";
  }
  if (!all_finite(d.gravity_W_mps2)) return "world.gravity_W_mps2: must be finite";
  if (!std::isfinite(d.ground_half_extent_m) || d.ground_half_extent_m <= 0.0) {
    return "world.ground_half_extent_m: must be > 0 (got " + num(d.ground_half_extent_m) + ")";
  }
  if (!std::isfinite(d.ground_friction) || d.ground_friction < 0.0) {
    return "world.ground_friction: must be >= 0 (got " + num(d.ground_friction) + ")";
  }
  if (d.solver_iterations < 1 || d.solver_iterations > 1000) {
    return "world.solver_iterations: must be in [1, 1000] (got " + std::to_string(d.solver_iterations) + ")";
  }
  if (d.reserve_vehicles < 0 || d.reserve_avatars < 0 || d.event_capacity < 0) {
    return "world.reserve_vehicles/reserve_avatars/event_capacity: must be >= 0";
  }
  if (d.reserve_pairs < -1) {
    return "world.reserve_pairs: must be >= 0, or -1 for one per vehicle and avatar (got " +
           std::to_string(d.reserve_pairs) + ")";
  }
  if (d.parallel_min_items < 0) {
    return "world.parallel_min_items: must be >= 0 (got " + std::to_string(d.parallel_min_items) + ")";
  }
  if (d.threads < 1 || d.threads > ThreadPool::kMaxThreads) {
    return "world.threads: must be in [1, " + std::to_string(ThreadPool::kMaxThreads) + "] (got " +
           std::to_string(d.threads) + ")";
  }
  if (d.snapshot_every_steps < 1 || d.snapshot_every_steps > kMaxSnapshotEverySteps) {
    return "world.snapshot_every_steps: must be in [1, " + std::to_string(kMaxSnapshotEverySteps) + "] (got " +
           std::to_string(d.snapshot_every_steps) + ")";
  }
  if (const std::string e = validate_wind_params(d.wind); !e.empty()) return "world." + e;
  return "";
}

// ---- internals --------------------------------------------------------------------------

struct World::Impl {
  explicit Impl(int threads) : pool(threads) {}
  ThreadPool pool;  // per-vehicle work and Bullet's per-body loops (WorldDef::threads)
  btDefaultCollisionConfiguration config;
  SortedPairDispatcher dispatcher{&config};  // sorted pairs without a per-step allocation
  btDbvtBroadphase broadphase;
  PooledConstraintSolver solver{&pool};  // per-body passes on the pool
  PooledDynamicsWorld world{&dispatcher, &broadphase, &solver, &config, &pool};  // per-body loops on the pool
  std::unique_ptr<btBoxShape> ground_shape;
  std::unique_ptr<btRigidBody> ground;
  VehicleShapeCache shapes;  // one compound shape per vehicle geometry (vehicle_shape.hpp)
  // one copy per distinct airframe drag (VehicleSlot::drag): a swarm's vehicles read one
  // copy that stays in cache, not 80 bytes of each one's definition
  std::vector<std::shared_ptr<const DragParams>> drag_params;

  // (drag parameters) => the shared copy of bit-equal ones (made when there is none; bit
  // for bit, so that a shared copy computes exactly what the vehicle's own would, −0 too)
  std::shared_ptr<const DragParams> drag_params_for(const DragParams& d) {
    static_assert(sizeof(DragParams) == 10 * sizeof(double), "DragParams: 4 doubles and 2 Vec3, no padding");
    return shared_copy(
        drag_params, [&d](const DragParams& e) { return std::memcmp(&e, &d, sizeof(DragParams)) == 0; },
        [&d] { return std::make_shared<const DragParams>(d); });
  }
};

// Profiling accumulators of one pool worker (own cache lines: no false sharing).
struct alignas(64) World::WorkerProfile {
  std::array<int64_t, kWorldStageCount> ns{};
  StackStageTimes stack;
};

// What one pool worker's vehicles have for the events pass after the fan-out (its own
// cache line: the calling thread reads one line per worker instead of every vehicle's slot,
// which the workers have just written).
struct alignas(64) World::WorkerReport {
  bool events = false;  // a vehicle's buttons changed, or it has or had contact partners
  int ahead = 0;        // vehicles whose next pre-update it did (pre_step_ahead)
};

// Where a pool worker's control ticks write the measurement and telemetry that no snapshot
// will show (WorldDef::snapshot_every_steps > 1): lines of its own, which stay in its cache.
struct alignas(64) World::WorkerScratch {
  Measurement measurement;
  StackTelemetry telemetry;
};

// Ring contacts buffered per vehicle and step (beyond it they are applied on the calling
// thread, in the same order, so the result is the same).
constexpr int kRingContactBuffer = 32;

// Layout (64-byte aligned): what every step touches first (pointers, pre-step state,
// accumulators, event bookkeeping), then the snapshot, then the cold definition;
// World::prefetch_vehicle_slot relies on this order to fetch a vehicle's hot lines ahead
// of its turn.
struct alignas(64) World::VehicleSlot {
  // HIL button presses (add_button_override)
  struct ButtonOverride {
    double from_s = 0.0, to_s = 0.0;
    uint32_t mask = 0;
    uint8_t level = 1;
  };

  bool alive = false;
  uint32_t generation = 0;
  std::unique_ptr<VehiclePlant> plant;  // its params() are the plant's (true) params
  btRigidBody* body = nullptr;          // plant->body() (read ahead without the plant)
  std::optional<Stack> stack;  // held here: its implementation's address is in this line
  std::unique_ptr<RingContactModel> ring_model;
  std::unique_ptr<RingSensor> ring_sensor;
  std::unique_ptr<MotionCapture> mocap;
  std::unique_ptr<Imu> imu;
  std::unique_ptr<StateEstimator> estimator;
  std::unique_ptr<Wind> wind;
  std::shared_ptr<const DragParams> drag;  // def.drag (shared), null without def.airframe_drag
  std::vector<Disturbance> disturbances;  // reserved
  std::vector<ButtonOverride> button_overrides;  // every step asks whether there are any
  int steps_per_tick = 1;
  int n_sensors = 0;  // on its ring (snap.n_sensors)
  int64_t first_step = 0;  // step count when added (control ticks are counted from here)
  double control_dt_s = 0.002;
  bool armed = true;
  uint32_t buttons_changed = 0;     // bit i: reading of sensor i + 1 changed this step
  int n_partners = 0, n_partners_prev = 0;
  int n_ring_F = 0;
  bool ring_eager = false;
  // ring_load is RingLoad{} (nothing added since its reset), and the snapshot's ring forces
  // are the zeros copied from such a load: a step without ring contacts then neither resets
  // nor copies them (their lines stay out of the cache)
  bool ring_load_zero = true;
  bool ring_force_zero = true;
  // `readings` are the ring sensor's readings as they are (no override applied to them):
  // while the sensor reports no change and no override exists, they stay so
  bool readings_as_sensed = false;
  // the snapshot's copies are up to date: its ring forces are zeros, its readings are
  // `readings`, its command is the last tick's (else copied at the next snapshot step)
  bool snap_ring_force_zero = true;
  bool snap_readings_current = true;
  bool snap_command_current = true;
  // the pre-update of the step that starts at step count ahead_step (pre-step state,
  // motors, forces on the body) was done at the end of the previous post-update (see
  // WorldDef::pre_update_ahead); -1: not done
  int64_t ahead_step = -1;
  // n_partners (and at snapshot steps snap.n_contacts, contacts_not_listed) belong to the
  // post-update at step count contacts_step; at any other step they are stale and cleared
  // on first use
  int64_t contacts_step = -1;

  // What the steps need from one to the next, and the snapshot shows at its steps
  // (WorldDef::snapshot_every_steps: between them the snapshot is not touched)
  std::array<double, kNumRotors> motor_cmd_radps{};       // the command driving the motors
  bool motors_enabled = false;                            // now (the stack's last, or manual)
  std::array<double, kNumRotors> rotor_speed_after_radps{};  // motor speeds after the last step
  std::array<SensorReading, kMaxSensors> readings{};      // the ring's, overrides applied
  VehicleHealth health;                                   // every control tick counted
  // IMU samples taken and not yet given to the estimator: it runs at the vehicle's control
  // ticks, at pose deliveries and when these are full, on every sample in order (the same
  // calls in the same order as one call per step, so the same estimate; its lines are
  // then touched once per tick, not once per step)
  static constexpr int kImuPending = 4;
  int n_imu_pending = 0;
  struct alignas(64) PendingImu {  // one line each: a step writes one
    ImuSample sample;
  };
  std::array<PendingImu, kImuPending> imu_pending;

  // pre-step state and the known (non-contact) forces of this step
  Vec3 p0 = Vec3::Zero(), v0 = Vec3::Zero(), w0_W = Vec3::Zero();
  Mat3 R0 = Mat3::Identity();
  RotorWrench rotor;
  Vec3 F_known_W = Vec3::Zero();    // disturbances, drag, rotor extras, grips (W)
  Vec3 tau_known_B = Vec3::Zero();  // their moment about the CoM (B)
  Vec3 F_int_W = Vec3::Zero();      // avatar part (grips now, contacts after the step)
  Vec3 tau_int_B = Vec3::Zero();
  Vec3 F_contact_W = Vec3::Zero();  // all Bullet contacts
  Vec3 tau_contact_W = Vec3::Zero();  // about p0 in W

  // in wind only (what the snapshot shows, see above)
  Vec3 wind_W_mps = Vec3::Zero();  // the wind of the current step
  // manual control (VehicleControl::Manual)
  std::array<double, kNumRotors> manual_cmd{};
  bool manual_enabled = false;

  RingLoad ring_load;
  // true pressing force of each button this step (zeros when ring_force_zero)
  std::array<double, kMaxSensors> ring_force_N{};

  // ring contact forces (B) of this step (n_ring_F of them), gathered from the manifolds
  // on the calling thread, applied to the ring model in the parallel section in manifold
  // order; when more arrive than fit, the buffer is flushed in order and the rest applied
  // at once (ring_eager)
  std::array<Vec3, kRingContactBuffer> ring_F_B;

  // contact partners (for began/ended events; only the first n_partners / n_partners_prev
  // entries are meaningful)
  std::array<ContactPartner, kMaxContactPartners> partners{}, partners_prev{};

  VehicleSnapshot snap;

  VehicleDef def;

  VehicleId id(int index) const { return VehicleId{index, generation}; }
  // something for the events pass after this step: a button change, or contact partners now
  // or in the step before (the workers' WorkerReport and the pass itself ask it)
  bool has_events() const { return buttons_changed != 0 || n_partners != 0 || n_partners_prev != 0; }
  // its next pre-update may run ahead (WorldDef::pre_update_ahead): not in wind, whose
  // turbulence state undo_ahead would not roll back
  bool can_run_ahead() const { return !wind; }
  // the stack runs at the end of step `step` (ticks counted from first_step)
  bool control_tick_at(int64_t step) const { return (step - first_step) % steps_per_tick == 0; }
  // the estimator takes its pending IMU samples at the end of step `step` (with `poses`:
  // the mocap delivers then), or a sample of that step would not fit
  bool estimator_due(int64_t step, bool poses) const {
    return control_tick_at(step) || poses || n_imu_pending == kImuPending;
  }
  // (pending IMU samples) => given to the estimator, in order
  void feed_pending_imu() {
    for (int i = 0; i < n_imu_pending; ++i) estimator->on_imu(imu_pending[static_cast<size_t>(i)].sample);
    n_imu_pending = 0;
  }
};

struct World::AvatarSlot {
  bool alive = false;
  uint32_t generation = 0;
  AvatarDef def;
  std::unique_ptr<Avatar> avatar;
  std::vector<AvatarAction> script;  // not yet started, sorted by start_s (stable)
  VehicleId target;                  // vehicle of the current action
  // contacts of the hand this step
  Vec3 contact_on_hand_W = Vec3::Zero();
  bool touching_target = false;
  bool touching_any = false;
  AvatarSnapshot snap;
};

struct World::QueuedCommand {
  enum class Kind : uint8_t { Act, ClearActions, Trajectory, Params, Armed, AddDisturbance,
                              ClearDisturbances, Manual };
  Kind kind = Kind::Act;
  VehicleId vehicle;
  AvatarId avatar;
  AvatarAction action;
  TrajectorySpec trajectory;
  std::unique_ptr<VehicleParams> params;  // only for Params (VehicleParams is large)
  Disturbance disturbance;
  std::array<double, kNumRotors> rotor{};
  bool flag = false;
};

void World::prefetch_vehicle_slot(const VehicleSlot& s, bool post) const {
  // (slot) => its hot lines requested: the header and at a snapshot step the snapshot's
  // state and the nominal params used by the truth (post); see VehicleSlot's layout
  prefetch_range(&s, &s.wind_W_mps);
  if (s.wind || !s.stack) prefetch_range(&s.wind_W_mps, &s.ring_load);
  const bool ring_loaded = !s.ring_load_zero || !s.ring_force_zero;  // else neither is touched
  if (ring_loaded) prefetch(&s.ring_load, sizeof(RingLoad) + sizeof(s.ring_force_N));
  if (!post || !snapshot_now_) return;
  const VehicleSnapshot& sn = s.snap;
  prefetch_range(&sn, &sn.measurement);
  prefetch_range(&sn.command, &sn.ring_force_N);
  if (ring_loaded || !s.snap_ring_force_zero) prefetch(&sn.ring_force_N, sizeof(sn.ring_force_N));
  prefetch_range(&sn.ring_reading, &sn.contacts);
  prefetch(&sn.contacts_not_listed, sizeof(int) + sizeof(Vec3));
  prefetch(&s.def.nominal.mass_kg, sizeof(double));
  prefetch(&s.def.nominal.inertia_diag_kgm2, sizeof(Vec3));
  prefetch(&s.def.nominal.gravity_mps2, sizeof(double));
}

bool World::snapshot_shows_tick(const VehicleSlot& s, int64_t step) const {
  // a snapshot step in [step, step + steps_per_tick): the next tick comes after it
  const int64_t k = def_.snapshot_every_steps;
  const int64_t next_snapshot = (step + k - 1) / k * k;
  return next_snapshot < step + s.steps_per_tick;
}

void World::prefetch_vehicle_parts(const VehicleSlot& s, bool post, int64_t step, bool ahead) const {
  // (slot, in cache) => the objects it points to requested: plant and Bullet body (for
  // PostUpdate its pose and velocities only, and its force accumulators when this
  // post-update runs pre-updates `ahead` and the vehicle's can); for PostUpdate (of step
  // `step`) also the
  // heads of the ring sensor, mocap and estimator, the IMU and, when the step is one of
  // the vehicle's control ticks, the stack's state and the snapshot's measurement and
  // telemetry
  if (!s.alive) return;
  s.plant->prefetch_plant();
  if (post) {
    // the rest of the body is Bullet's, and not read again this step, but for the force
    // accumulators when the next step's pre-update runs ahead (it writes them)
    VehiclePlant::prefetch_body_state(*s.body);
    if (ahead && s.can_run_ahead()) prefetch(&s.body->getTotalForce(), 2 * sizeof(btVector3));
  } else {
    prefetch(s.body, sizeof(btRigidBody));  // the Bullet step that follows reads all of it
  }
  if (s.wind) prefetch_object(s.wind.get());
  if (!s.disturbances.empty()) prefetch(s.disturbances.data(), s.disturbances.size() * sizeof(Disturbance));
  if (!post) return;
  s.ring_sensor->prefetch_head();
  if (s.mocap) s.mocap->prefetch_state();
  if (s.imu) s.imu->prefetch_state();
  // the estimator when it runs this step for certain (a pose delivery: see the deep hint)
  if (s.estimator && (!s.mocap || s.estimator_due(step, false))) s.estimator->prefetch_state();
  if (s.control_tick_at(step)) {  // measurement and stack
    if (snapshot_shows_tick(s, step)) prefetch(&s.snap.measurement, sizeof(Measurement) + sizeof(StackTelemetry));
    if (s.stack) s.stack->prefetch();
  }
}

void World::prefetch_vehicle_deep(const VehicleSlot& s, int64_t step, double t_s) {
  // (slot and its objects in cache, the step's time) => what those objects point to or
  // need this step: the mocap's capture or delivery state, the estimator's buffer slots and
  // kept means for the samples it takes this step (their indices and times are in the
  // objects' heads) and the ring sensor's channels
  // when it has something to read (ring contacts this step, or a reading or debounce in
  // progress)
  if (!s.alive) return;
  if (s.n_ring_F > 0 || s.ring_eager || !s.ring_sensor->idle()) s.ring_sensor->prefetch_channels();
  if (s.mocap) s.mocap->prefetch_step(t_s);
  if (!s.estimator || !s.mocap) return;
  const bool due = s.estimator_due(step, false);
  if (!due && !s.mocap->delivers_at(t_s)) return;  // the sample waits in the slot
  if (!due) s.estimator->prefetch_state();  // a pose delivery: not asked for by the parts' hint
  s.estimator->prefetch_buffer(s.n_imu_pending + 1);  // the pending samples and this step's
}

World::World(const WorldDef& def) : def_(def) {
  if (const std::string e = validate_world_def(def); !e.empty()) throw std::invalid_argument(e);
  bullet_heap::install();  // before the first Bullet object: pair churn recycles its blocks
  impl_ = std::make_unique<Impl>(def.threads);
  impl_->pool.set_min_items(def.parallel_min_items);
  worker_profiles_.resize(static_cast<size_t>(impl_->pool.size()));
  worker_reports_.resize(static_cast<size_t>(impl_->pool.size()));
  worker_scratch_.resize(static_cast<size_t>(impl_->pool.size()));
  btDiscreteDynamicsWorld& w = impl_->world;
  w.setGravity(to_bt(def.gravity_W_mps2));
  btContactSolverInfo& info = w.getSolverInfo();
  info.m_numIterations = def.solver_iterations;
  // deterministic solver order (no SOLVER_RANDMIZE_ORDER); two friction directions so
  // that tangential pushes are resisted in both directions of the tangent plane
  info.m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_SIMD | SOLVER_USE_2_FRICTION_DIRECTIONS;
  w.getDispatchInfo().m_deterministicOverlappingPairs = true;
  w.setForceUpdateAllAabbs(false);  // static objects keep their AABB
  // every body the World adds (vehicle_plant.cpp, avatar.cpp) is built without Bullet's
  // additional damping: the pooled world may skip applyDamping's pow calls
  impl_->world.set_plain_damping(true);

  if (def.ground) {
    const double E = def.ground_half_extent_m;
    impl_->ground_shape = std::make_unique<btBoxShape>(btVector3(E, E, 0.5));
    btRigidBody::btRigidBodyConstructionInfo gi(0.0, nullptr, impl_->ground_shape.get());
    gi.m_friction = def.ground_friction;
    btTransform T;
    T.setIdentity();
    T.setOrigin(btVector3(0.0, 0.0, -0.5));  // top face at z = 0
    gi.m_startWorldTransform = T;
    impl_->ground = std::make_unique<btRigidBody>(gi);
    impl_->ground->setUserIndex(kEntityGround);
    impl_->ground->setUserIndex2(-1);
    w.addRigidBody(impl_->ground.get(), kGroupGround, kMaskGround);
  }
  vehicles_.reserve(static_cast<size_t>(def.reserve_vehicles));
  avatars_.reserve(static_cast<size_t>(def.reserve_avatars));
  queue_.reserve(64);
  events_.reserve(static_cast<size_t>(std::min(def.event_capacity, 4096)));
}

void World::reserve_pairs() {
  // after an object's own Bullet blocks were taken: headroom for the pairs it can form
  reserve_bullet_pairs(def_.reserve_pairs >= 0 ? def_.reserve_pairs : n_vehicles_ + n_avatars_ + 1);
  impl_->solver.reserve(impl_->world.getNumCollisionObjects());  // and the solver's per-object arrays
}

World::~World() {
  // remove Bullet objects before they are destroyed
  if (impl_) {
    for (auto& s : vehicles_) {
      if (s && s->alive) impl_->world.removeRigidBody(s->plant->body());
    }
    for (auto& a : avatars_) {
      if (a && a->alive) {
        impl_->world.removeRigidBody(a->avatar->hand());
        impl_->world.removeCollisionObject(a->avatar->display_body());
      }
    }
    if (impl_->ground) impl_->world.removeRigidBody(impl_->ground.get());
  }
}

double World::time_s() const { return static_cast<double>(steps_) * def_.physics_dt_s; }

World::VehicleSlot* World::slot(VehicleId id) {
  if (id.index < 0 || id.index >= static_cast<int>(vehicles_.size())) return nullptr;
  VehicleSlot* s = vehicles_[id.index].get();
  return (s && s->alive && s->generation == id.generation) ? s : nullptr;
}
const World::VehicleSlot* World::slot(VehicleId id) const {
  return const_cast<World*>(this)->slot(id);
}
World::AvatarSlot* World::slot(AvatarId id) {
  if (id.index < 0 || id.index >= static_cast<int>(avatars_.size())) return nullptr;
  AvatarSlot* s = avatars_[id.index].get();
  return (s && s->alive && s->generation == id.generation) ? s : nullptr;
}
const World::AvatarSlot* World::slot(AvatarId id) const { return const_cast<World*>(this)->slot(id); }

// ---- vehicles ---------------------------------------------------------------------------

namespace {

std::string check_plant_def(const PlantDef& d) {
  if (!all_finite(d.body_half_extents_m) || d.body_half_extents_m.minCoeff() <= 0.0)
    return "plant_def.body_half_extents_m: must be > 0";
  if (!std::isfinite(d.arm_half_width_m) || d.arm_half_width_m <= 0.0)
    return "plant_def.arm_half_width_m: must be > 0 (got " + num(d.arm_half_width_m) + ")";
  if (d.ring_segments < 8 || d.ring_segments > 256)
    return "plant_def.ring_segments: must be in [8, 256] (got " + std::to_string(d.ring_segments) + ")";
  if (!std::isfinite(d.friction) || d.friction < 0.0) return "plant_def.friction: must be >= 0";
  if (!std::isfinite(d.restitution) || d.restitution < 0.0 || d.restitution > 1.0)
    return "plant_def.restitution: must be in [0, 1]";
  if (!std::isfinite(d.rotor_drag_Ns_per_m_radps) || d.rotor_drag_Ns_per_m_radps < 0.0)
    return "plant_def.rotor_drag_Ns_per_m_radps: must be >= 0";
  if (!std::isfinite(d.prop_radius_m) || d.prop_radius_m <= 0.0)
    return "plant_def.prop_radius_m: must be > 0";
  if (!std::isfinite(d.ground_effect_max_gain) || d.ground_effect_max_gain < 1.0)
    return "plant_def.ground_effect_max_gain: must be >= 1 (got " + num(d.ground_effect_max_gain) + ")";
  return "";
}

// physics steps per control tick, or 0 if not an integer
int steps_per_tick(double control_rate_Hz, double dt_s) {
  if (!std::isfinite(control_rate_Hz) || control_rate_Hz <= 0.0) return 0;
  const double n = 1.0 / (control_rate_Hz * dt_s);
  const double r = std::round(n);
  if (r < 1.0 || std::abs(n - r) > 1e-9 * r) return 0;
  return static_cast<int>(r);
}

}  // namespace

Result<VehicleId> World::add_vehicle(const VehicleDef& def) {
  const std::string where = "add_vehicle('" + def.name + "'): ";
  auto fail = [&](const std::string& msg) { return Result<VehicleId>::failure(where + msg); };

  // validation
  if (def.name.empty()) return fail("name: must not be empty");
  if (vehicle_by_name(def.name)) return fail("name: a vehicle with this name exists already");
  if (std::string e = validate_vehicle_params(def.nominal); !e.empty()) return fail("nominal: " + e);
  const VehicleParams plant_params = def.plant ? *def.plant : def.nominal;
  if (def.plant) {
    if (std::string e = validate_vehicle_params(plant_params); !e.empty()) return fail("plant: " + e);
  }
  if (plant_params.ring.sensors.size() != def.nominal.ring.sensors.size()) {
    return fail("plant.ring.sensors: the plant has " + std::to_string(plant_params.ring.sensors.size()) +
                " sensors but the nominal ring " + std::to_string(def.nominal.ring.sensors.size()));
  }
  const int spt = steps_per_tick(def.nominal.control_rate_Hz, def_.physics_dt_s);
  if (spt == 0) {
    return fail("nominal.control_rate_Hz: " + num(def.nominal.control_rate_Hz) +
                " Hz is not the physics rate " + num(1.0 / def_.physics_dt_s) +
                " Hz divided by an integer (physics steps per control tick must be an integer)");
  }
  if (!all_finite(def.p_W_m)) return fail("p_W_m: must be finite");
  if (!is_rotation(def.R_WB)) return fail("R_WB: must be a rotation matrix");
  if (!all_finite(def.v_W_mps)) return fail("v_W_mps: must be finite");
  if (!all_finite(def.omega_B_radps)) return fail("omega_B_radps: must be finite");
  if (std::string e = validate_trajectory_spec(def.trajectory); !e.empty()) return fail("trajectory: " + e);
  if (std::string e = check_plant_def(def.plant_def); !e.empty()) return fail(e);
  MocapParams mocap_p = def.sensors.mocap;
  ImuParams imu_p = def.sensors.imu;
  StateEstimatorParams est_p = def.sensors.estimator;
  const double t_now = time_s();
  const double g = def_.gravity_W_mps2.norm();
  if (def.sensors.mode == SensorMode::Simulated) {
    mocap_p.noise_enabled = mocap_p.noise_enabled && def.sensors.noise;
    mocap_p.start_time_s = t_now;
    imu_p.noise_enabled = imu_p.noise_enabled && def.sensors.noise;
    imu_p.start_time_s = t_now;
    if (g > 0.0) imu_p.gravity_mps2 = g;  // specific force is computed from the true gravity
    est_p.mode = EstimatorMode::Filter;
    if (std::string e = validate_mocap_params(mocap_p); !e.empty()) return fail("sensors." + e);
    if (std::string e = validate_imu_params(imu_p); !e.empty()) return fail("sensors." + e);
  } else {
    est_p.mode = EstimatorMode::PassThrough;
  }
  if (std::string e = validate_state_estimator_params(est_p); !e.empty()) return fail("sensors." + e);
  if (def.airframe_drag) {
    if (std::string e = validate_drag_params(def.drag); !e.empty()) return fail(e);
  }
  for (size_t i = 0; i < def.disturbances.size(); ++i) {
    if (std::string e = validate_disturbance(def.disturbances[i]); !e.empty()) {
      return fail("disturbances[" + std::to_string(i) + "]: " + e);
    }
  }

  // slot
  int index = -1;
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    if (!vehicles_[i]->alive) {
      index = static_cast<int>(i);
      break;
    }
  }
  if (index < 0) {
    vehicles_.push_back(std::make_unique<VehicleSlot>());
    index = static_cast<int>(vehicles_.size()) - 1;
  }
  VehicleSlot& s = *vehicles_[index];
  const uint32_t generation = s.generation + 1;
  s = VehicleSlot{};
  s.generation = generation;
  s.def = def;
  s.steps_per_tick = spt;
  s.control_dt_s = spt * def_.physics_dt_s;
  s.first_step = steps_;
  s.armed = def.armed;

  const uint64_t key = stable_hash(def.name);
  s.plant = std::make_unique<VehiclePlant>(vehicle_model_for(plant_params), def.plant_def, def.p_W_m, def.R_WB, def.v_W_mps,
                                           def.omega_B_radps, std::max(g, 1e-9), def_.physics_dt_s,
                                           impl_->shapes.get(plant_params, def.plant_def));
  btRigidBody* body = s.plant->body();
  s.body = body;
  body->setUserIndex(kEntityVehicle);
  body->setUserIndex2(index);
  impl_->world.addRigidBody(body, kGroupVehicle, kMaskVehicle);

  s.ring_model = std::make_unique<RingContactModel>(plant_params.ring);
  s.ring_sensor = std::make_unique<RingSensor>(plant_params.ring);
  s.estimator = std::make_unique<StateEstimator>(est_p);
  if (def.sensors.mode == SensorMode::Simulated) {
    s.mocap = std::make_unique<MotionCapture>(mocap_p, derive_seed(def_.seed, stream::kMotionCapture, key));
    s.imu = std::make_unique<Imu>(imu_p, derive_seed(def_.seed, stream::kImu, key));
  }
  const WindParams& wp = def_.wind;
  const bool still_air = wp.mean_W_mps.isZero(0.0) && wp.wind_speed_at_6m_mps == 0.0 && wp.gusts.empty();
  if (!still_air) s.wind = std::make_unique<Wind>(wp, derive_seed(def_.seed, stream::kWind, key), t_now);
  if (def.airframe_drag) s.drag = impl_->drag_params_for(def.drag);
  s.disturbances = def.disturbances;
  s.disturbances.reserve(std::max<size_t>(16, def.disturbances.size()));
  s.manual_cmd = s.plant->rotor_speed_radps();
  s.manual_enabled = true;

  // initial measurement: the estimator starts initialised at the true initial state (as
  // after an on-ground initialisation), so the stack can reset on it
  StateEstimate truth;
  truth.t_s = t_now;
  truth.p_W_m = def.p_W_m;
  truth.v_W_mps = def.v_W_mps;
  truth.R_WB = def.R_WB;
  truth.omega_B_radps = def.omega_B_radps;
  truth.pose_valid = true;
  s.estimator->start_at(truth);  // simulated sensors: filters at the known state; else pass-through

  // snapshot at t_now
  VehicleSnapshot& sn = s.snap;
  sn.id = s.id(index);
  sn.name = def.name;
  sn.t_s = t_now;
  sn.armed = def.armed;
  sn.control = def.control;
  sn.p_W_m = def.p_W_m;
  sn.v_W_mps = def.v_W_mps;
  sn.R_WB = def.R_WB;
  sn.omega_B_radps = def.omega_B_radps;
  s.n_sensors = static_cast<int>(plant_params.ring.sensors.size());
  sn.n_sensors = s.n_sensors;
  sn.rotor_speed_radps = s.plant->rotor_speed_radps();
  {
    const RotorWrench rw = s.plant->rotor_wrench(def.p_W_m, def.R_WB, def.v_W_mps, def.R_WB * def.omega_B_radps,
                                                 Vec3::Zero(), std::numeric_limits<double>::quiet_NaN());
    sn.thrust_applied_N = rw.thrust_N;
    sn.torque_applied_B_Nm = rw.torque_B_Nm;
  }
  Measurement& m = sn.measurement;
  write_state(s.estimator->estimate(t_now), m);
  m.n_sensors = sn.n_sensors;
  m.applied.valid = true;
  m.applied.thrust_N = sn.thrust_applied_N;
  m.applied.torque_B_Nm = sn.torque_applied_B_Nm;

  if (def.control == VehicleControl::Stack) {
    s.stack.emplace(vehicle_model_for(def.nominal));
    s.stack->set_armed(def.armed);
    s.stack->reset(m);
    s.stack->set_trajectory(def.trajectory, t_now);
    // until the first tick the motors keep their initial speeds
    sn.command.rotor_speed_radps = s.plant->rotor_speed_radps();
    sn.command.thrust_N = sn.thrust_applied_N;
    sn.command.torque_B_Nm = sn.torque_applied_B_Nm;
    sn.command.motors_enabled = true;
  } else {
    sn.command.rotor_speed_radps = s.manual_cmd;
    sn.command.motors_enabled = true;
  }
  s.motor_cmd_radps = sn.command.rotor_speed_radps;
  s.motors_enabled = sn.command.motors_enabled;
  s.rotor_speed_after_radps = sn.rotor_speed_radps;
  s.alive = true;
  ++n_vehicles_;
  reserve_pairs();
  return s.id(index);
}

bool World::remove_vehicle(VehicleId id) {
  VehicleSlot* s = slot(id);
  if (!s) return false;
  impl_->world.removeRigidBody(s->plant->body());
  if (s->ahead_step == steps_) --n_ahead_;  // its pre-update done ahead goes with it
  const uint32_t gen = s->generation;
  *s = VehicleSlot{};
  s->generation = gen;  // the next occupant increments it
  s->alive = false;
  --n_vehicles_;
  // drop queued commands for it
  std::erase_if(queue_, [&](const QueuedCommand& q) { return q.vehicle == id && q.kind != QueuedCommand::Kind::Act; });
  return true;
}

// ---- avatars ----------------------------------------------------------------------------

Result<AvatarId> World::add_avatar(const AvatarDef& def) {
  const std::string where = "add_avatar('" + def.name + "'): ";
  auto fail = [&](const std::string& msg) { return Result<AvatarId>::failure(where + msg); };
  if (def.name.empty()) return fail("name: must not be empty");
  if (avatar_by_name(def.name)) return fail("name: an avatar with this name exists already");
  struct Pos {
    const char* name;
    double v;
  };
  const Pos positive[] = {{"hand_radius_m", def.hand_radius_m},
                          {"hand_mass_kg", def.hand_mass_kg},
                          {"stiffness_Npm", def.stiffness_Npm},
                          {"max_force_N", def.max_force_N},
                          {"max_hand_speed_mps", def.max_hand_speed_mps},
                          {"standoff_m", def.standoff_m},
                          {"approach_timeout_s", def.approach_timeout_s},
                          {"grip_stiffness_Npm", def.grip_stiffness_Npm},
                          {"contact_stiffness_Npm", def.contact_stiffness_Npm},
                          {"body_height_m", def.body_height_m},
                          {"body_radius_m", def.body_radius_m}};
  for (const Pos& p : positive) {
    if (!std::isfinite(p.v) || p.v <= 0.0) return fail(std::string(p.name) + ": must be > 0 (got " + num(p.v) + ")");
  }
  const Pos nonneg[] = {{"hand_friction", def.hand_friction},
                        {"damping_ratio", def.damping_ratio},
                        {"grip_damping_ratio", def.grip_damping_ratio},
                        {"contact_damping_Nspm", def.contact_damping_Nspm}};
  for (const Pos& p : nonneg) {
    if (!std::isfinite(p.v) || p.v < 0.0) return fail(std::string(p.name) + ": must be >= 0 (got " + num(p.v) + ")");
  }
  if (!std::isfinite(def.damping_Nspm)) return fail("damping_Nspm: must be finite (< 0: from damping_ratio)");
  if (!all_finite(def.home_W_m)) return fail("home_W_m: must be finite");
  if (!all_finite(def.body_W_m)) return fail("body_W_m: must be finite");

  int index = -1;
  for (size_t i = 0; i < avatars_.size(); ++i) {
    if (!avatars_[i]->alive) {
      index = static_cast<int>(i);
      break;
    }
  }
  if (index < 0) {
    avatars_.push_back(std::make_unique<AvatarSlot>());
    index = static_cast<int>(avatars_.size()) - 1;
  }
  AvatarSlot& a = *avatars_[index];
  const uint32_t generation = a.generation + 1;
  a = AvatarSlot{};
  a.generation = generation;
  a.def = def;
  a.avatar = std::make_unique<Avatar>(def, def_.physics_dt_s);
  a.script.reserve(64);
  btRigidBody* hand = a.avatar->hand();
  hand->setUserIndex(kEntityHand);
  hand->setUserIndex2(index);
  impl_->world.addRigidBody(hand, kGroupHand, kMaskHand);
  hand->setGravity(btVector3(0.0, 0.0, 0.0));  // the arm carries the hand
  btCollisionObject* body = a.avatar->display_body();
  body->setUserIndex(kEntityNone);
  impl_->world.addCollisionObject(body, kGroupDisplay, 0);
  a.alive = true;
  ++n_avatars_;

  AvatarSnapshot& sn = a.snap;
  sn.id = AvatarId{index, generation};
  sn.name = def.name;
  sn.t_s = time_s();
  sn.hand_p_W_m = def.home_W_m;
  sn.hand_radius_m = def.hand_radius_m;
  sn.target_W_m = def.home_W_m;
  sn.body_W_m = def.body_W_m;
  sn.body_height_m = def.body_height_m;
  sn.body_radius_m = def.body_radius_m;
  reserve_pairs();
  return sn.id;
}

bool World::remove_avatar(AvatarId id) {
  AvatarSlot* a = slot(id);
  if (!a) return false;
  impl_->world.removeRigidBody(a->avatar->hand());
  impl_->world.removeCollisionObject(a->avatar->display_body());
  const uint32_t gen = a->generation;
  *a = AvatarSlot{};
  a->generation = gen;
  a->alive = false;
  --n_avatars_;
  std::erase_if(queue_, [&](const QueuedCommand& q) { return q.avatar == id; });
  return true;
}

// ---- commands ---------------------------------------------------------------------------

namespace {

bool needs_vehicle(AvatarActionKind k) {
  return k == AvatarActionKind::PushSensor || k == AvatarActionKind::PushAngle ||
         k == AvatarActionKind::Impact || k == AvatarActionKind::Pull;
}

}  // namespace

std::string World::act(AvatarId avatar, const AvatarAction& action) {
  const std::string where = "act: ";
  if (!slot(avatar)) return where + "unknown or removed avatar id " + std::to_string(avatar.index);
  if (!std::isfinite(action.start_s)) return where + "start_s: must be finite";
  if (needs_vehicle(action.kind) || (action.kind == AvatarActionKind::PushPoint && action.vehicle.valid())) {
    const VehicleSlot* v = slot(action.vehicle);
    if (!v) return where + to_string(action.kind) + ": unknown or removed vehicle id " + std::to_string(action.vehicle.index);
    if (action.kind == AvatarActionKind::PushSensor) {
      const int n = static_cast<int>(v->plant->params().ring.sensors.size());
      if (action.sensor < 1 || action.sensor > n) {
        return where + "sensor: must be in [1, " + std::to_string(n) + "] (got " + std::to_string(action.sensor) + ")";
      }
    }
  }
  if (action.kind == AvatarActionKind::PushPoint) {
    if (!all_finite(action.point_W_m)) return where + "point_W_m: must be finite";
    if (!all_finite(action.direction_W) || action.direction_W.norm() < 1e-9)
      return where + "direction_W: must be a finite nonzero vector";
    if (action.follow && !action.vehicle.valid()) return where + "follow: PushPoint needs a vehicle to follow";
  }
  if (!std::isfinite(action.angle_rad)) return where + "angle_rad: must be finite";
  if (!std::isfinite(action.force_N) || action.force_N < 0.0)
    return where + "force_N: must be >= 0 (got " + num(action.force_N) + ")";
  if (std::isnan(action.duration_s) || action.duration_s <= 0.0)
    return where + "duration_s: must be > 0 (infinity: until the next action) (got " + num(action.duration_s) + ")";
  if (action.kind == AvatarActionKind::Impact && (!std::isfinite(action.speed_mps) || action.speed_mps <= 0.0))
    return where + "speed_mps: must be > 0 (got " + num(action.speed_mps) + ")";
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::Act;
  q.avatar = avatar;
  q.action = action;
  if (action.kind == AvatarActionKind::PushPoint) q.action.direction_W = action.direction_W.normalized();
  queue_.push_back(std::move(q));
  return "";
}

std::string World::clear_actions(AvatarId avatar) {
  if (!slot(avatar)) return "clear_actions: unknown or removed avatar id " + std::to_string(avatar.index);
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::ClearActions;
  q.avatar = avatar;
  queue_.push_back(std::move(q));
  return "";
}

std::string World::set_trajectory(VehicleId id, const TrajectorySpec& spec) {
  const VehicleSlot* s = slot(id);
  if (!s) return "set_trajectory: unknown or removed vehicle id " + std::to_string(id.index);
  if (!s->stack) return "set_trajectory: vehicle '" + s->def.name + "' is manually controlled";
  if (std::string e = validate_trajectory_spec(spec); !e.empty()) return "set_trajectory: " + e;
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::Trajectory;
  q.vehicle = id;
  q.trajectory = spec;
  queue_.push_back(std::move(q));
  return "";
}

std::string World::set_params(VehicleId id, const VehicleParams& nominal) {
  const VehicleSlot* s = slot(id);
  if (!s) return "set_params: unknown or removed vehicle id " + std::to_string(id.index);
  if (std::string e = validate_vehicle_params(nominal); !e.empty()) return "set_params: " + e;
  if (nominal.ring.sensors.size() != s->plant->params().ring.sensors.size())
    return "set_params: ring.sensors: the plant has " + std::to_string(s->plant->params().ring.sensors.size()) + " sensors";
  if (steps_per_tick(nominal.control_rate_Hz, def_.physics_dt_s) == 0)
    return "set_params: control_rate_Hz: " + num(nominal.control_rate_Hz) +
           " Hz is not the physics rate divided by an integer";
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::Params;
  q.vehicle = id;
  q.params = std::make_unique<VehicleParams>(nominal);
  queue_.push_back(std::move(q));
  return "";
}

std::string World::set_armed(VehicleId id, bool armed) {
  if (!slot(id)) return "set_armed: unknown or removed vehicle id " + std::to_string(id.index);
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::Armed;
  q.vehicle = id;
  q.flag = armed;
  queue_.push_back(std::move(q));
  return "";
}

std::string World::add_disturbance(VehicleId id, const Disturbance& d) {
  if (!slot(id)) return "add_disturbance: unknown or removed vehicle id " + std::to_string(id.index);
  if (std::string e = validate_disturbance(d); !e.empty()) return "add_disturbance: " + e;
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::AddDisturbance;
  q.vehicle = id;
  q.disturbance = d;
  queue_.push_back(std::move(q));
  return "";
}

std::string World::clear_disturbances(VehicleId id) {
  if (!slot(id)) return "clear_disturbances: unknown or removed vehicle id " + std::to_string(id.index);
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::ClearDisturbances;
  q.vehicle = id;
  queue_.push_back(std::move(q));
  return "";
}

std::string World::add_button_override(VehicleId id, uint32_t mask, double from_s, double to_s, uint8_t level) {
  VehicleSlot* s = slot(id);
  if (!s) return "add_button_override: unknown or removed vehicle id " + std::to_string(id.index);
  const int n = static_cast<int>(s->plant->params().ring.sensors.size());
  const uint32_t valid = n >= 32 ? ~0u : (1u << n) - 1u;
  if (mask == 0 || (mask & ~valid) != 0)
    return "add_button_override: mask must name sensors 1.." + std::to_string(n) + " (got 0x" + [&] {
      char buf[16];
      std::snprintf(buf, sizeof buf, "%x", mask);
      return std::string(buf);
    }() + ")";
  if (!std::isfinite(from_s) || std::isnan(to_s) || !(to_s > from_s))
    return "add_button_override: need a finite from_s before to_s (got " + num(from_s) + ", " + num(to_s) + ")";
  if (level < 1) return "add_button_override: level must be >= 1";
  s->button_overrides.push_back({from_s, to_s, mask, level});
  return "";
}

std::string World::clear_button_overrides(VehicleId id) {
  VehicleSlot* s = slot(id);
  if (!s) return "clear_button_overrides: unknown or removed vehicle id " + std::to_string(id.index);
  s->button_overrides.clear();
  return "";
}

std::string World::set_manual_rotor_speeds(VehicleId id, const std::array<double, kNumRotors>& omega,
                                           bool motors_enabled) {
  const VehicleSlot* s = slot(id);
  if (!s) return "set_manual_rotor_speeds: unknown or removed vehicle id " + std::to_string(id.index);
  if (s->stack) return "set_manual_rotor_speeds: vehicle '" + s->def.name + "' is stack-controlled";
  for (int i = 0; i < kNumRotors; ++i) {
    if (!std::isfinite(omega[i]) || omega[i] < 0.0)
      return "set_manual_rotor_speeds: omega_radps[" + std::to_string(i) + "]: must be >= 0 (got " + num(omega[i]) + ")";
  }
  QueuedCommand q;
  q.kind = QueuedCommand::Kind::Manual;
  q.vehicle = id;
  q.rotor = omega;
  q.flag = motors_enabled;
  queue_.push_back(std::move(q));
  return "";
}

void World::apply_queued_commands() {
  // (queued commands, in call order) => stacks, scripts, disturbances
  const double t = time_s();
  for (QueuedCommand& q : queue_) {
    if (VehicleSlot* v = slot(q.vehicle)) undo_ahead(*v);  // any change to a vehicle: its pre-update anew
    switch (q.kind) {
      case QueuedCommand::Kind::Act: {
        AvatarSlot* a = slot(q.avatar);
        if (!a) break;
        auto it = std::upper_bound(a->script.begin(), a->script.end(), q.action.start_s,
                                   [](double t0, const AvatarAction& x) { return t0 < x.start_s; });
        a->script.insert(it, q.action);
        break;
      }
      case QueuedCommand::Kind::ClearActions: {
        if (AvatarSlot* a = slot(q.avatar)) a->script.clear();
        break;
      }
      case QueuedCommand::Kind::Trajectory: {
        VehicleSlot* s = slot(q.vehicle);
        if (s && s->stack) {
          s->stack->set_trajectory(q.trajectory, t);
          s->def.trajectory = q.trajectory;
        }
        break;
      }
      case QueuedCommand::Kind::Params: {
        VehicleSlot* s = slot(q.vehicle);
        if (s && q.params) {
          s->def.nominal = *q.params;
          if (s->stack) s->stack->set_model(vehicle_model_for(*q.params));
          s->steps_per_tick = steps_per_tick(q.params->control_rate_Hz, def_.physics_dt_s);
          s->control_dt_s = s->steps_per_tick * def_.physics_dt_s;
          s->first_step = steps_;  // control ticks restart from now
        }
        break;
      }
      case QueuedCommand::Kind::Armed: {
        VehicleSlot* s = slot(q.vehicle);
        if (s) {
          s->armed = q.flag;
          if (s->stack) s->stack->set_armed(q.flag);
        }
        break;
      }
      case QueuedCommand::Kind::AddDisturbance: {
        if (VehicleSlot* s = slot(q.vehicle)) s->disturbances.push_back(q.disturbance);
        break;
      }
      case QueuedCommand::Kind::ClearDisturbances: {
        if (VehicleSlot* s = slot(q.vehicle)) s->disturbances.clear();
        break;
      }
      case QueuedCommand::Kind::Manual: {
        if (VehicleSlot* s = slot(q.vehicle)) {
          s->manual_cmd = q.rotor;
          s->manual_enabled = q.flag;
        }
        break;
      }
    }
  }
  queue_.clear();
}

// ---- step -------------------------------------------------------------------------------

void World::step() {
  profile_step_ = profile_every_ > 0 && steps_ % profile_every_ == 0;
  const Clock::time_point t0 = profile_step_ ? Clock::now() : Clock::time_point{};
  pre_update();
  const Clock::time_point t1 = profile_step_ ? Clock::now() : Clock::time_point{};
  // (forces applied above) => one Bullet step of exactly dt (maxSubSteps = 0)
  impl_->world.stepSimulation(def_.physics_dt_s, 0);
  ++steps_;
  if (profile_step_) {
    profile_[WorldStage::PreUpdate] += ns_between(t0, t1);
    profile_[WorldStage::Physics] += ns_between(t1, Clock::now());
  }
  post_update();
  if (profile_every_ > 0) {
    ++profile_.steps;
    if (profile_step_) {
      ++profile_.sampled_steps;
      for (WorkerProfile& wp : worker_profiles_) {  // merge the workers' per-vehicle sums
        for (int k = 0; k < kWorldStageCount; ++k) profile_.ns[k] += wp.ns[k];
        profile_.stack.add(wp.stack);
        wp = WorkerProfile{};
      }
    }
  }
  profile_step_ = false;
}

void World::set_vehicle_observer(VehicleObserver fn, void* ctx) {
  observer_ = fn;
  observer_ctx_ = fn ? ctx : nullptr;
}

void World::set_profiling(int sample_every) {
  profile_every_ = std::max(0, sample_every);
  profile_ = WorldProfile{};
}

int World::threads() const { return impl_->pool.size(); }

void World::step_for(double seconds) {
  if (!std::isfinite(seconds) || seconds <= 0.0) return;
  const int64_t n = std::llround(seconds / def_.physics_dt_s);
  for (int64_t i = 0; i < n; ++i) step();
}

std::shared_ptr<const VehicleModel> World::vehicle_model_for(const VehicleParams& params) {
  return shared_copy(
      vehicle_models_, [&params](const VehicleModel& m) { return m.params == params; },
      [&params] { return std::make_shared<const VehicleModel>(params); });
}

int World::vehicle_model_count() const {
  return static_cast<int>(std::count_if(vehicle_models_.begin(), vehicle_models_.end(),
                                        [](const std::shared_ptr<const VehicleModel>& m) { return m.use_count() > 1; }));
}

void World::push_event(const WorldEvent& e) {
  if (static_cast<int64_t>(events_.size()) >= def_.event_capacity) {
    ++events_dropped_;
    return;
  }
  events_.push_back(e);
}

namespace {

AvatarVehicleView view_of(const VehiclePlant& plant) {
  AvatarVehicleView v;
  v.present = true;
  v.p_W_m = plant.p_W_m();
  v.R_WB = plant.R_WB();
  v.v_W_mps = plant.v_W_mps();
  v.omega_W_radps = plant.omega_W_radps();
  return v;
}

}  // namespace

void World::pre_update() {
  // (queued commands, scripts, motor commands, disturbances) => forces on the Bullet bodies
  apply_queued_commands();  // undoes the ahead pre-update of each vehicle it changes
  const double t = time_s();

  // vehicles: pre-step state, accumulators (per vehicle, on the pool); without avatars
  // nothing runs between that and the forces, so both are one pass per vehicle, and it
  // already ran at the end of the last post-update for the vehicles with ahead_step set
  const size_t n_slots = vehicles_.size();
  if (n_avatars_ == 0) {
    ahead_used_ += n_ahead_;
    if (n_ahead_ == n_vehicles_) return;  // every vehicle's pre-update is done
    impl_->pool.run(static_cast<int>(n_slots), &World::pre_update_vehicles, this, false);
    return;
  }
  if (n_ahead_ > 0) {  // an avatar came in since: its grip forces go before the rotors'
    for (auto& sp : vehicles_) {
      if (sp->alive) undo_ahead(*sp);
    }
  }
  impl_->pool.run(static_cast<int>(n_slots), &World::pre_update_vehicles_state, this, false);

  // avatars: start due actions, arm and grip forces
  for (size_t ai = 0; ai < avatars_.size(); ++ai) {
    AvatarSlot& a = *avatars_[ai];
    if (!a.alive) continue;
    size_t n_due = 0;
    while (n_due < a.script.size() && a.script[n_due].start_s <= t + 1e-12) ++n_due;
    for (size_t k = 0; k < n_due; ++k) {
      const AvatarAction& act = a.script[k];
      AvatarContactSpec spec;
      const VehicleSlot* v = slot(act.vehicle);
      if (act.kind == AvatarActionKind::PushSensor && v) {
        const SensorParams& sp = v->plant->params().ring.sensors[act.sensor - 1];
        Vec3 dir(sp.position_B_m.x(), sp.position_B_m.y(), 0.0);
        Vec3 n(sp.normal_B.x(), sp.normal_B.y(), 0.0);
        dir = dir.norm() > 1e-12 ? Vec3(dir.normalized()) : Vec3(-n.normalized());
        spec.c = dir * v->plant->params().ring.radius_m;
        spec.d = n.norm() > 1e-12 ? Vec3(n.normalized()) : Vec3(-dir);
        spec.surface_offset_m = v->plant->params().ring.tube_radius_m;
      } else if (act.kind == AvatarActionKind::PushPoint) {
        if (v && act.follow) {
          const Mat3 R = v->plant->R_WB();
          spec.c = R.transpose() * (act.point_W_m - v->plant->p_W_m());
          spec.d = R.transpose() * act.direction_W;
        } else {
          spec.vehicle_relative = false;
          spec.c = act.point_W_m;
          spec.d = act.direction_W;
        }
        spec.surface_offset_m = 0.0;
      } else if (v) {
        const Vec3 u(std::cos(act.angle_rad), std::sin(act.angle_rad), 0.0);
        spec.c = u * v->plant->params().ring.radius_m;
        spec.d = -u;
        spec.surface_offset_m = v->plant->params().ring.tube_radius_m;
      }
      if (v && spec.vehicle_relative) {
        spec.clearance_radius_m = v->plant->params().ring.radius_m + v->plant->params().ring.tube_radius_m;
      }
      // the vehicle the hand works on (Release/Retreat keep it: Release backs off from it;
      // a PushPoint without follow is a fixed point in W, but its contacts still count)
      if (act.kind != AvatarActionKind::Release && act.kind != AvatarActionKind::Retreat) {
        a.target = act.vehicle;
      }
      a.avatar->start(act, spec, t);
    }
    if (n_due > 0) a.script.erase(a.script.begin(), a.script.begin() + static_cast<std::ptrdiff_t>(n_due));

    AvatarVehicleView view;
    VehicleSlot* target = slot(a.target);
    if (target) view = view_of(*target->plant);
    const GripForce grip = a.avatar->pre_step(t, view);
    if (grip.active && target) {
      // the grip acts on the ring: a known interaction force, applied before the step
      VehicleSlot& s = *target;
      const Vec3 r_W = grip.point_W_m - s.p0;
      s.plant->body()->applyForce(to_bt(grip.F_on_vehicle_W_N), to_bt(r_W));
      const Vec3 tau_B = s.R0.transpose() * r_W.cross(grip.F_on_vehicle_W_N);
      s.F_known_W += grip.F_on_vehicle_W_N;
      s.tau_known_B += tau_B;
      s.F_int_W += grip.F_on_vehicle_W_N;
      s.tau_int_B += tau_B;
      s.ring_model->add_contact(s.R0.transpose() * grip.F_on_vehicle_W_N, s.ring_load);
      s.ring_load_zero = false;
      VehicleSnapshot& sn = s.snap;
      if (!snapshot_step(steps_ + 1)) {
        // listed in snapshots only
      } else if (sn.n_contacts < kMaxContactsPerVehicle) {
        VehicleContact& c = sn.contacts[sn.n_contacts++];
        c.partner = ContactPartner{ContactPartnerKind::Avatar, VehicleId{}, a.snap.id};
        c.on_ring = true;
        c.grip = true;
        c.child = -1;
        c.point_W_m = grip.point_W_m;
        c.point_B_m = s.R0.transpose() * r_W;
        c.force_W_N = grip.F_on_vehicle_W_N;
      } else {
        ++sn.contacts_not_listed;
      }
      if (s.n_partners < kMaxContactPartners) {
        s.partners[s.n_partners++] = ContactPartner{ContactPartnerKind::Avatar, VehicleId{}, a.snap.id};
      }
    }
  }

  // vehicles: motors, rotor forces, disturbances, drag (per vehicle, on the pool)
  impl_->pool.run(static_cast<int>(n_slots), &World::pre_update_vehicles_forces, this, false);
}

void World::pre_step_state(VehicleSlot& s) {
  // (a vehicle) => its pre-step pose and velocity, accumulators cleared
  s.p0 = s.plant->p_W_m();
  s.R0 = s.plant->R_WB();
  s.v0 = s.plant->v_W_mps();
  s.w0_W = s.plant->omega_W_radps();
  s.F_known_W.setZero();
  s.tau_known_B.setZero();
  s.F_int_W.setZero();
  s.tau_int_B.setZero();
  s.F_contact_W.setZero();
  s.tau_contact_W.setZero();
  if (!s.ring_load_zero) {
    s.ring_load = RingLoad{};
    s.ring_load_zero = true;
  }
  s.n_ring_F = 0;
  s.ring_eager = false;
}

void World::clear_contacts(VehicleSlot& s, int64_t post_step) const {
  // (a vehicle) => no contact partners for the post-update at step count post_step yet,
  // nor contacts listed in its snapshot when that is a snapshot step (only those list them)
  if (snapshot_step(post_step)) {
    s.snap.n_contacts = 0;
    s.snap.contacts_not_listed = 0;
  }
  s.n_partners = 0;
  s.contacts_step = post_step;
}

void World::pre_step_ahead(VehicleSlot& s, double t) {
  // (a vehicle after its post-update at time t) => the next step's pre-update done now,
  // while its slot, plant and body are in cache (the same computation on the same state
  // as pre_update would do; undone by undo_ahead if a command for it comes first)
  pre_step_state(s);
  pre_step_forces(s, t);
  s.ahead_step = steps_;
}

void World::undo_ahead(VehicleSlot& s) {
  // (a vehicle whose pre-update ran ahead) => as if it had not: the body's force
  // accumulators zero again (as Bullet leaves them after a step) and the motors at the
  // speeds they had after the step; pre_update then does it the normal way
  if (s.ahead_step != steps_) return;
  s.body->clearForces();
  s.plant->set_rotor_speed_radps(s.rotor_speed_after_radps);
  s.ahead_step = -1;
  --n_ahead_;
  ++ahead_undone_;
}

void World::pre_step_forces(VehicleSlot& s, double t) const {
  // (a vehicle, its command) => motor speeds; rotor, disturbance and drag forces applied
  // to its own Bullet body (no other body is touched)
  const double dt = def_.physics_dt_s;
  const double ground_z = def_.ground ? 0.0 : std::numeric_limits<double>::quiet_NaN();
  // motors: (command) => ω through the first-order lag
  if (s.stack) {
    s.plant->step_motors(s.motor_cmd_radps, s.motors_enabled);
  } else {
    s.plant->step_motors(s.manual_cmd, s.manual_enabled);
  }
  Vec3 wind = Vec3::Zero();
  if (s.wind) {
    wind = s.wind->step(dt);
    s.wind_W_mps = wind;
  }
  s.rotor = s.plant->rotor_wrench(s.p0, s.R0, s.v0, s.w0_W, wind, ground_z);
  Vec3 F_W = s.R0.col(2) * s.rotor.thrust_N + s.rotor.extra_force_W_N;
  Vec3 tau_B = s.rotor.torque_B_Nm + s.rotor.extra_torque_B_Nm;
  s.F_known_W += s.rotor.extra_force_W_N;
  s.tau_known_B += s.rotor.extra_torque_B_Nm;
  // disturbances: force at a point (+ free torque)
  for (const Disturbance& d : s.disturbances) {
    const DisturbanceWrench dist = disturbance_wrench(d, t, s.R0);
    if (!dist.active) continue;
    F_W += dist.F_W_N;
    tau_B += dist.torque_about_com_B_Nm;
    s.F_known_W += dist.F_W_N;
    s.tau_known_B += dist.torque_about_com_B_Nm;
  }
  if (s.drag) {
    const DragWrench dw = aerodynamic_drag(*s.drag, wind, s.v0, s.R0, s.R0.transpose() * s.w0_W);
    F_W += dw.F_W_N;
    tau_B += dw.tau_B_Nm;
    s.F_known_W += dw.F_W_N;
    s.tau_known_B += dw.tau_B_Nm;
  }
  btRigidBody* body = s.plant->body();
  body->applyCentralForce(to_bt(F_W));
  body->applyTorque(to_bt(s.R0 * tau_B));
}

void World::pre_update_slots(int begin, int end, bool state, bool forces) {
  // (slots [begin, end)) => pre-step state and/or forces, one vehicle at a time, with the
  // cache hints for the vehicles coming up (a slot two ahead, its parts one ahead; past
  // `end` too: the pool hands this thread the next chunk of its range next)
  const double t = time_s();
  const int n = static_cast<int>(vehicles_.size());
  for (int vi = begin; vi < end; ++vi) {
    if (vi + 2 < n) prefetch_vehicle_slot(*vehicles_[static_cast<size_t>(vi + 2)], false);
    if (vi + 1 < n) prefetch_vehicle_parts(*vehicles_[static_cast<size_t>(vi + 1)], false);
    VehicleSlot& s = *vehicles_[static_cast<size_t>(vi)];
    if (!s.alive || s.ahead_step == steps_) continue;
    if (state) {
      pre_step_state(s);
      clear_contacts(s, steps_ + 1);  // grips (pre_update) and manifolds (post_update) add to them
    }
    if (forces) pre_step_forces(s, t);
  }
}

// the pre-update passes as pool tasks: state, forces, or both (no avatar grip between them)
void World::pre_update_vehicles_state(void* world, int begin, int end, int /*worker*/) {
  static_cast<World*>(world)->pre_update_slots(begin, end, true, false);
}

void World::pre_update_vehicles_forces(void* world, int begin, int end, int /*worker*/) {
  static_cast<World*>(world)->pre_update_slots(begin, end, false, true);
}

void World::pre_update_vehicles(void* world, int begin, int end, int /*worker*/) {
  static_cast<World*>(world)->pre_update_slots(begin, end, true, true);
}

void World::post_update() {
  // (Bullet state after the step, manifolds) => contacts, ring, truth, sensors, stacks
  const double t = time_s();
  const double dt = def_.physics_dt_s;
  snapshot_now_ = snapshot_step(steps_);
  const Clock::time_point t_contacts = profile_step_ ? Clock::now() : Clock::time_point{};

  for (auto& ap : avatars_) {
    if (!ap->alive) continue;
    ap->contact_on_hand_W.setZero();
    ap->touching_target = false;
    ap->touching_any = false;
  }

  // 1. contacts: force on body A = (n λ_n + t1 λ_1 + t2 λ_2) / dt at the manifold point
  btCollisionDispatcher& disp = impl_->dispatcher;
  const int n_manifolds = disp.getNumManifolds();
  for (int mi = 0; mi < n_manifolds; ++mi) {
    const btPersistentManifold* man = disp.getManifoldByIndexInternal(mi);
    const int n_pts = man->getNumContacts();
    if (n_pts == 0) continue;
    const btCollisionObject* obj[2] = {man->getBody0(), man->getBody1()};
    int kind[2], index[2];
    ContactPartner who[2];
    for (int k = 0; k < 2; ++k) {
      kind[k] = obj[k]->getUserIndex();
      index[k] = obj[k]->getUserIndex2();
      who[k] = ContactPartner{};
      if (kind[k] == kEntityVehicle) {
        who[k].kind = ContactPartnerKind::Vehicle;
        who[k].vehicle = VehicleId{index[k], vehicles_[index[k]]->generation};
      } else if (kind[k] == kEntityHand) {
        who[k].kind = ContactPartnerKind::Avatar;
        who[k].avatar = AvatarId{index[k], avatars_[index[k]]->generation};
      } else {
        who[k].kind = ContactPartnerKind::Ground;
      }
    }
    for (int j = 0; j < n_pts; ++j) {
      const btManifoldPoint& pt = man->getContactPoint(j);
      const double ln = pt.getAppliedImpulse();
      const double l1 = pt.m_appliedImpulseLateral1;
      const double l2 = pt.m_appliedImpulseLateral2;
      if (ln == 0.0 && l1 == 0.0 && l2 == 0.0) continue;  // no force this step
      const Vec3 F_A = (to_eigen(pt.m_normalWorldOnB) * ln + to_eigen(pt.m_lateralFrictionDir1) * l1 +
                        to_eigen(pt.m_lateralFrictionDir2) * l2) / dt;
      for (int k = 0; k < 2; ++k) {
        const Vec3 F = k == 0 ? F_A : Vec3(-F_A);
        const Vec3 point = to_eigen(k == 0 ? pt.getPositionWorldOnA() : pt.getPositionWorldOnB());
        const int child = k == 0 ? pt.m_index0 : pt.m_index1;
        const ContactPartner& other = who[1 - k];
        if (kind[k] == kEntityVehicle) {
          VehicleSlot& s = *vehicles_[index[k]];
          if (s.contacts_step != steps_) clear_contacts(s, steps_);  // the previous step's
          const Vec3 r_W = point - s.p0;
          const Vec3 tau_W = r_W.cross(F);
          s.F_contact_W += F;
          s.tau_contact_W += tau_W;
          const bool on_ring = s.plant->is_ring_child(child);
          if (on_ring) {
            const Vec3 F_B = s.R0.transpose() * F;
            if (!s.ring_eager && s.n_ring_F == kRingContactBuffer) {
              for (int q = 0; q < s.n_ring_F; ++q) s.ring_model->add_contact(s.ring_F_B[q], s.ring_load);
              s.ring_load_zero = false;
              s.n_ring_F = 0;
              s.ring_eager = true;
            }
            if (s.ring_eager) {
              s.ring_model->add_contact(F_B, s.ring_load);
              s.ring_load_zero = false;
            } else {
              s.ring_F_B[s.n_ring_F++] = F_B;
            }
          }
          if (other.kind == ContactPartnerKind::Avatar) {
            s.F_int_W += F;
            s.tau_int_B += s.R0.transpose() * tau_W;
          }
          VehicleSnapshot& sn = s.snap;
          if (!snapshot_now_) {
            // listed in snapshots only
          } else if (sn.n_contacts < kMaxContactsPerVehicle) {
            VehicleContact& c = sn.contacts[sn.n_contacts++];
            c.partner = other;
            c.on_ring = on_ring;
            c.grip = false;
            c.child = child;
            c.point_W_m = point;
            c.point_B_m = s.R0.transpose() * r_W;
            c.force_W_N = F;
          } else {
            ++sn.contacts_not_listed;
          }
          bool known = false;
          for (int p = 0; p < s.n_partners; ++p) known = known || s.partners[p] == other;
          if (!known && s.n_partners < kMaxContactPartners) s.partners[s.n_partners++] = other;
        } else if (kind[k] == kEntityHand) {
          AvatarSlot& a = *avatars_[index[k]];
          a.contact_on_hand_W += F;
          a.touching_any = true;
          if (other.kind == ContactPartnerKind::Vehicle && other.vehicle == a.target) a.touching_target = true;
        }
      }
    }
  }

  // 2. vehicles (parallel, each slot on one thread): truth, ring, sensors, stack
  const Clock::time_point t_vehicles = profile_step_ ? Clock::now() : Clock::time_point{};
  if (profile_step_) profile_[WorldStage::Contacts] += ns_between(t_contacts, t_vehicles);
  for (WorkerReport& r : worker_reports_) {
    r.events = false;
    r.ahead = 0;
  }
  ahead_now_ = n_avatars_ == 0 && (def_.pre_update_ahead == PreUpdateAhead::Always ||
                                   (def_.pre_update_ahead == PreUpdateAhead::WithThreads && impl_->pool.size() > 1));
  impl_->pool.run(static_cast<int>(vehicles_.size()), &World::post_update_vehicles, this);
  n_ahead_ = 0;
  for (const WorkerReport& r : worker_reports_) n_ahead_ += r.ahead;
  const Clock::time_point t_events = profile_step_ ? Clock::now() : Clock::time_point{};
  if (profile_step_) profile_[WorldStage::Vehicles] += ns_between(t_vehicles, t_events);

  // 2b. vehicle events, in slot order (as if the vehicles had been stepped one by one):
  // button changes, then contacts began, then contacts ended (skipped when no worker saw
  // a vehicle with any: the per-vehicle test below, done by the workers)
  bool any_events = false;
  for (const WorkerReport& r : worker_reports_) any_events = any_events || r.events;
  for (size_t vi = 0; any_events && vi < vehicles_.size(); ++vi) {
    VehicleSlot& s = *vehicles_[vi];
    if (!s.alive) continue;
    if (!s.has_events()) continue;  // nothing to report
    VehicleSnapshot& sn = s.snap;
    for (int i = 0; i < s.n_sensors; ++i) {
      if (!(s.buttons_changed >> i & 1u)) continue;
      WorldEvent e;
      e.kind = WorldEventKind::ButtonChanged;
      e.t_s = t;
      e.step = steps_;
      e.vehicle = sn.id;
      e.sensor = i + 1;
      e.active = s.readings[i].active;
      e.level = s.readings[i].level;
      push_event(e);
    }
    for (int p = 0; p < s.n_partners; ++p) {
      bool before = false;
      for (int q = 0; q < s.n_partners_prev; ++q) before = before || s.partners_prev[q] == s.partners[p];
      if (!before) {
        WorldEvent e;
        e.kind = WorldEventKind::ContactBegan;
        e.t_s = t;
        e.step = steps_;
        e.vehicle = sn.id;
        e.partner = s.partners[p];
        push_event(e);
      }
    }
    for (int q = 0; q < s.n_partners_prev; ++q) {
      bool now = false;
      for (int p = 0; p < s.n_partners; ++p) now = now || s.partners_prev[q] == s.partners[p];
      if (!now) {
        WorldEvent e;
        e.kind = WorldEventKind::ContactEnded;
        e.t_s = t;
        e.step = steps_;
        e.vehicle = sn.id;
        e.partner = s.partners_prev[q];
        push_event(e);
      }
    }
    std::copy_n(s.partners.begin(), s.n_partners, s.partners_prev.begin());  // the rest is never read
    s.n_partners_prev = s.n_partners;
  }

  // 3. avatars: contacts, snapshots, events
  for (size_t ai = 0; ai < avatars_.size(); ++ai) {
    AvatarSlot& a = *avatars_[ai];
    if (!a.alive) continue;
    Avatar& av = *a.avatar;
    av.post_step(t, a.contact_on_hand_W, a.touching_target, a.touching_any);
    for (int k = 0; k < av.n_events(); ++k) {
      const AvatarEvent& ae = av.event(k);
      WorldEvent e;
      e.kind = ae.kind == AvatarEventKind::ActionStarted    ? WorldEventKind::ActionStarted
               : ae.kind == AvatarEventKind::ActionFinished ? WorldEventKind::ActionFinished
                                                            : WorldEventKind::ActionInterrupted;
      e.t_s = t;
      e.step = steps_;
      e.avatar = a.snap.id;
      e.vehicle = a.target;
      e.action = ae.action;
      push_event(e);
    }
    av.clear_events();
    AvatarSnapshot& sn = a.snap;
    sn.t_s = t;
    sn.hand_p_W_m = av.hand_p_W_m();
    sn.hand_v_W_mps = av.hand_v_W_mps();
    sn.target_W_m = av.target_W_m();
    sn.arm_force_W_N = av.arm_force_W_N();
    sn.arm_force_capped = av.arm_force_capped();
    sn.phase = av.phase();
    sn.has_action = av.has_action();
    sn.action = av.action();
    sn.queued_actions = static_cast<int>(a.script.size());
    sn.in_contact = av.in_contact();
    sn.contact_force_W_N = -a.contact_on_hand_W;  // the hand's force on what it touches
    sn.gripping = av.gripping();
    sn.grip_force_W_N = av.grip_force_on_vehicle_W_N();
    sn.body_yaw_rad = av.body_yaw_rad();
  }
  if (profile_step_) profile_[WorldStage::Events] += ns_between(t_events, Clock::now());
}

void World::post_update_vehicles(void* world, int begin, int end, int worker) {
  // (slots [begin, end)) => their truth, ring readings, estimates, stack commands, and,
  // when ahead_now_, the next step's pre-update of each (its own body's forces)
  World& w = *static_cast<World*>(world);
  WorkerProfile* prof = w.profile_step_ ? &w.worker_profiles_[static_cast<size_t>(worker)] : nullptr;
  WorkerScratch& scratch = w.worker_scratch_[static_cast<size_t>(worker)];
  const double t = w.time_s();
  const int n = static_cast<int>(w.vehicles_.size());  // hints past `end`: see pre_update_slots
  bool events = false;  // for the events pass (WorkerReport)
  int ahead = 0;        // pre-updates of the next step done (WorkerReport)
  for (int vi = begin; vi < end; ++vi) {
    if (vi + 3 < n) w.prefetch_vehicle_slot(*w.vehicles_[static_cast<size_t>(vi + 3)], true);
    if (vi + 2 < n) w.prefetch_vehicle_parts(*w.vehicles_[static_cast<size_t>(vi + 2)], true, w.steps_, w.ahead_now_);
    if (vi + 1 < n) prefetch_vehicle_deep(*w.vehicles_[static_cast<size_t>(vi + 1)], w.steps_, t);
    VehicleSlot& s = *w.vehicles_[static_cast<size_t>(vi)];
    if (!s.alive) continue;
    w.post_update_vehicle(s, t, prof, scratch);
    events = events || s.has_events();
    if (w.observer_ && w.snapshot_now_) {
      const Clock::time_point t0 = prof ? Clock::now() : Clock::time_point{};
      w.observer_(w.observer_ctx_, s.snap.id, s.snap);
      if (prof) prof->ns[static_cast<int>(WorldStage::Observer)] += ns_between(t0, Clock::now());
    }
    if (w.ahead_now_ && s.can_run_ahead()) {
      w.pre_step_ahead(s, t);
      ++ahead;
    }
  }
  WorkerReport& report = w.worker_reports_[static_cast<size_t>(worker)];
  if (events) report.events = true;  // a worker may run several chunks
  report.ahead += ahead;
}

void World::post_update_vehicle(VehicleSlot& s, double t, WorkerProfile* prof, WorkerScratch& scratch) {
  // (Bullet state after the step, this vehicle's buffered ring contacts) => its readings
  // (changes flagged in buttons_changed), estimate, stack command and health, and at a
  // snapshot step its snapshot (state, truth, readings, measurement, telemetry). Touches
  // this vehicle's slot and the worker's scratch only (runs concurrently with other
  // vehicles; reads Bullet, never writes).
  Clock::time_point t0 = prof ? Clock::now() : Clock::time_point{};
  auto mark = [&](WorldStage stage) {
    if (!prof) return;
    const Clock::time_point t1 = Clock::now();
    prof->ns[static_cast<int>(stage)] += ns_between(t0, t1);
    t0 = t1;
  };
  const bool snap = snapshot_now_;
  const Vec3 g_W = def_.gravity_W_mps2;
  VehicleSnapshot& sn = s.snap;
  const VehiclePlant& plant = *s.plant;
  const VehicleParams& P = plant.params();
  if (s.contacts_step != steps_) clear_contacts(s, steps_);  // no contacts this step

  // true state after the step, and its acceleration from the forces of the step
  // (pre-step pose, see world.hpp): the sensors' input
  const Vec3 p_W = plant.p_W_m();
  const Mat3 R_WB = plant.R_WB();
  const Vec3 v_W = plant.v_W_mps();
  const Vec3 omega_B = R_WB.transpose() * plant.omega_W_radps();
  s.rotor_speed_after_radps = plant.rotor_speed_radps();
  const Vec3 F_phys_W = s.F_known_W + s.F_contact_W;
  const Vec3 thrust_W = s.R0.col(2) * s.rotor.thrust_N;
  const Vec3 a_W = g_W + (thrust_W + F_phys_W) / P.mass_kg;
  if (snap) post_update_truth(s, t, p_W, R_WB, v_W, omega_B, a_W);
  mark(WorldStage::Truth);

  // ring: the step's ring contacts (in manifold order) → true pressing forces → readings
  for (int k = 0; k < s.n_ring_F; ++k) s.ring_model->add_contact(s.ring_F_B[k], s.ring_load);
  if (s.n_ring_F > 0) s.ring_load_zero = false;
  if (!s.ring_load_zero || !s.ring_force_zero) {  // else: zeros already
    for (int i = 0; i < kMaxSensors; ++i) s.ring_force_N[i] = i < s.n_sensors ? s.ring_load.f_N[i] : 0.0;
    s.ring_force_zero = s.ring_load_zero;
  }
  if (s.ring_force_zero) {  // the forces just written (or kept) are zeros
    s.ring_sensor->update_zero(t);
  } else {
    s.ring_sensor->update(t, s.ring_force_N);
  }
  s.buttons_changed = 0;
  // the readings stay the sensor's while it reports no change and nothing overrides them
  if (!s.readings_as_sensed || s.ring_sensor->changed() || !s.button_overrides.empty()) post_update_readings(s, t);
  if (snap && (!s.ring_force_zero || !s.snap_ring_force_zero)) {
    sn.ring_force_N = s.ring_force_N;
    sn.ring_unsupported_B_N = s.ring_load.unsupported_B_N;
    s.snap_ring_force_zero = s.ring_force_zero;
  }
  mark(WorldStage::Ring);

  // sensors: (truth) => samples => state estimate (the mocap steps first, so that the
  // estimator's update memory is requested while the IMU sample is processed; the
  // estimator sees the IMU sample before the poses, as always). The estimator runs when
  // it is due (VehicleSlot::estimator_due); until then the IMU samples wait in the slot.
  bool poses = false;
  if (s.mocap) {
    s.mocap->step(t, p_W, R_WB);
    poses = !s.mocap->delivered().empty();
    if (poses) s.estimator->prefetch_update();
    mark(WorldStage::Sensors);
  }
  if (s.imu) {  // (simulated sensors: an IMU with a mocap; without, nothing is pending)
    const bool estimator_due = s.estimator_due(steps_, poses);
    ImuSample imu;
    // the IMU model adds g_imu e3; give it a_W − g_W − g_imu e3 so that it measures the
    // specific force R_WBᵀ (a_W − g_W) for any world gravity
    const Vec3 a_for_imu = a_W - g_W - s.imu->gravity_mps2() * Vec3::UnitZ();
    const bool sampled = s.imu->step(t, omega_B, a_for_imu, R_WB, imu);
    mark(WorldStage::Sensors);
    if (estimator_due) {
      s.feed_pending_imu();
      if (sampled) s.estimator->on_imu(imu);
    } else if (sampled) {
      s.imu_pending[static_cast<size_t>(s.n_imu_pending++)].sample = imu;
    }
    mark(WorldStage::Estimator);
  }
  if (s.mocap) {
    for (const PoseSample& ps : s.mocap->delivered()) s.estimator->on_pose(ps);
    mark(WorldStage::Estimator);
  }
  if (!s.mocap) {
    StateEstimate truth;
    truth.t_s = t;
    truth.p_W_m = p_W;
    truth.v_W_mps = v_W;
    truth.R_WB = R_WB;
    truth.omega_B_radps = omega_B;
    truth.accel_W_mps2 = a_W;
    truth.pose_valid = true;
    s.estimator->on_truth(truth);
    mark(WorldStage::Estimator);
  }

  // control tick: (measurement) => stack => command for the motors; its measurement and
  // telemetry go to the snapshot when one will show them, else to the worker's scratch
  const bool tick = s.control_tick_at(steps_);
  if (tick) {
    const bool shown = snapshot_shows_tick(s, steps_);
    Measurement& m = shown ? sn.measurement : scratch.measurement;
    write_state(s.estimator->estimate(t), m);
    m.n_sensors = s.n_sensors;
    for (int i = 0; i < kMaxSensors; ++i) m.ring[i] = i < s.n_sensors ? s.readings[i] : SensorReading{};
    m.applied.valid = true;
    m.applied.thrust_N = s.rotor.thrust_N;
    m.applied.torque_B_Nm = s.rotor.torque_B_Nm;
    mark(WorldStage::Estimator);
    if (s.stack) {
      if (prof) s.stack->set_stage_times(&prof->stack);
      StackTelemetry& tel = shown ? sn.telemetry : scratch.telemetry;
      const Command& c = s.stack->step(m, s.control_dt_s, tel);
      if (prof) s.stack->set_stage_times(nullptr);
      s.motor_cmd_radps = c.rotor_speed_radps;
      s.motors_enabled = c.motors_enabled;
      s.snap_command_current = false;
      count_tick(s.health, t, tel.flags, p_W, v_W, R_WB, c.thrust_N, tel.residual);
    } else {
      s.motor_cmd_radps = s.manual_cmd;
      s.motors_enabled = s.manual_enabled;
      s.snap_command_current = false;
      count_tick(s.health, t, 0u, p_W, v_W, R_WB, 0.0, Vec6::Zero());
    }
    mark(WorldStage::Stack);
  }
  if (snap && !s.snap_command_current) {  // before the first tick: the command it was added with
    s.snap_command_current = true;
    if (s.stack) {
      sn.command = s.stack->command();  // the last tick's (held until the next)
    } else {
      sn.command = Command{};
      sn.command.rotor_speed_radps = s.motor_cmd_radps;
      sn.command.motors_enabled = s.motors_enabled;
    }
  }
  if (snap) {
    sn.control_tick = tick;
    sn.armed = s.armed;
    sn.rotor_speed_radps = s.rotor_speed_after_radps;
    if (s.wind) sn.wind_W_mps = s.wind_W_mps;  // else zeros, as it was added
    if (!s.snap_readings_current) {
      sn.ring_reading = s.readings;
      s.snap_readings_current = true;
    }
  }
}

void World::post_update_truth(VehicleSlot& s, double t, const Vec3& p_W, const Mat3& R_WB, const Vec3& v_W,
                              const Vec3& omega_B, const Vec3& a_W) const {
  // (the vehicle's true state after the step, the forces of the step) => the snapshot's
  // true state and ground truth (see world.hpp)
  VehicleSnapshot& sn = s.snap;
  const VehicleParams& P = s.plant->params();
  const VehicleParams& N = s.def.nominal;
  sn.t_s = t;
  sn.p_W_m = p_W;
  sn.R_WB = R_WB;
  sn.v_W_mps = v_W;
  sn.omega_B_radps = omega_B;
  sn.thrust_applied_N = s.rotor.thrust_N;
  sn.torque_applied_B_Nm = s.rotor.torque_B_Nm;
  const Vec3 F_phys_W = s.F_known_W + s.F_contact_W;
  const Vec3 tau_phys_B = s.tau_known_B + s.R0.transpose() * s.tau_contact_W;
  const Vec3 thrust_W = s.R0.col(2) * s.rotor.thrust_N;
  const Vec3 w0_B = s.R0.transpose() * s.w0_W;
  // Euler's equations with the diagonal inertias (VehicleParams::inertia_diag_kgm2)
  const Vec3& I_t = P.inertia_diag_kgm2;
  const Vec3& I_n = N.inertia_diag_kgm2;
  const Vec3 wdot_B = (s.rotor.torque_B_Nm + tau_phys_B - w0_B.cross(I_t.cwiseProduct(w0_B))).cwiseQuotient(I_t);
  sn.a_W_mps2 = a_W;
  sn.omega_dot_B_radps2 = wdot_B;
  const Vec3 F_ext_W = N.mass_kg * a_W + N.mass_kg * N.gravity_mps2 * Vec3::UnitZ() - thrust_W;
  const Vec3 tau_ext_B = I_n.cwiseProduct(wdot_B) + w0_B.cross(I_n.cwiseProduct(w0_B)) - s.rotor.torque_B_Nm;
  const Mat3 R_WH0 = R_WH_of(s.R0);  // one yaw frame for the four
  sn.ext_true = make_truth(R_WH0, F_ext_W, tau_ext_B);
  sn.int_true = make_truth(R_WH0, s.F_int_W, s.tau_int_B);
  sn.dis_true = make_truth(R_WH0, F_ext_W - s.F_int_W, tau_ext_B - s.tau_int_B);
  sn.phys_true = make_truth(R_WH0, F_phys_W, tau_phys_B);
}

void World::count_tick(VehicleHealth& h, double t, uint32_t flags, const Vec3& p_W, const Vec3& v_W,
                       const Mat3& R_WB, double thrust_cmd_N, const Vec6& residual) {
  // (a control tick's flags, the true state, commanded thrust and residual) => the
  // vehicle's health
  const bool non_finite = !all_finite(p_W) || !all_finite(v_W) || !all_finite(R_WB) ||
                          !std::isfinite(thrust_cmd_N) || !all_finite(residual);
  const bool failure = non_finite || (flags & (kFlagBadMeasurement | kFlagSplitFallback | kFlagMixerSaturated)) != 0;
  ++h.control_ticks;
  if (failure && !h.failed()) h.first_failure_t_s = t;
  h.non_finite += non_finite;
  h.bad_measurement += (flags & kFlagBadMeasurement) != 0;
  h.split_fallback += (flags & kFlagSplitFallback) != 0;
  h.mixer_saturated += (flags & kFlagMixerSaturated) != 0;
  h.tilt_limited += (flags & kFlagTiltLimited) != 0;
  h.pose_invalid += (flags & kFlagPoseInvalid) != 0;
}

void World::post_update_readings(VehicleSlot& s, double t) {
  // (the ring sensor's readings, the button overrides active at t) => the vehicle's
  // readings, the buttons that changed flagged in buttons_changed
  const int n_sensors = s.n_sensors;
  std::array<SensorReading, kMaxSensors> readings = s.ring_sensor->readings();
  bool overridden = false;
  for (const VehicleSlot::ButtonOverride& o : s.button_overrides) {  // HIL presses
    if (!(t >= o.from_s && t < o.to_s)) continue;
    for (int i = 0; i < n_sensors; ++i) {
      if (!(o.mask >> i & 1u)) continue;
      const SensorParams& sp = s.plant->params().ring.sensors[i];
      const int max_level = sp.kind == SensorKind::ForceSensor ? (1 << sp.bits) - 1 : 1;
      readings[i].active = true;
      readings[i].level = static_cast<uint8_t>(std::clamp<int>(o.level, 1, max_level));
      overridden = true;
    }
  }
  for (int i = 0; i < n_sensors; ++i) {
    if (readings[i].active != s.readings[i].active || readings[i].level != s.readings[i].level) {
      s.buttons_changed |= 1u << i;  // the event is emitted after the fan-out, in slot order
      s.snap_readings_current = false;
    }
    s.readings[i] = readings[i];
  }
  s.readings_as_sensed = !overridden;
}

// ---- reading ----------------------------------------------------------------------------

bool World::has_vehicle(VehicleId id) const { return slot(id) != nullptr; }

const VehicleSnapshot& World::vehicle(VehicleId id) const {
  const VehicleSlot* s = slot(id);
  if (!s) throw std::invalid_argument("World::vehicle: unknown or removed vehicle id " + std::to_string(id.index));
  return s->snap;
}

const VehicleSnapshot* World::find_vehicle(VehicleId id) const {
  const VehicleSlot* s = slot(id);
  return s ? &s->snap : nullptr;
}

const VehicleHealth& World::vehicle_health(VehicleId id) const {
  const VehicleSlot* s = slot(id);
  if (!s) throw std::invalid_argument("World::vehicle_health: unknown or removed vehicle id " + std::to_string(id.index));
  return s->health;
}

const VehicleDef& World::vehicle_def(VehicleId id) const {
  const VehicleSlot* s = slot(id);
  if (!s) throw std::invalid_argument("World::vehicle_def: unknown or removed vehicle id " + std::to_string(id.index));
  return s->def;
}

std::vector<MemoryRegion> World::vehicle_memory(VehicleId id) const {
  std::vector<MemoryRegion> out;
  const VehicleSlot* s = slot(id);
  if (!s) return out;
  auto add = [&](const char* name, const void* p, size_t bytes) {
    if (p) out.push_back(MemoryRegion{name, reinterpret_cast<uintptr_t>(p), bytes});
  };
  const char* slot_begin = reinterpret_cast<const char*>(s);
  const char* snap_begin = reinterpret_cast<const char*>(&s->snap);
  add("slot.header", s, static_cast<size_t>(snap_begin - slot_begin));
  add("snapshot", &s->snap, sizeof(s->snap));
  add("definition", &s->def, sizeof(s->def));
  add("plant", s->plant.get(), sizeof(VehiclePlant));
  add("body", s->body, sizeof(btRigidBody));
  add("broadphase_proxy", s->body->getBroadphaseHandle(), sizeof(btDbvtProxy));
  if (s->stack) {
    // the Stack object itself is in the slot's header (its implementation's address)
    const std::span<const std::byte> st = s->stack->state_memory();
    add("stack.state", st.data(), st.size());
  }
  add("ring_model", s->ring_model.get(), sizeof(RingContactModel));
  add("ring_sensor", s->ring_sensor.get(), sizeof(RingSensor));
  add("mocap", s->mocap.get(), sizeof(MotionCapture));
  add("imu", s->imu.get(), sizeof(Imu));
  add("estimator", s->estimator.get(), sizeof(StateEstimator));
  add("wind", s->wind.get(), sizeof(Wind));
  std::sort(out.begin(), out.end(), [](const MemoryRegion& a, const MemoryRegion& b) { return a.address < b.address; });
  return out;
}

std::optional<VehicleId> World::vehicle_by_name(std::string_view name) const {
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    const VehicleSlot& s = *vehicles_[i];
    if (s.alive && s.def.name == name) return s.id(static_cast<int>(i));
  }
  return std::nullopt;
}

std::vector<VehicleId> World::vehicle_ids() const {
  std::vector<VehicleId> ids;
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    if (vehicles_[i]->alive) ids.push_back(vehicles_[i]->id(static_cast<int>(i)));
  }
  return ids;
}

bool World::has_avatar(AvatarId id) const { return slot(id) != nullptr; }

const AvatarSnapshot& World::avatar(AvatarId id) const {
  const AvatarSlot* a = slot(id);
  if (!a) throw std::invalid_argument("World::avatar: unknown or removed avatar id " + std::to_string(id.index));
  return a->snap;
}

const AvatarSnapshot* World::find_avatar(AvatarId id) const {
  const AvatarSlot* a = slot(id);
  return a ? &a->snap : nullptr;
}

std::optional<AvatarId> World::avatar_by_name(std::string_view name) const {
  for (size_t i = 0; i < avatars_.size(); ++i) {
    const AvatarSlot& a = *avatars_[i];
    if (a.alive && a.def.name == name) return a.snap.id;
  }
  return std::nullopt;
}

std::vector<AvatarId> World::avatar_ids() const {
  std::vector<AvatarId> ids;
  for (size_t i = 0; i < avatars_.size(); ++i) {
    if (avatars_[i]->alive) ids.push_back(avatars_[i]->snap.id);
  }
  return ids;
}

void World::drain_events(std::vector<WorldEvent>& out) {
  out.insert(out.end(), events_.begin(), events_.end());
  events_.clear();
}

uint64_t World::state_hash() const {
  Hasher h;
  h.add(steps_);
  for (size_t i = 0; i < vehicles_.size(); ++i) {
    const VehicleSlot& s = *vehicles_[i];
    if (!s.alive) continue;
    const VehicleSnapshot& v = s.snap;
    h.add(static_cast<int64_t>(i));
    h.add(v.p_W_m);
    h.add(v.v_W_mps);
    h.add(v.R_WB);
    h.add(v.omega_B_radps);
    h.add(v.a_W_mps2);
    h.add(v.omega_dot_B_radps2);
    h.add(v.rotor_speed_radps);
    h.add(v.thrust_applied_N);
    h.add(v.torque_applied_B_Nm);
    h.add(v.ring_force_N);
    for (const SensorReading& r : v.ring_reading) {
      h.add(r.active);
      h.add(static_cast<int>(r.level));
    }
    h.add(v.ext_true.as_vec6());
    h.add(v.int_true.as_vec6());
    h.add(v.wind_W_mps);
    // measurement
    const Measurement& m = v.measurement;
    h.add(m.t_s);
    h.add(m.p_W_m);
    h.add(m.v_W_mps);
    h.add(m.R_WB);
    h.add(m.omega_B_radps);
    h.add(m.pose_valid);
    for (const SensorReading& r : m.ring) {
      h.add(r.active);
      h.add(static_cast<int>(r.level));
    }
    // command
    const Command& c = v.command;
    h.add(c.rotor_speed_radps);
    h.add(c.thrust_N);
    h.add(c.torque_B_Nm);
    h.add(c.R_WB_desired);
    h.add(c.omega_B_desired_radps);
    h.add(c.motors_enabled);
    // telemetry (everything except the wall-clock split_solve_time_us)
    const StackTelemetry& tl = v.telemetry;
    h.add(tl.t_s);
    h.add(tl.flags);
    h.add(tl.residual);
    h.add(static_cast<int>(tl.split.status));
    h.add(tl.split.F_dis_B);
    h.add(tl.split.tau_dis_B);
    h.add(tl.split.n_active);
    // only the active entries: SplitResult leaves the rest default-constructed (Eigen
    // vectors are not zero-initialised)
    for (int k = 0; k < std::clamp(tl.split.n_active, 0, kMaxSensors); ++k) {
      h.add(tl.split.sensor[k]);
      h.add(tl.split.F_int_B[k]);
      h.add(tl.split.tau_int_z_B[k]);
    }
    h.add(tl.split.F_int_H);
    h.add(tl.split.tau_int_B);
    h.add(tl.split.objective);
    h.add(tl.split.iterations);
    h.add(tl.F_int_W);
    h.add(tl.F_dis_W);
    h.add(tl.F_a_W);
    h.add(tl.p_d_W);
    h.add(tl.v_d_W);
    h.add(tl.a_d_W);
    h.add(tl.p_a_W);
    h.add(tl.v_a_W);
    h.add(tl.a_a_W);
    h.add(tl.e_p_W);
    h.add(tl.e_v_W);
    h.add(tl.e_R);
    h.add(tl.e_omega);
    h.add(tl.f_d_W);
    h.add(tl.R_WB_desired);
    h.add(tl.thrust_cmd_N);
    h.add(tl.torque_cmd_B_Nm);
    h.add(tl.rotor_speed_radps);
    h.add(tl.thrust_mixed_N);
    h.add(tl.torque_mixed_B_Nm);
  }
  for (size_t i = 0; i < avatars_.size(); ++i) {
    const AvatarSlot& a = *avatars_[i];
    if (!a.alive) continue;
    const AvatarSnapshot& s = a.snap;
    h.add(static_cast<int64_t>(i));
    h.add(s.hand_p_W_m);
    h.add(s.hand_v_W_mps);
    h.add(s.target_W_m);
    h.add(s.arm_force_W_N);
    h.add(s.contact_force_W_N);
    h.add(s.grip_force_W_N);
    h.add(static_cast<int>(s.phase));
  }
  return h.h;
}

}  // namespace phui
