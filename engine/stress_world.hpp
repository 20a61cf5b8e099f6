#pragma once
// StressWorld: many ring-equipped vehicles pushed by a crowd, run headless and measured.
//   make_stress_scenario: (StressConfig[, template scenario]) => Scenario — N vehicles on a
//                         grid, M avatars with seeded random scripts
//   StressRunner:         (Scenario, threads, profiling) => World stepped to the end →
//                         StressSummary (speed, time per stage, memory, contacts, button
//                         presses, stack failures, telemetry hash); then, if asked, the
//                         cost per vehicle-step against bare Bullet (compare_bare)
//
// Layout (cell spacing s = spacing_m, grid ⌈√N⌉ columns, all at altitude_m): vehicle i
// takes role i mod 4 —
//   0 hover      at its cell centre;
//   1 circle     of diameter 0.3 s about its cell centre at 0.3 m/s;
//   2, 3 cross   vehicles i and i + 1 (same row) fly waypoints back and forth between
//                their two cell centres (cruise 0.5 m/s: rest-to-rest quintic segments of
//                1.875 s/0.5 m/s each) on lines 0.4 m apart, so that their rings
//                (radius L = 0.34 m) overlap by 2L − 0.4 = 0.28 m when they meet mid-way
//                (as configs/scenarios/multi-uav.json's runners): they bump, the buttons
//                feel it, the admittance yields, they deflect and pass (a vehicle of role 2
//                without a partner in its row hovers, and so does its neighbour).
// Every vehicle uses the template's params with admittance σ = sigma_Npm (default 0.5 N/m,
// as in configs/scenarios/multi-uav.json: pushes are undone) and offset limit 0.4 s, so a
// vehicle never wanders into the next cell for long.
// Avatar j's home is half a cell south of the middle cell of its block of ⌈N/M⌉
// consecutive cells. From t = 0.3–0.8 s on it picks a random vehicle among its home cell,
// that cell's row neighbours and the three cells of the row below, and a random action:
// push a random button (2–6 N, 0.4–1.2 s, follow), push at a random ring angle (same), an
// impact (0.6–1.5 m/s) or a pull (2–4 N, 0.4–1 s); 1.2 s + the press later it retreats
// home, and 0.8–2 s after that starts the next action. Hands move at 1.5 m/s and collide
// with whatever is on their way (the crossing lanes). All draws come from
// Rng(derive_seed(seed, stream::kUser + 7, j)): the same config gives the same scenario.
// With a template scenario (--scenario FILE): its world (dt, seed unless given, wind,
// solver) and its first vehicle (params, sensors, plant options) and first avatar (if any)
// are the templates; its own vehicles, avatars and expectations are not used.
//
// Determinism: the summary's telemetry_hash is FNV-1a over every World event (kind, step,
// vehicle, avatar, sensor, state, partner), then over each vehicle's own FNV-1a (one
// 64-bit word per value) of every deterministic telemetry signal (telemetry_signals.hpp, wall-clock columns excluded) at
// every telemetry tick (the first control tick at or after t = k / telemetry_rate_Hz,
// k >= 1), in slot order; equal hashes for different thread counts mean identical runs.
// The rows are read and hashed per vehicle on the World's pool, right after the vehicle's
// part of a snapshot step (World::set_vehicle_observer; the World writes snapshots at the
// rows' steps only: stress_snapshot_every), like a recorder per vehicle would. Stack
// failures are the World's per-tick counts (World::vehicle_health). Wall-clock numbers
// (speed, stage times) are never hashed.
// Not thread-safe (one runner per thread); the World's own pool does the parallel work.
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/scenario.hpp"
#include "engine/telemetry_signals.hpp"
#include "engine/world.hpp"
#include "engine/world_profile.hpp"
#include "vehicles/result.hpp"

namespace phui {

struct StressConfig {
  int vehicles = 100;
  int avatars = 0;
  double duration_s = 10.0;
  int threads = 1;                      // WorldDef::threads
  int parallel_min_items = WorldDef{}.parallel_min_items;  // WorldDef::parallel_min_items
  uint64_t seed = 1;
  bool seed_given = true;               // false: keep a template scenario's seed
  double physics_dt_s = 0.001;          // 1 kHz (a template's dt wins when not given)
  bool physics_dt_given = false;
  double control_rate_Hz = 500.0;       // every stack (must divide the physics rate)
  double spacing_m = 2.0;               // grid cell
  double altitude_m = 1.5;
  double sigma_Npm = 0.5;               // admittance stiffness (pushes are undone)
  double telemetry_rate_Hz = 100.0;     // telemetry stage: rows read per vehicle per second
  int profile_every = 17;               // World::set_profiling (0: no stage times)
  // snapshots every step instead of at the telemetry rows' steps (stress_snapshot_every):
  // the same results, at the cost of writing every snapshot every step (measurements)
  bool snapshot_every_step = false;
  double progress_interval_s = 1.0;     // sim time between progress reports
};

// "" when valid, else what is wrong ("vehicles: must be in [1, 100000] (got 0)").
std::string validate_stress_config(const StressConfig& c);

// The stress world as a scenario (vehicles, avatars, scripts; no expectations).
// `base`: optional template scenario (see above).
Result<Scenario> make_stress_scenario(const StressConfig& c, const Scenario* base = nullptr);

// The WorldDef::snapshot_every_steps the stress runner uses. Its telemetry rows are the
// snapshots of the first control tick at or after each multiple of the telemetry period,
// so every step that can be one must be a snapshot step: the steps of the period when they
// are a multiple of the ticks' (100 Hz rows, 1 kHz physics, 500 Hz stack: 10), else every
// tick; 1 when the stack's period is not a whole number of steps. The rows, the telemetry
// hash and every other output are then the same as with 1 (the vehicles tick from step 0).
int stress_snapshot_every(double physics_dt_s, double control_rate_Hz, double telemetry_rate_Hz);

// A vehicle whose stack reported a failure, and its counts (World::vehicle_health).
struct VehicleFailure {
  std::string vehicle;
  VehicleHealth health;
};

// Ours against bare Bullet stepping the same bodies (StressRunner::compare_bare).
inline constexpr int kMaxBareComparisonRounds = 1000;
struct BareComparison {
  int rounds = 0;                        // 0: not measured
  int steps_per_round = 0;               // per side
  double ours_cpu_us_per_vehicle_step = 0.0;  // process CPU time over all rounds
  double bare_cpu_us_per_vehicle_step = 0.0;
  double ratio_median = 0.0;             // of the rounds' ours / bare
  double ratio_min = 0.0, ratio_max = 0.0;
  double bare_mean_height_m = 0.0;       // after the rounds (the bare bodies hover)
};

struct StressSummary {
  // what ran
  int vehicles = 0, avatars = 0, threads = 1;
  int parallel_min_items = 0;           // WorldDef::parallel_min_items
  uint64_t seed = 0;
  double physics_dt_s = 0.0, control_rate_Hz = 0.0;
  int snapshot_every_steps = 1;         // WorldDef::snapshot_every_steps (stress_snapshot_every)
  double sim_s = 0.0;
  int64_t steps = 0;
  // speed (wall clock: not deterministic)
  double wall_s = 0.0;                  // the stepping loop (setup excluded)
  double cpu_s = 0.0;                   // process CPU time of the loop (all threads)
  double real_time_factor = 0.0;        // sim_s / wall_s
  double vehicle_steps_per_s = 0.0;     // vehicles · steps / wall_s
  double us_per_vehicle_step = 0.0;     // wall_s / (vehicles · steps)
  double cpu_us_per_vehicle_step = 0.0;
  double setup_s = 0.0;                 // building the world
  double load_average_1min = -1.0;      // /proc/loadavg when the loop ended (-1: unknown)
  // time per stage (estimated from the sampled steps; see world_profile.hpp)
  WorldProfile profile;
  // memory
  double rss_before_MiB = 0.0, rss_after_MiB = 0.0;
  double rss_per_vehicle_KiB = 0.0;     // (RSS at the end − RSS of the empty world) / N
  double heap_per_vehicle_KiB = 0.0;    // malloc'd bytes in use (mallinfo2), same delta / N
  nlohmann::json sizeof_per_vehicle;    // sizeof-based accounting of the known parts
  // allocations during the stepping loop (-1: no counter installed, see set_alloc_counter)
  int64_t allocations_in_loop = -1;
  int64_t allocations_in_steady_state = -1;  // after the first second of sim time
  // in the second half of the run: Bullet's allocator (engine/bullet_heap.hpp) recycles the
  // blocks of pairs that ended, and the World reserves blocks for as many pairs as it has
  // vehicles and avatars (engine/bullet_pair_reserve.hpp), so all three are 0 unless more
  // pairs form at once than that
  int64_t allocations_in_second_half = -1;
  // what happened (deterministic)
  int64_t contacts = 0;                 // ContactBegan events (vehicle side)
  int64_t contacts_vehicle_vehicle = 0; // ... with another vehicle (counted on both)
  int64_t contacts_avatar = 0;          // ... with an avatar's hand
  int64_t contacts_ground = 0;
  int64_t button_presses = 0;           // ButtonChanged events to active
  int64_t avatar_actions = 0;           // ActionStarted events
  int64_t events = 0;
  uint64_t events_dropped = 0;
  int64_t control_ticks = 0;
  std::vector<VehicleFailure> failures; // vehicles with a failure (NaN, bad measurement, split
                                        // fallback, mixer saturation), in slot order
  uint64_t telemetry_hash = 0;
  uint64_t world_hash = 0;              // World::state_hash() at the end
  // after the run, if asked (wall-clock: not deterministic)
  BareComparison vs_bare;

  nlohmann::json to_json() const;
};

struct StressProgress {
  double t_s = 0.0, duration_s = 0.0, wall_s = 0.0;
};

// Counts heap allocations (operator new) if the binary installs a counter: a function
// returning the running total. Without one, allocation counts are reported as -1.
void set_alloc_counter(uint64_t (*count)());

class StressRunner {
 public:
  // Builds the world (threads and profiling from `c`; the scenario from
  // make_stress_scenario). Errors name the part the World rejected.
  static Result<std::unique_ptr<StressRunner>> create(const Scenario& scenario, const StressConfig& c);
  ~StressRunner();

  // Steps to the scenario's duration, calling `progress` every progress_interval_s of sim
  // time (may be empty), and returns the summary.
  const StressSummary& run(const std::function<void(const StressProgress&)>& progress = {});

  // After run(): the cost per vehicle-step of this world against bare Bullet stepping the
  // same bodies (BareBulletWorld: the vehicles' defs, the world's ground, solver and step;
  // hover rotor forces; no ring model, sensors, estimator, stack or avatars). `rounds`
  // (1..kMaxBareComparisonRounds) rounds in turn (engine/alternating_rounds.hpp), each
  // side AlternatingRounds::steps_per_round(N) steps after one untimed step; the ratio is
  // the median of the rounds' ratios. The world steps on past its duration with profiling
  // off and the runner's telemetry rows still read (its cost is the stress world's); the
  // summary's other fields stay as run() wrote them. Process CPU time: with threads > 1
  // ours is the sum over the threads.
  const BareComparison& compare_bare(int rounds);

  const World& world() const { return *world_; }

 private:
  StressRunner();
  std::string setup(const Scenario& scenario, const StressConfig& c);
  void after_step();
  // World::VehicleObserver: one vehicle's telemetry row and failures, on the World's pool
  static void observe(void* ctx, VehicleId id, const VehicleSnapshot& snapshot);

  StressConfig config_;
  double duration_s_ = 0.0;
  std::unique_ptr<World> world_;
  std::vector<VehicleId> ids_;
  struct Track;  // per vehicle: telemetry signals, next tick, failures
  std::vector<Track> tracks_;
  std::vector<int> track_of_slot_;  // World slot index -> index into tracks_ (-1: none)
  std::vector<std::vector<TelemetrySignal>> signal_tables_;  // [n_sensors] (see setup)
  std::vector<WorldEvent> events_;
  uint64_t hash_ = 0xCBF29CE484222325ull;
  StressSummary summary_;
  double rss_before_MiB_ = 0.0;
  double heap_before_B_ = 0.0;
};

// Resident set size of this process in MiB (/proc/self/statm; 0 if unreadable).
double resident_set_MiB();
// Heap bytes in use (mallinfo2: arenas + mmapped chunks).
double heap_in_use_bytes();

}  // namespace phui
