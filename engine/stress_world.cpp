#include "engine/stress_world.hpp"

#include "engine/alternating_rounds.hpp"
#include "engine/bare_bullet_world.hpp"
#include "engine/scenario_world.hpp"

#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include <btBulletDynamicsCommon.h>

#include "engine/rng.hpp"
#include "engine/telemetry_signals.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/trajectory_generator.hpp"

namespace phui {

namespace {

constexpr int kMaxStressVehicles = 100000;
constexpr int kMaxStressAvatars = 10000;

std::string num(double x) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

double wall_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double load_average_1min() {
  std::FILE* f = std::fopen("/proc/loadavg", "r");
  if (!f) return -1.0;
  double l = -1.0;
  if (std::fscanf(f, "%lf", &l) != 1) l = -1.0;
  std::fclose(f);
  return l;
}

uint64_t (*g_alloc_counter)() = nullptr;
int64_t allocations_now() { return g_alloc_counter ? static_cast<int64_t>(g_alloc_counter()) : -1; }

std::string hex64(uint64_t x) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

// FNV-1a step over raw bytes
inline void fnv(uint64_t& h, const void* p, size_t n) {
  const auto* c = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) {
    h ^= c[i];
    h *= 0x100000001B3ull;
  }
}
template <class T>
inline void fnv_value(uint64_t& h, const T& x) {
  fnv(h, &x, sizeof x);
}
// FNV-1a step over one double taken as a 64-bit word (8x fewer dependent multiplies than
// byte-wise: a telemetry row is ~150 values, hashed 100 times a second per vehicle)
inline void fnv_word(uint64_t& h, double x) {
  uint64_t w;
  std::memcpy(&w, &x, sizeof w);
  h ^= w;
  h *= 0x100000001B3ull;
}

// ---- layout ---------------------------------------------------------------------------

enum class Role { Hover, Circle, CrossA, CrossB };

struct Grid {
  int n = 0, cols = 1;
  double s = 2.0, z = 1.5;
  int col(int i) const { return i % cols; }
  int row(int i) const { return i / cols; }
  Vec3 centre(int i) const { return Vec3(s * col(i), s * row(i), z); }
  Role role(int i) const {
    switch (i % 4) {
      case 0: return Role::Hover;
      case 1: return Role::Circle;
      case 2: return (i + 1 < n && col(i) + 1 < cols) ? Role::CrossA : Role::Hover;
      default: return (col(i) >= 1 && role(i - 1) == Role::CrossA) ? Role::CrossB : Role::Hover;
    }
  }
};

// back and forth between a and b (starting at a, first leg toward b) for `legs` legs
std::vector<Vec3> shuttle(const Vec3& a, const Vec3& b, int legs) {
  std::vector<Vec3> w;
  w.reserve(static_cast<size_t>(legs));
  for (int k = 0; k < legs; ++k) w.push_back(k % 2 == 0 ? b : a);
  return w;
}

}  // namespace

void set_alloc_counter(uint64_t (*count)()) { g_alloc_counter = count; }

double resident_set_MiB() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0.0;
  long pages_total = 0, pages_resident = 0;
  const int n = std::fscanf(f, "%ld %ld", &pages_total, &pages_resident);
  std::fclose(f);
  if (n != 2) return 0.0;
  return static_cast<double>(pages_resident) * static_cast<double>(sysconf(_SC_PAGESIZE)) / (1024.0 * 1024.0);
}

double heap_in_use_bytes() {
  const struct mallinfo2 mi = mallinfo2();
  return static_cast<double>(mi.uordblks) + static_cast<double>(mi.hblkhd);
}

std::string validate_stress_config(const StressConfig& c) {
  if (c.vehicles < 1 || c.vehicles > kMaxStressVehicles)
    return "vehicles: must be in [1, " + std::to_string(kMaxStressVehicles) + "] (got " + std::to_string(c.vehicles) + ")";
  if (c.avatars < 0 || c.avatars > kMaxStressAvatars)
    return "avatars: must be in [0, " + std::to_string(kMaxStressAvatars) + "] (got " + std::to_string(c.avatars) + ")";
  if (!std::isfinite(c.duration_s) || c.duration_s <= 0.0 || c.duration_s > 1e6)
    return "duration: must be in (0, 1e6] s (got " + num(c.duration_s) + ")";
  if (c.threads < 1 || c.threads > 64) return "threads: must be in [1, 64] (got " + std::to_string(c.threads) + ")";
  if (c.parallel_min_items < 0)
    return "parallel_min: must be >= 0 (got " + std::to_string(c.parallel_min_items) + ")";
  if (!std::isfinite(c.physics_dt_s) || c.physics_dt_s <= 0.0 || c.physics_dt_s > 0.05)
    return "physics_dt_s: must be in (0, 0.05] (got " + num(c.physics_dt_s) + ")";
  if (!std::isfinite(c.control_rate_Hz) || c.control_rate_Hz <= 0.0)
    return "control_rate_Hz: must be > 0 (got " + num(c.control_rate_Hz) + ")";
  if (!std::isfinite(c.spacing_m) || c.spacing_m < 1.0 || c.spacing_m > 100.0)
    return "spacing_m: must be in [1, 100] (got " + num(c.spacing_m) + "; rings are 0.7 m across)";
  if (!std::isfinite(c.altitude_m) || c.altitude_m < 0.5 || c.altitude_m > 100.0)
    return "altitude_m: must be in [0.5, 100] (got " + num(c.altitude_m) + ")";
  if (!std::isfinite(c.sigma_Npm) || c.sigma_Npm < 0.0) return "sigma_Npm: must be >= 0 (got " + num(c.sigma_Npm) + ")";
  if (!std::isfinite(c.telemetry_rate_Hz) || c.telemetry_rate_Hz <= 0.0)
    return "telemetry_rate_Hz: must be > 0 (got " + num(c.telemetry_rate_Hz) + ")";
  if (c.profile_every < 0) return "profile_every: must be >= 0 (got " + std::to_string(c.profile_every) + ")";
  if (!std::isfinite(c.progress_interval_s) || c.progress_interval_s <= 0.0)
    return "progress_interval_s: must be > 0";
  return "";
}

Result<Scenario> make_stress_scenario(const StressConfig& c, const Scenario* base) {
  // (config, template) => N vehicles on the grid, M avatars with seeded scripts
  using R = Result<Scenario>;
  if (std::string e = validate_stress_config(c); !e.empty()) return R::failure(e);
  Scenario sc;
  if (base) sc.world = base->world;
  if (!base || c.seed_given) sc.world.seed = c.seed;
  if (!base || c.physics_dt_given) sc.world.physics_dt_s = c.physics_dt_s;
  sc.world.threads = c.threads;
  sc.world.parallel_min_items = c.parallel_min_items;
  sc.world.reserve_vehicles = c.vehicles;
  sc.world.reserve_avatars = c.avatars;
  sc.name = "stress-" + std::to_string(c.vehicles) + "v-" + std::to_string(c.avatars) + "a";
  sc.description = "phui stress: " + std::to_string(c.vehicles) + " vehicles (hover, circle, crossing pairs) and " +
                   std::to_string(c.avatars) + " avatars pushing at random (seed " + std::to_string(sc.world.seed) + ")";
  sc.source = base ? base->source : "phui stress";
  sc.duration_s = c.duration_s;
  sc.telemetry_rate_Hz = c.telemetry_rate_Hz;

  Grid g;
  g.n = c.vehicles;
  g.cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(c.vehicles))));
  g.s = c.spacing_m;
  g.z = c.altitude_m;
  const double extent = g.s * g.cols;
  if (sc.world.ground && extent > sc.world.ground_half_extent_m)
    return R::failure("vehicles: a grid of " + std::to_string(g.cols) + " x " + std::to_string(g.cols) + " cells of " +
                      num(g.s) + " m does not fit the ground (half extent " + num(sc.world.ground_half_extent_m) + " m)");

  const VehicleDef tmpl = base && !base->vehicles.empty() ? base->vehicles[0].def : VehicleDef{};
  const std::string params_file = base && !base->vehicles.empty() ? base->vehicles[0].params_file : "";
  const double cross_speed = 0.5;
  const int legs = std::max(1, static_cast<int>(std::ceil(c.duration_s * cross_speed / g.s)) + 1);
  sc.vehicles.reserve(static_cast<size_t>(c.vehicles));
  for (int i = 0; i < c.vehicles; ++i) {
    ScenarioVehicle v;
    v.def = tmpl;
    v.params_file = params_file;
    v.def.name = "uav" + std::to_string(i);
    v.def.nominal.control_rate_Hz = c.control_rate_Hz;
    v.def.nominal.admittance.sigma_Npm = Vec3::Constant(c.sigma_Npm);
    v.def.nominal.admittance.max_offset_m = 0.4 * g.s;
    // the geofence (default: a 10 m box at the origin) must hold the whole grid, or every
    // vehicle outside it has its reference clamped to the box and flies there into a pile-up
    v.def.nominal.admittance.geofence.min_W_m.x() = -g.s;
    v.def.nominal.admittance.geofence.min_W_m.y() = -g.s;
    v.def.nominal.admittance.geofence.max_W_m.x() = extent + g.s;
    v.def.nominal.admittance.geofence.max_W_m.y() = extent + g.s;
    if (v.def.plant) v.def.plant->control_rate_Hz = c.control_rate_Hz;
    v.def.disturbances.clear();
    const Vec3 ctr = g.centre(i);
    TrajectorySpec& tr = v.def.trajectory;
    tr = TrajectorySpec{};
    switch (g.role(i)) {
      case Role::Hover:
        v.def.p_W_m = ctr;
        tr.kind = TrajectoryKind::Hover;
        tr.position_W_m = ctr;
        break;
      case Role::Circle: {
        const double d = 0.3 * g.s;
        v.def.p_W_m = ctr;
        tr.kind = TrajectoryKind::Circle;
        tr.position_W_m = ctr + Vec3(0.5 * d, 0.0, 0.0);  // the vehicle starts on the circle
        tr.diameter_m = d;
        tr.speed_mps = 0.3;
        tr.clockwise = (i / 4) % 2 == 1;
        break;
      }
      case Role::CrossA:
      case Role::CrossB: {
        const bool a = g.role(i) == Role::CrossA;
        const Vec3 off(0.0, a ? -0.2 : 0.2, 0.0);  // lines 0.4 m apart: rings overlap 0.28 m
        const Vec3 from = ctr + off;
        const Vec3 to = (a ? g.centre(i + 1) : g.centre(i - 1)) + off;
        v.def.p_W_m = from;
        tr.kind = TrajectoryKind::Waypoints;
        tr.speed_mps = cross_speed;
        tr.waypoints_W_m = shuttle(from, to, legs);
        break;
      }
    }
    if (std::string e = validate_trajectory_spec(tr); !e.empty())
      return R::failure("vehicles[" + std::to_string(i) + "].trajectory: " + e);
    sc.vehicles.push_back(std::move(v));
  }

  // avatars: each serves a block of consecutive cells, pushing vehicles around its home cell
  const AvatarDef atmpl = base && !base->avatars.empty() ? base->avatars[0].def : AvatarDef{};
  const int n_ring = static_cast<int>(tmpl.nominal.ring.sensors.size());
  sc.avatars.reserve(static_cast<size_t>(c.avatars));
  for (int j = 0; j < c.avatars; ++j) {
    ScenarioAvatar a;
    a.def = atmpl;
    a.def.name = "human" + std::to_string(j);
    a.def.max_hand_speed_mps = std::max(a.def.max_hand_speed_mps, 1.5);
    const int block = (c.vehicles + c.avatars - 1) / c.avatars;
    const int home_cell = std::min(c.vehicles - 1, j * block + block / 2);
    const Vec3 home = g.centre(home_cell) + Vec3(0.0, -0.5 * g.s, 0.0);
    a.def.home_W_m = home;
    a.def.body_W_m = Vec3(home.x(), home.y() - 0.4, 0.0);
    // candidate targets: the home cell, its row neighbours, and the three cells of the row
    // below (home is on the line between the two rows): every straight path from home to
    // one of them passes >= 0.89 s from the others' cell centres
    std::vector<int> near;
    for (int dr = -1; dr <= 0; ++dr) {
      for (int dc = -1; dc <= 1; ++dc) {
        const int r = g.row(home_cell) + dr, col = g.col(home_cell) + dc;
        if (r < 0 || col < 0 || col >= g.cols) continue;
        const int k = r * g.cols + col;
        if (k < c.vehicles) near.push_back(k);
      }
    }
    Rng rng(derive_seed(sc.world.seed, stream::kUser + 7, static_cast<uint64_t>(j)));
    double t = 0.3 + rng.uniform(0.0, 0.5);
    while (t < c.duration_s - 0.2) {
      ScriptedAction sa;
      AvatarAction& act = sa.action;
      const int target = near[static_cast<size_t>(rng.next_u64() % near.size())];
      sa.vehicle = sc.vehicles[static_cast<size_t>(target)].def.name;
      act.start_s = t;
      act.follow = true;
      const double u = rng.uniform();
      double busy_s = 0.0;  // press/pull time after the reach
      if (u < 0.4 && n_ring > 0) {
        act.kind = AvatarActionKind::PushSensor;
        act.sensor = 1 + static_cast<int>(rng.next_u64() % static_cast<uint64_t>(n_ring));
        act.force_N = rng.uniform(2.0, 6.0);
        act.duration_s = busy_s = rng.uniform(0.4, 1.2);
      } else if (u < 0.7) {
        act.kind = AvatarActionKind::PushAngle;
        act.angle_rad = rng.uniform(-kPi, kPi);
        act.force_N = rng.uniform(2.0, 6.0);
        act.duration_s = busy_s = rng.uniform(0.4, 1.2);
      } else if (u < 0.9) {
        act.kind = AvatarActionKind::Impact;
        act.angle_rad = rng.uniform(-kPi, kPi);
        act.speed_mps = rng.uniform(0.6, 1.5);
      } else {
        act.kind = AvatarActionKind::Pull;
        act.angle_rad = rng.uniform(-kPi, kPi);
        act.force_N = rng.uniform(2.0, 4.0);
        act.duration_s = busy_s = rng.uniform(0.4, 1.0);
      }
      a.script.push_back(sa);
      // back home before the next target (so that hands do not sweep through other cells)
      ScriptedAction home_again;
      home_again.action.kind = AvatarActionKind::Retreat;
      home_again.action.start_s = t + 1.2 + busy_s;  // reach (≤ 1 m at 1.5 m/s) + press
      if (home_again.action.start_s < c.duration_s) a.script.push_back(home_again);
      t = home_again.action.start_s + rng.uniform(0.8, 2.0);
    }
    sc.avatars.push_back(std::move(a));
  }
  return R(std::move(sc));
}

// ---- runner -----------------------------------------------------------------------------

int stress_snapshot_every(double physics_dt_s, double control_rate_Hz, double telemetry_rate_Hz) {
  // steps per period of `rate`, or 0 when that is not a whole number of steps
  auto steps_of = [physics_dt_s](double rate_Hz) -> int64_t {
    if (!(rate_Hz > 0.0) || !(physics_dt_s > 0.0)) return 0;
    const double x = 1.0 / (rate_Hz * physics_dt_s);
    if (!std::isfinite(x) || x > kMaxSnapshotEverySteps) return 0;
    const int64_t n = std::llround(x);
    return n >= 1 && std::abs(x - static_cast<double>(n)) < 1e-9 * x ? n : 0;
  };
  const int64_t tick = steps_of(control_rate_Hz);
  const int64_t row = steps_of(telemetry_rate_Hz);
  if (tick == 0) return 1;
  if (row > 0 && row % tick == 0) return static_cast<int>(row);  // the rows' steps (all ticks)
  return static_cast<int>(tick);  // rows on ticks in between: every tick is a snapshot step
}

struct StressRunner::Track {
  VehicleId id;
  const std::vector<TelemetrySignal>* signals = nullptr;  // the deterministic ones (shared
                                                          // by all vehicles with as many
                                                          // sensors: signal_tables_)
  std::string name;
  int64_t k = 0;        // rows at t = k / telemetry_rate_Hz, k >= 1 (the first at the end of
  double next_s = 0.0;  // the first period: a snapshot step, whatever snapshot_every_steps)
  uint64_t hash = 0xCBF29CE484222325ull;  // FNV-1a over its telemetry rows
};

StressRunner::StressRunner() = default;
StressRunner::~StressRunner() = default;

Result<std::unique_ptr<StressRunner>> StressRunner::create(const Scenario& scenario, const StressConfig& c) {
  using R = Result<std::unique_ptr<StressRunner>>;
  if (std::string e = validate_stress_config(c); !e.empty()) return R::failure(e);
  std::unique_ptr<StressRunner> r(new StressRunner());
  try {
    if (std::string e = r->setup(scenario, c); !e.empty()) return R::failure(scenario.source + ": " + e);
  } catch (const std::exception& e) {
    return R::failure(scenario.source + ": " + e.what());
  }
  return R(std::move(r));
}

std::string StressRunner::setup(const Scenario& sc, const StressConfig& c) {
  config_ = c;
  duration_s_ = sc.duration_s;
  const double t0 = wall_now_s();
  WorldDef wd = sc.world;
  wd.threads = c.threads;
  wd.parallel_min_items = c.parallel_min_items;
  wd.reserve_vehicles = std::max<int>(wd.reserve_vehicles, static_cast<int>(sc.vehicles.size()));
  wd.reserve_avatars = std::max<int>(wd.reserve_avatars, static_cast<int>(sc.avatars.size()));
  const double control_rate_Hz = sc.vehicles.empty() ? 0.0 : sc.vehicles[0].def.nominal.control_rate_Hz;
  wd.snapshot_every_steps =
      c.snapshot_every_step ? 1 : stress_snapshot_every(wd.physics_dt_s, control_rate_Hz, c.telemetry_rate_Hz);
  if (std::string e = validate_world_def(wd); !e.empty()) return e;
  world_ = std::make_unique<World>(wd);
  world_->set_profiling(c.profile_every);
  events_.reserve(4096);
  // memory per vehicle: measured from here (the empty world and the runner's buffers are
  // fixed costs, not per vehicle)
  rss_before_MiB_ = resident_set_MiB();
  heap_before_B_ = heap_in_use_bytes();
  ids_.reserve(sc.vehicles.size());
  tracks_.reserve(sc.vehicles.size());
  // one signal table per sensor count, shared by the tracks (a copy per vehicle was
  // ~10 KiB of names and getters each); sized once, so the tracks' pointers stay valid
  signal_tables_.assign(static_cast<size_t>(kMaxSensors) + 1, {});
  for (size_t i = 0; i < sc.vehicles.size(); ++i) {
    const ScenarioVehicle& v = sc.vehicles[i];
    Result<VehicleId> id = add_scenario_vehicle(*world_, v, i);
    if (!id) return id.error();
    ids_.push_back(id.value());
    Track tr;
    tr.id = id.value();
    const int n_sensors = std::clamp(world_->vehicle(id.value()).n_sensors, 0, kMaxSensors);
    std::vector<TelemetrySignal>& table = signal_tables_[static_cast<size_t>(n_sensors)];
    if (table.empty()) {
      for (TelemetrySignal& s : telemetry_signals(n_sensors))
        if (!s.wall_clock) table.push_back(std::move(s));
    }
    tr.signals = &table;
    tr.name = v.def.name;
    tr.k = 1;
    tr.next_s = 1.0 / c.telemetry_rate_Hz;
    const size_t slot = static_cast<size_t>(id.value().index);
    if (track_of_slot_.size() <= slot) track_of_slot_.resize(slot + 1, -1);
    track_of_slot_[slot] = static_cast<int>(tracks_.size());
    tracks_.push_back(std::move(tr));
  }
  // the telemetry stage runs per vehicle on the World's pool, right after each vehicle's step
  world_->set_vehicle_observer(&StressRunner::observe, this);
  if (std::string e = add_scenario_avatars(*world_, sc.avatars); !e.empty()) return e;

  StressSummary& s = summary_;
  s.vehicles = static_cast<int>(sc.vehicles.size());
  s.avatars = static_cast<int>(sc.avatars.size());
  s.threads = world_->threads();
  s.parallel_min_items = wd.parallel_min_items;
  s.seed = wd.seed;
  s.physics_dt_s = wd.physics_dt_s;
  s.control_rate_Hz = sc.vehicles.empty() ? 0.0 : sc.vehicles[0].def.nominal.control_rate_Hz;
  s.snapshot_every_steps = wd.snapshot_every_steps;
  s.setup_s = wall_now_s() - t0;
  return "";
}

void StressRunner::after_step() {
  // (World after a step) => events counted and hashed (the telemetry rows and failures are
  // counted per vehicle during the step: observe)
  events_.clear();
  world_->drain_events(events_);
  for (const WorldEvent& e : events_) {
    ++summary_.events;
    const int kind = static_cast<int>(e.kind);
    fnv_value(hash_, kind);
    fnv_value(hash_, e.step);
    fnv_value(hash_, e.vehicle.index);
    fnv_value(hash_, e.avatar.index);
    fnv_value(hash_, e.sensor);
    const int state = (e.active ? 1 : 0) | (e.level << 1);
    fnv_value(hash_, state);
    const int partner = static_cast<int>(e.partner.kind);
    fnv_value(hash_, partner);
    fnv_value(hash_, e.partner.vehicle.index);
    fnv_value(hash_, e.partner.avatar.index);
    switch (e.kind) {
      case WorldEventKind::ButtonChanged:
        if (e.active) ++summary_.button_presses;
        break;
      case WorldEventKind::ContactBegan:
        ++summary_.contacts;
        if (e.partner.kind == ContactPartnerKind::Vehicle) ++summary_.contacts_vehicle_vehicle;
        if (e.partner.kind == ContactPartnerKind::Avatar) ++summary_.contacts_avatar;
        if (e.partner.kind == ContactPartnerKind::Ground) ++summary_.contacts_ground;
        break;
      case WorldEventKind::ActionStarted: ++summary_.avatar_actions; break;
      default: break;
    }
  }

}

void StressRunner::observe(void* ctx, VehicleId id, const VehicleSnapshot& s) {
  // (a vehicle's snapshot after a snapshot step, on the World's pool) => the row a recorder
  // at telemetry_rate_Hz would write hashed into its own track (its failures are counted by
  // the World on every tick: World::vehicle_health)
  StressRunner& r = *static_cast<StressRunner*>(ctx);
  if (id.index < 0 || id.index >= static_cast<int>(r.track_of_slot_.size())) return;
  const int ti = r.track_of_slot_[static_cast<size_t>(id.index)];
  if (ti < 0) return;
  Track& tr = r.tracks_[static_cast<size_t>(ti)];
  if (!s.control_tick) return;
  const double t = s.t_s;
  if (t < tr.next_s - 1e-9) return;
  for_each_telemetry_value(*tr.signals, s, [&tr](double x) { fnv_word(tr.hash, x); });
  const double period = 1.0 / r.config_.telemetry_rate_Hz;
  while (tr.next_s <= t + 1e-9) tr.next_s = static_cast<double>(++tr.k) * period;
}

const StressSummary& StressRunner::run(const std::function<void(const StressProgress&)>& progress) {
  StressSummary& s = summary_;
  const int64_t end_step = std::llround(duration_s_ / world_->dt_s());
  const int64_t steady_step = std::min<int64_t>(end_step, std::llround(1.0 / world_->dt_s()));
  const int64_t half_step = end_step / 2;
  const double w0 = wall_now_s();
  const double c0 = process_cpu_s();
  const int64_t a0 = allocations_now();
  int64_t a_steady = -1, a_half = -1;
  double next_progress = config_.progress_interval_s;
  while (world_->step_count() < end_step) {
    world_->step();
    after_step();
    if (world_->step_count() == steady_step) a_steady = allocations_now();
    if (world_->step_count() == half_step) a_half = allocations_now();
    const double t = world_->time_s();
    if (progress && t >= next_progress - 1e-9) {
      progress(StressProgress{t, duration_s_, wall_now_s() - w0});
      while (next_progress <= t + 1e-9) next_progress += config_.progress_interval_s;
    }
  }
  const int64_t a1 = allocations_now();
  s.wall_s = wall_now_s() - w0;
  s.cpu_s = process_cpu_s() - c0;
  s.load_average_1min = load_average_1min();
  if (progress) progress(StressProgress{world_->time_s(), duration_s_, s.wall_s});
  s.steps = world_->step_count();
  s.sim_s = world_->time_s();
  const double vsteps = static_cast<double>(s.vehicles) * static_cast<double>(s.steps);
  s.real_time_factor = s.wall_s > 0 ? s.sim_s / s.wall_s : 0.0;
  s.vehicle_steps_per_s = s.wall_s > 0 ? vsteps / s.wall_s : 0.0;
  s.us_per_vehicle_step = vsteps > 0 ? 1e6 * s.wall_s / vsteps : 0.0;
  s.cpu_us_per_vehicle_step = vsteps > 0 ? 1e6 * s.cpu_s / vsteps : 0.0;
  s.profile = world_->profile();
  if (a0 >= 0) {
    s.allocations_in_loop = a1 - a0;
    s.allocations_in_steady_state = a_steady >= 0 ? a1 - a_steady : 0;
    s.allocations_in_second_half = a_half >= 0 ? a1 - a_half : 0;
  }
  // memory
  s.rss_before_MiB = rss_before_MiB_;
  s.rss_after_MiB = resident_set_MiB();
  if (s.vehicles > 0) {
    s.rss_per_vehicle_KiB = (s.rss_after_MiB - rss_before_MiB_) * 1024.0 / s.vehicles;
    s.heap_per_vehicle_KiB = (heap_in_use_bytes() - heap_before_B_) / 1024.0 / s.vehicles;
  }
  // sizeof-based accounting of what every vehicle holds (heap parts measured above); the
  // collision shape is one per geometry, shared by all vehicles (engine/vehicle_shape.hpp)
  const VehicleDef& def0 = world_->vehicle_def(ids_.front());
  const size_t children = static_cast<size_t>(5 + def0.plant_def.ring_segments);  // body, 4 arms, ring
  const size_t shapes = sizeof(btCompoundShape) + 5 * sizeof(btBoxShape) +
                        static_cast<size_t>(def0.plant_def.ring_segments) * sizeof(btCapsuleShape) +
                        children * (sizeof(btCompoundShapeChild) + sizeof(btDbvtNode));
  s.sizeof_per_vehicle = {
      {"VehicleSnapshot", sizeof(VehicleSnapshot)},
      {"VehicleDef", sizeof(VehicleDef)},
      {"VehicleParams x3 (def, plant, stack)", 3 * sizeof(VehicleParams)},
      {"StackTelemetry (the stack's own)", sizeof(StackTelemetry)},
      {"btRigidBody", sizeof(btRigidBody)},
      {"collision shapes (one shared compound per geometry: its size / N)",
       s.vehicles > 0 ? shapes / static_cast<size_t>(s.vehicles) : shapes},
  };
  // the telemetry hash: the events' hash, then each vehicle's rows in slot order
  uint64_t h = hash_;
  s.control_ticks = 0;
  s.failures.clear();
  for (Track& tr : tracks_) {
    const VehicleHealth& vh = world_->vehicle_health(tr.id);
    if (vh.failed()) {
      s.failures.push_back(VehicleFailure{tr.name, vh});
    }
    s.control_ticks += vh.control_ticks;
    fnv_value(h, tr.hash);
  }
  s.events_dropped = world_->events_dropped();
  s.telemetry_hash = h;
  s.world_hash = world_->state_hash();
  return s;
}

const BareComparison& StressRunner::compare_bare(int rounds) {
  BareComparison& c = summary_.vs_bare;
  c = BareComparison{};
  if (rounds < 1 || rounds > kMaxBareComparisonRounds) {
    throw std::invalid_argument("compare_bare: rounds must be in [1, " + std::to_string(kMaxBareComparisonRounds) +
                                "] (got " + std::to_string(rounds) + ")");
  }
  std::vector<VehicleDef> defs;
  defs.reserve(ids_.size());
  for (const VehicleId id : ids_) defs.push_back(world_->vehicle_def(id));
  BareBulletWorld bare(world_->def(), defs);
  const int n = static_cast<int>(defs.size());
  const int round_steps = AlternatingRounds::steps_per_round(n);
  for (int k = 0; k < round_steps; ++k) bare.step();  // its first steps set up pairs and pools
  world_->set_profiling(0);
  AlternatingRounds timed;  // ours = A, bare = B
  timed.reserve(rounds);
  auto step_ours = [this] {
    world_->step();
    after_step();
  };
  for (int r = 0; r < rounds; ++r) timed.round(round_steps, step_ours, [&bare] { bare.step(); }, process_cpu_s);
  world_->set_profiling(config_.profile_every);
  const double vsteps = static_cast<double>(rounds) * round_steps * std::max(n, 1);
  c.rounds = rounds;
  c.steps_per_round = round_steps;
  c.ours_cpu_us_per_vehicle_step = 1e6 * timed.a_s() / vsteps;
  c.bare_cpu_us_per_vehicle_step = 1e6 * timed.b_s() / vsteps;
  c.ratio_median = timed.median();
  c.ratio_min = timed.min();
  c.ratio_max = timed.max();
  c.bare_mean_height_m = bare.mean_height_m();
  return c;
}

nlohmann::json StressSummary::to_json() const {
  using json = nlohmann::json;
  json stages = json::object();
  const double steps_d = static_cast<double>(steps);
  auto stage_row = [&](double total_s) {
    return json{{"total_s", total_s},
                {"us_per_step", steps > 0 ? 1e6 * total_s / steps_d : 0.0},
                {"us_per_vehicle_step", steps > 0 && vehicles > 0 ? 1e6 * total_s / (steps_d * vehicles) : 0.0},
                {"share_of_wall", wall_s > 0 ? total_s / wall_s : 0.0}};
  };
  for (int k = 0; k < kWorldStageCount; ++k) {
    const WorldStage st = static_cast<WorldStage>(k);
    stages[to_string(st)] = stage_row(profile.estimate_s(st));
  }
  json stack_stages = json::object();
  for (int k = 0; k < StackStageTimes::kCount; ++k) stack_stages[stack_stage_name(k)] = stage_row(profile.estimate_stack_s(k));
  stages["stack_stages"] = stack_stages;
  json fails = json::array();
  for (const VehicleFailure& f : failures) {
    fails.push_back({{"vehicle", f.vehicle},
                     {"first_t_s", f.health.first_failure_t_s},
                     {"non_finite_ticks", f.health.non_finite},
                     {"bad_measurement_ticks", f.health.bad_measurement},
                     {"split_fallback_ticks", f.health.split_fallback},
                     {"mixer_saturated_ticks", f.health.mixer_saturated},
                     {"tilt_limited_ticks", f.health.tilt_limited},
                     {"pose_invalid_ticks", f.health.pose_invalid}});
  }
  json j{
      {"config",
       {{"vehicles", vehicles},
        {"avatars", avatars},
        {"threads", threads},
        {"parallel_min_items", parallel_min_items},
        {"seed", seed},
        {"physics_rate_Hz", physics_dt_s > 0 ? 1.0 / physics_dt_s : 0.0},
        {"control_rate_Hz", control_rate_Hz},
        {"snapshot_every_steps", snapshot_every_steps},
        {"build_arch", PHUI_BUILD_ARCH}}},  // -march of our code (CMake PHUI_ARCH)
      {"sim_s", sim_s},
      {"steps", steps},
      {"speed",
       {{"wall_s", wall_s},
        {"cpu_s", cpu_s},
        {"setup_s", setup_s},
        {"real_time_factor", real_time_factor},
        {"vehicle_steps_per_s", vehicle_steps_per_s},
        {"us_per_vehicle_step", us_per_vehicle_step},
        {"cpu_us_per_vehicle_step", cpu_us_per_vehicle_step},
        {"load_average_1min", load_average_1min},
        {"profiled_steps", profile.sampled_steps}}},
      {"stages", stages},
      {"memory",
       {{"rss_before_MiB", rss_before_MiB},
        {"rss_after_MiB", rss_after_MiB},
        {"rss_per_vehicle_KiB", rss_per_vehicle_KiB},
        {"heap_per_vehicle_KiB", heap_per_vehicle_KiB},
        {"sizeof_bytes", sizeof_per_vehicle}}},
      {"allocations", {{"in_loop", allocations_in_loop}, {"after_first_second", allocations_in_steady_state},
                       {"second_half", allocations_in_second_half}}},
      {"counts",
       {{"contacts", contacts},
        {"contacts_vehicle_vehicle", contacts_vehicle_vehicle},
        {"contacts_avatar", contacts_avatar},
        {"contacts_ground", contacts_ground},
        {"button_presses", button_presses},
        {"avatar_actions", avatar_actions},
        {"events", events},
        {"events_dropped", events_dropped},
        {"control_ticks", control_ticks}}},
      {"failures", fails},
      {"telemetry_hash", hex64(telemetry_hash)},
      {"world_hash", hex64(world_hash)}};
  if (vs_bare.rounds > 0) {
    j["vs_bare"] = {{"rounds", vs_bare.rounds},
                    {"steps_per_round", vs_bare.steps_per_round},
                    {"ours_cpu_us_per_vehicle_step", vs_bare.ours_cpu_us_per_vehicle_step},
                    {"bare_cpu_us_per_vehicle_step", vs_bare.bare_cpu_us_per_vehicle_step},
                    {"ratio_median", vs_bare.ratio_median},
                    {"ratio_min", vs_bare.ratio_min},
                    {"ratio_max", vs_bare.ratio_max},
                    {"bare_mean_height_m", vs_bare.bare_mean_height_m}};
  }
  return j;
}

}  // namespace phui
