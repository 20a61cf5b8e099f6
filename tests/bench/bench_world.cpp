// World benchmarks: real-time factor of one vehicle, cost per vehicle-step for 1…1000
// hovering vehicles (1…4000 in the alternating BM_OursVsBare), next to bare Bullet stepping
// of the same bodies (same compound shapes, same solver settings, same rotor forces, but no
// ring model, sensors, stack or truth), and heap allocations per step in steady state
// (global operator new, counted by a hook in this binary only, + the system-heap blocks of
// Bullet's allocator, engine/bullet_heap.hpp).
//
//   build-<you>/bench_world                      # all, then the summary table
//   build-<you>/bench_world --benchmark_filter=Single
//
// Targets (reported, not asserted): single vehicle >= 300x real time; our cost per
// vehicle-step <= 3x bare Bullet.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include <time.h>

#include <btBulletDynamicsCommon.h>

#include "engine/alternating_rounds.hpp"
#include "engine/bullet_heap.hpp"
#include "engine/vehicle_plant.hpp"
#include "engine/vehicle_shape.hpp"
#include "engine/world.hpp"

// ---- allocation counting (this binary only) ---------------------------------------------

namespace {
std::atomic<uint64_t> g_allocs{0};

// heap allocations so far: operator new below, and the system-heap blocks Bullet's
// allocator took (engine/bullet_heap.hpp; blocks it recycled are not counted)
uint64_t heap_allocations() { return g_allocs.load() + phui::bullet_heap::stats().fresh; }
}  // namespace

// GCC pairs the inlined malloc in operator new with the free in operator delete and warns;
// the pairing is exactly what a replacement allocator does.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void* operator new(size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](size_t n) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new(size_t n, std::align_val_t a) {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  void* p = nullptr;
  if (posix_memalign(&p, std::max(static_cast<size_t>(a), sizeof(void*)), n ? n : 1) != 0) throw std::bad_alloc();
  return p;
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, size_t) noexcept { std::free(p); }
void operator delete[](void* p, size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, size_t, std::align_val_t) noexcept { std::free(p); }
void* operator new(size_t n, const std::nothrow_t&) noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void* operator new[](size_t n, const std::nothrow_t&) noexcept {
  g_allocs.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(n ? n : 1);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace phui {
namespace {

constexpr double kSpacing_m = 2.0;  // grid spacing: no two vehicles touch

// Thread CPU time: the development machine has 2 cores shared by several builds, so wall
// time mostly measures the other processes. Both are reported; the table uses CPU time.
double cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

Vec3 grid_position(int i, int n) {
  const int side = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  return Vec3(kSpacing_m * (i % side), kSpacing_m * (i / side), 1.5);
}

VehicleDef hover_def(int i, int n, SensorMode sensors) {
  VehicleDef d;
  d.name = std::string("v").append(std::to_string(i));  // not "v" + …: GCC 12's -Wrestrict false positive (PR105329)
  d.p_W_m = grid_position(i, n);
  d.trajectory.position_W_m = d.p_W_m;
  d.sensors.mode = sensors;
  // the default geofence is a 10 m box: the grid of 1000 vehicles is 64 m wide
  d.nominal.admittance.geofence.min_W_m = Vec3(-1000.0, -1000.0, 0.0);
  d.nominal.admittance.geofence.max_W_m = Vec3(1000.0, 1000.0, 10.0);
  return d;
}

struct Row {
  double ours_us = 0.0;   // per vehicle-step (simulated sensors)
  double truth_us = 0.0;  // per vehicle-step (exact state: no mocap/IMU/estimator)
  double bare_us = 0.0;
  double allocs_per_step = -1.0;
  double rtf = 0.0;
  // BM_OursVsBare: rounds in alternation (median of the rounds' ratios; totals per side),
  // snapshots every step and every 10th step (a reader at 100 Hz)
  double paired_ratio = 0.0;
  double paired_ours_us = 0.0, paired_bare_us = 0.0;
  double paired10_ratio = 0.0;
  double paired10_ours_us = 0.0, paired10_bare_us = 0.0;
};
std::map<int, Row>& table() {
  static std::map<int, Row> t;
  return t;
}
double g_single_rtf_truth = 0.0, g_single_rtf_sim = 0.0;

// ---- ours -------------------------------------------------------------------------------

void run_world(benchmark::State& state, int n, SensorMode sensors, bool record, bool record_truth = false) {
  WorldDef wd;
  wd.reserve_vehicles = n;
  World w(wd);
  for (int i = 0; i < n; ++i) {
    if (!w.add_vehicle(hover_def(i, n, sensors))) {
      state.SkipWithError("add_vehicle failed");
      return;
    }
  }
  w.step_for(0.5);  // warm up: pools, pair caches, estimator buffers
  // steady-state allocations over 200 steps
  const uint64_t a0 = heap_allocations();
  for (int k = 0; k < 200; ++k) w.step();
  const double allocs_per_step = static_cast<double>(heap_allocations() - a0) / 200.0;

  int64_t steps = 0;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpu_s();
  for (auto _ : state) {
    w.step();
    ++steps;
  }
  const double cpu = cpu_s() - c0;
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double sim_s = steps * w.dt_s();
  const double vsteps = static_cast<double>(steps) * n;
  state.counters["rtf_cpu"] = sim_s / cpu;
  state.counters["rtf_wall"] = sim_s / wall_s;
  state.counters["us_per_vehicle_step_cpu"] = 1e6 * cpu / vsteps;
  state.counters["allocs_per_step"] = allocs_per_step;
  state.counters["vehicle_steps_per_cpu_s"] = vsteps / cpu;
  if (record_truth) table()[n].truth_us = 1e6 * cpu / vsteps;
  if (record) {
    Row& r = table()[n];
    r.ours_us = 1e6 * cpu / vsteps;
    r.allocs_per_step = allocs_per_step;
    r.rtf = sim_s / cpu;
  }
}

void BM_SingleVehicle_TruthSensing(benchmark::State& state) {
  run_world(state, 1, SensorMode::Truth, false);
  g_single_rtf_truth = state.counters["rtf_cpu"];
}
void BM_SingleVehicle_SimulatedSensors(benchmark::State& state) {
  run_world(state, 1, SensorMode::Simulated, false);
  g_single_rtf_sim = state.counters["rtf_cpu"];
}
void BM_WorldHover(benchmark::State& state) {
  run_world(state, static_cast<int>(state.range(0)), SensorMode::Simulated, true);
}
void BM_WorldHoverExactState(benchmark::State& state) {
  run_world(state, static_cast<int>(state.range(0)), SensorMode::Truth, false, true);
}

// ---- bare Bullet ------------------------------------------------------------------------

// The same bodies (VehiclePlant's compound shapes, mass, inertia) in a plain Bullet world
// with the World's solver settings, stepped with the hover rotor wrench applied before each
// step: what the physics alone costs.
class BareBullet {
 public:
  explicit BareBullet(int n) : dispatcher_(&config_), world_(&dispatcher_, &broadphase_, &solver_, &config_) {
    world_.setGravity(btVector3(0, 0, -kGravity_mps2));
    world_.getSolverInfo().m_numIterations = 10;
    world_.getSolverInfo().m_solverMode = SOLVER_USE_WARMSTARTING | SOLVER_SIMD | SOLVER_USE_2_FRICTION_DIRECTIONS;
    world_.getDispatchInfo().m_deterministicOverlappingPairs = true;
    world_.setForceUpdateAllAabbs(false);
    btRigidBody::btRigidBodyConstructionInfo gi(0.0, nullptr, &ground_shape_);
    gi.m_startWorldTransform.setIdentity();
    gi.m_startWorldTransform.setOrigin(btVector3(0, 0, -0.5));
    ground_ = std::make_unique<btRigidBody>(gi);
    world_.addRigidBody(ground_.get());
    const VehicleParams p = default_vehicle_params();
    const auto model = std::make_shared<const VehicleModel>(p);  // shared, as in the World
    plants_.reserve(n);
    for (int i = 0; i < n; ++i) {
      plants_.push_back(std::make_unique<VehiclePlant>(model, PlantDef{}, grid_position(i, n), Mat3::Identity(),
                                                       Vec3::Zero(), Vec3::Zero(), kGravity_mps2, 0.001,
                                                       shapes_.get(p, PlantDef{})));
      world_.addRigidBody(plants_.back()->body());
    }
  }
  ~BareBullet() {
    for (auto& pl : plants_) world_.removeRigidBody(pl->body());
    world_.removeRigidBody(ground_.get());
  }
  BareBullet(const BareBullet&) = delete;
  BareBullet& operator=(const BareBullet&) = delete;

  // the rotor wrench of each body (phui's rotor model, as the World applies it), then one
  // Bullet step of 1 ms
  void step() {
    for (auto& pl : plants_) {
      btRigidBody* b = pl->body();
      const RotorWrench rw = pl->rotor_wrench(Vec3::Zero(), Mat3::Identity(), Vec3::Zero(), Vec3::Zero(),
                                              Vec3::Zero(), std::numeric_limits<double>::quiet_NaN());
      const btMatrix3x3& R = b->getWorldTransform().getBasis();
      b->applyCentralForce(R.getColumn(2) * rw.thrust_N);
      b->applyTorque(R * btVector3(rw.torque_B_Nm.x(), rw.torque_B_Nm.y(), rw.torque_B_Nm.z()));
    }
    world_.stepSimulation(0.001, 0);
  }

 private:
  btDefaultCollisionConfiguration config_;
  btCollisionDispatcher dispatcher_;
  btDbvtBroadphase broadphase_;
  btSequentialImpulseConstraintSolver solver_;
  btDiscreteDynamicsWorld world_;
  btBoxShape ground_shape_{btVector3(500, 500, 0.5)};
  std::unique_ptr<btRigidBody> ground_;
  VehicleShapeCache shapes_;  // shared between the bodies, as in the World
  std::vector<std::unique_ptr<VehiclePlant>> plants_;
};

void BM_BareBullet(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  BareBullet bare(n);
  for (int k = 0; k < 500; ++k) bare.step();
  int64_t steps = 0;
  const double c0 = cpu_s();
  for (auto _ : state) {
    bare.step();
    ++steps;
  }
  const double cpu = cpu_s() - c0;
  const double vsteps = static_cast<double>(steps) * n;
  state.counters["us_per_vehicle_step_cpu"] = 1e6 * cpu / vsteps;
  state.counters["vehicle_steps_per_cpu_s"] = vsteps / cpu;
  table()[n].bare_us = 1e6 * cpu / vsteps;
}

// ---- ours and bare Bullet in alternation --------------------------------------------------

// The ratio from one time window: rounds of ours (simulated sensors) and bare Bullet
// alternate, each round >= 100 steps and ~50 000 vehicle-steps, after one untimed step that
// brings the world back into the cache. The ratio is the median of the rounds' ratios, so a
// slow spell of this VM (its speed drifts by up to 1.7x over minutes) hits both sides of a
// round instead of one whole benchmark. Second argument: WorldDef::snapshot_every_steps (1:
// every step, as a scenario run's metrics read them; 10: what a reader at 100 Hz, the
// stress runner's telemetry rate, needs).
void BM_OursVsBare(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int snapshot_every = static_cast<int>(state.range(1));
  WorldDef wd;
  wd.reserve_vehicles = n;
  wd.snapshot_every_steps = snapshot_every;
  World w(wd);
  for (int i = 0; i < n; ++i) {
    if (!w.add_vehicle(hover_def(i, n, SensorMode::Simulated))) {
      state.SkipWithError("add_vehicle failed");
      return;
    }
  }
  BareBullet bare(n);
  w.step_for(0.5);
  for (int k = 0; k < 500; ++k) bare.step();
  const int round_steps = AlternatingRounds::steps_per_round(n);
  AlternatingRounds rounds;  // ours = A, bare = B
  rounds.reserve(static_cast<int>(state.max_iterations));
  for (auto _ : state) rounds.round(round_steps, [&] { w.step(); }, [&] { bare.step(); }, cpu_s);
  if (rounds.rounds() == 0) return;
  const double median = rounds.median();
  const double vsteps = static_cast<double>(state.iterations()) * round_steps * n;
  state.counters["ratio_median"] = median;
  state.counters["ratio_min"] = rounds.min();
  state.counters["ratio_max"] = rounds.max();
  Row& r = table()[n];
  (snapshot_every == 1 ? r.paired_ratio : r.paired10_ratio) = median;
  (snapshot_every == 1 ? r.paired_ours_us : r.paired10_ours_us) = 1e6 * rounds.a_s() / vsteps;
  (snapshot_every == 1 ? r.paired_bare_us : r.paired10_bare_us) = 1e6 * rounds.b_s() / vsteps;
}

BENCHMARK(BM_SingleVehicle_TruthSensing)->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SingleVehicle_SimulatedSensors)->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WorldHover)->Arg(1)->Arg(10)->Arg(100)->Arg(1000)->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WorldHoverExactState)->Arg(1)->Arg(10)->Arg(100)->Arg(1000)->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_BareBullet)->Arg(1)->Arg(10)->Arg(100)->Arg(1000)->MinTime(1.0)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_OursVsBare)
    ->ArgsProduct({{1, 10, 100, 300, 1000, 2000, 4000}, {1, 10}})
    ->Iterations(21)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace phui

int main(int argc, char** argv) {
  phui::bullet_heap::install();  // both worlds (ours and bare) use the same Bullet allocator
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();

  using phui::table;
  if (!table().empty()) {
    std::printf("\nWorld vs bare Bullet: 1 kHz physics, stacks at 500 Hz, simulated mocap + IMU + estimator,\n"
                "hovering 2 m apart; thread CPU time per vehicle-step; RTF = simulated s per CPU s; our code\n"
                "built for %s\n", PHUI_BUILD_ARCH);
    std::printf("%6s  %16s  %16s  %7s  %10s  %12s  %18s  %11s  %27s  %27s\n", "N", "ours us/veh-step",
                "bare us/veh-step", "ratio", "RTF (x)", "allocs/step", "exact-state us/v-s", "exact ratio",
                "alternating: ours/bare us", "snapshots at 100 Hz: same");
    for (const auto& [n, r] : table()) {
      std::printf("%6d  %16.3f  %16.3f  %7.2f  %10.1f  %12.2f  %18.3f  %11.2f  %9.3f/%.3f ratio %5.2f  %9.3f/%.3f ratio %5.2f\n",
                  n, r.ours_us, r.bare_us, r.bare_us > 0.0 ? r.ours_us / r.bare_us : 0.0, r.rtf, r.allocs_per_step,
                  r.truth_us, r.bare_us > 0.0 ? r.truth_us / r.bare_us : 0.0, r.paired_ours_us, r.paired_bare_us,
                  r.paired_ratio, r.paired10_ours_us, r.paired10_bare_us, r.paired10_ratio);
    }
    std::printf("ratio: separate benchmarks (minutes apart); alternating: BM_OursVsBare/N/1, rounds of ours and bare\n"
                "in turn, the median of the rounds' ratios, snapshots every step; at 100 Hz: BM_OursVsBare/N/10,\n"
                "snapshots every 10th step (WorldDef::snapshot_every_steps), as a 100 Hz reader needs. Target: ratio <= 3.\n");
  }
  if (phui::g_single_rtf_truth > 0.0 || phui::g_single_rtf_sim > 0.0) {
    std::printf("single vehicle real-time factor (CPU): %.0fx (exact state), %.0fx (simulated mocap + IMU + estimator); target >= 300x\n",
                phui::g_single_rtf_truth, phui::g_single_rtf_sim);
  }
  return 0;
}
