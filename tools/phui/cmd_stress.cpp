// phui stress: many ring-equipped vehicles and a crowd pushing them, headless, measured.
// (options) => (progress on stderr; summary on stdout: speed, time per stage, memory per
//   vehicle, allocations, contacts, button presses, stack failures, hashes; --out FILE:
//   the same as JSON; exit 0, 1 when a vehicle went non-finite or its stack saw a bad
//   measurement, 2 on bad usage)
//
//   phui stress --vehicles 1000 --threads 2 --duration 10 --out stress.json
//   phui stress --vehicles 100 --avatars 20 --seed 7
//   phui stress --scenario configs/scenarios/multi-uav.json --vehicles 50 --dump-scenario s.json
//   phui stress --vehicles 1000 --duration 1 --compare-bare 11   # + ours vs bare Bullet
//
// The world is engine/stress_world.hpp's (grid of hovering, circling and crossing vehicles,
// avatars pushing at random). Heap allocations are counted by the phui binary's operator
// new (alloc_counter.cpp; a relaxed atomic increment) and by Bullet's allocator
// (engine/bullet_heap.hpp: the blocks it had to take from malloc).

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <new>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/bullet_heap.hpp"
#include "engine/scenario.hpp"
#include "engine/stress_world.hpp"
#include "engine/world.hpp"
#include "tools/phui/alloc_counter.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "tools/phui/parallel_min_option.hpp"
#include "tools/phui/progress_line.hpp"

namespace {
// heap allocations so far: operator new (alloc_counter.cpp) and the system-heap blocks
// Bullet's allocator took (engine/bullet_heap.hpp; blocks it recycled are not counted)
uint64_t heap_allocations() { return phui::cli::allocation_count() + phui::bullet_heap::stats().fresh; }
}  // namespace

namespace phui::cli {
namespace {

void print_summary(const StressSummary& s) {
  std::printf("stress: %d vehicles, %d avatars, %d thread%s, seed %llu, physics %.0f Hz, stack %.0f Hz, "
              "snapshots every %d step%s; built for %s\n",
              s.vehicles, s.avatars, s.threads, s.threads == 1 ? "" : "s", static_cast<unsigned long long>(s.seed),
              s.physics_dt_s > 0 ? 1.0 / s.physics_dt_s : 0.0, s.control_rate_Hz, s.snapshot_every_steps,
              s.snapshot_every_steps == 1 ? "" : "s", PHUI_BUILD_ARCH);
  if (s.threads > 1 && s.vehicles + s.avatars < s.parallel_min_items) {
    std::printf("  (fewer than %d vehicles and avatars: the passes run on one thread; --parallel-min 0 uses all)\n",
                s.parallel_min_items);
  }
  std::printf("  %.2f s simulated (%lld steps) in %.2f s wall: %.3fx real time, %.3g vehicle-steps/s, "
              "%.2f us wall / %.2f us CPU per vehicle-step (load average %.2f; setup %.2f s)\n\n",
              s.sim_s, static_cast<long long>(s.steps), s.wall_s, s.real_time_factor, s.vehicle_steps_per_s,
              s.us_per_vehicle_step, s.cpu_us_per_vehicle_step, s.load_average_1min, s.setup_s);
  const double steps = static_cast<double>(s.steps), vsteps = steps * s.vehicles;
  if (s.profile.sampled_steps > 0) {
    std::printf("  %-34s %12s %18s %8s\n", "stage", "us/step", "us/vehicle-step", "share of wall");
    auto row = [&](const std::string& name, double total_s) {
      std::printf("  %-34s %12.1f %18.3f %7.1f%%\n", name.c_str(), 1e6 * total_s / steps, 1e6 * total_s / vsteps,
                  s.wall_s > 0 ? 100.0 * total_s / s.wall_s : 0.0);
    };
    for (int k = 0; k < kWorldStageCount; ++k) {
      const WorldStage st = static_cast<WorldStage>(k);
      std::string name = to_string(st);
      if (st == WorldStage::Physics) name += " (Bullet step)";
      if (st == WorldStage::Contacts) name += " (manifolds, calling thread)";
      if (st == WorldStage::Vehicles) name += " (parallel section, wall)";
      if (st == WorldStage::Ring) name = "  contacts -> ring model, sensor";
      if (st == WorldStage::Truth) name = "  truth";
      if (st == WorldStage::Sensors) name = "  sensors (IMU, mocap)";
      if (st == WorldStage::Estimator) name = "  state estimator";
      if (st == WorldStage::Stack) name = "  stack (+ telemetry copy)";
      if (st == WorldStage::Observer) name = "  telemetry rows (read + hashed)";
      row(name, s.profile.estimate_s(st));
      if (st == WorldStage::Stack) {
        for (int j = 0; j < StackStageTimes::kCount; ++j)
          row(std::string("    ") + stack_stage_name(j), s.profile.estimate_stack_s(j));
      }
    }
    std::printf("  (per-vehicle stages are summed over %d worker%s; timed on %lld of %lld steps)\n\n", s.threads,
                s.threads == 1 ? "" : "s", static_cast<long long>(s.profile.sampled_steps),
                static_cast<long long>(s.profile.steps));
  }
  std::printf("  memory: %.1f KiB RSS per vehicle, %.1f KiB heap per vehicle (RSS %.1f -> %.1f MiB)\n",
              s.rss_per_vehicle_KiB, s.heap_per_vehicle_KiB, s.rss_before_MiB, s.rss_after_MiB);
  if (s.allocations_in_loop >= 0)
    std::printf("  heap allocations while stepping: %lld (after the first second: %lld, in the second half: %lld)\n",
                static_cast<long long>(s.allocations_in_loop), static_cast<long long>(s.allocations_in_steady_state),
                static_cast<long long>(s.allocations_in_second_half));
  std::printf("  contacts began: %lld (vehicle-vehicle %lld, avatar %lld, ground %lld), button presses %lld, "
              "avatar actions %lld, events %lld (dropped %llu)\n",
              static_cast<long long>(s.contacts), static_cast<long long>(s.contacts_vehicle_vehicle),
              static_cast<long long>(s.contacts_avatar), static_cast<long long>(s.contacts_ground),
              static_cast<long long>(s.button_presses), static_cast<long long>(s.avatar_actions),
              static_cast<long long>(s.events), static_cast<unsigned long long>(s.events_dropped));
  if (s.failures.empty()) {
    std::printf("  stack failures: none\n");
  } else {
    std::printf("  stack failures: %zu vehicle%s (ticks with NaN / bad measurement / split fallback / mixer "
                "saturation):\n",
                s.failures.size(), s.failures.size() == 1 ? "" : "s");
    size_t shown = 0;
    for (const VehicleFailure& f : s.failures) {
      if (++shown > 20) {
        std::printf("    ... and %zu more (see --out)\n", s.failures.size() - 20);
        break;
      }
      std::printf("    %-10s from t = %.3f s: %lld / %lld / %lld / %lld\n", f.vehicle.c_str(),
                  f.health.first_failure_t_s, static_cast<long long>(f.health.non_finite),
                  static_cast<long long>(f.health.bad_measurement), static_cast<long long>(f.health.split_fallback),
                  static_cast<long long>(f.health.mixer_saturated));
    }
  }
  std::printf("  telemetry hash %016llx, world hash %016llx\n", static_cast<unsigned long long>(s.telemetry_hash),
              static_cast<unsigned long long>(s.world_hash));
}

void print_bare_comparison(const BareComparison& b, int threads) {
  std::printf("  vs bare Bullet (the same bodies hovering; %d rounds of %d steps in turn, process CPU%s):\n"
              "    ours %.3f us, bare %.3f us per vehicle-step: ratio %.2f (median of the rounds; %.2f-%.2f)"
              "; bare bodies at %.2f m mean height\n",
              b.rounds, b.steps_per_round, threads > 1 ? ", ours summed over its threads" : "",
              b.ours_cpu_us_per_vehicle_step, b.bare_cpu_us_per_vehicle_step, b.ratio_median, b.ratio_min,
              b.ratio_max, b.bare_mean_height_m);
}

// (world) => FILE with one line per block of each vehicle's memory, "index object
// 0xaddress bytes" (World::vehicle_memory), after a header line; "" or what failed
std::string write_memory_map(const World& w, const std::string& path) {
  std::ofstream f(path);
  f << "# vehicle object address bytes\n";
  for (const VehicleId id : w.vehicle_ids()) {
    for (const MemoryRegion& r : w.vehicle_memory(id)) {
      char line[160];
      std::snprintf(line, sizeof line, "%d %s 0x%llx %zu\n", id.index, r.name.c_str(),
                    static_cast<unsigned long long>(r.address), r.bytes);
      f << line;
    }
  }
  f.flush();
  return f ? "" : "cannot write";
}

int run(int argc, char** argv) {
  CLI::App app{"Stress test: N ring-equipped vehicles (hover, circle, crossing) and M avatars pushing them at random, "
               "headless; prints speed, time per stage, memory, contacts and stack failures.",
               "phui stress"};
  StressConfig c;
  std::string scenario_path, out_path, dump_path, memory_map_path;
  bool quiet = false;
  int bare_rounds = 0;
  app.add_option("--vehicles,-n", c.vehicles, "number of vehicles")->capture_default_str();
  app.add_option("--avatars,-m", c.avatars, "number of avatars pushing them")->capture_default_str();
  app.add_option("--duration", c.duration_s, "simulated seconds")->capture_default_str();
  app.add_option("--threads,-j", c.threads, "threads for the per-vehicle work (results are identical for any)")
      ->capture_default_str();
  add_parallel_min_option(app, c.parallel_min_items);
  CLI::Option* seed_opt = app.add_option("--seed", c.seed, "world seed (noise, avatar scripts)")->capture_default_str();
  app.add_option("--scenario", scenario_path,
                 "template scenario: its world, first vehicle and first avatar are replicated");
  app.add_option("--out", out_path, "write the summary as JSON");
  app.add_option("--control-rate", c.control_rate_Hz, "stack rate [Hz]")->capture_default_str();
  CLI::Option* dt_opt = app.add_option("--physics-rate", c.physics_dt_s, "physics rate [Hz] (default 1000)");
  app.add_option("--spacing", c.spacing_m, "grid cell [m]")->capture_default_str();
  app.add_option("--profile-every", c.profile_every, "time 1 step in K stage by stage (0: off)")->capture_default_str();
  app.add_option("--dump-scenario", dump_path, "write the generated world as a scenario file (phui run can run it)");
  app.add_option("--memory-map", memory_map_path,
                 "write where each vehicle's objects are (vehicle, object, address, bytes; for "
                 "tools/pages_per_step.py --by-object)");
  app.add_option("--compare-bare", bare_rounds,
                 "after the run, ROUNDS rounds of this world and bare Bullet stepping the same bodies in turn "
                 "(1-1000; 0: off): cost per vehicle-step and their ratio")
      ->capture_default_str();
  app.add_flag("--snapshot-every-step", c.snapshot_every_step,
               "write every vehicle's snapshot every step (default: at the telemetry rows' steps only; the same "
               "results)");
  app.add_flag("--quiet", quiet, "no progress");
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (*dt_opt) {
    if (!(c.physics_dt_s > 0.0) || !std::isfinite(c.physics_dt_s)) {
      std::fprintf(stderr, "--physics-rate: must be > 0 Hz (got %g)\n", c.physics_dt_s);
      return 2;
    }
    c.physics_dt_s = 1.0 / c.physics_dt_s;
    c.physics_dt_given = true;
  }
  if (bare_rounds < 0 || bare_rounds > kMaxBareComparisonRounds) {
    std::fprintf(stderr, "--compare-bare: must be in [0, %d] rounds (got %d)\n", kMaxBareComparisonRounds, bare_rounds);
    return 2;
  }
  c.seed_given = scenario_path.empty() || *seed_opt;
  c.progress_interval_s = std::max(0.05, c.duration_s / 200.0);
  if (std::string e = validate_stress_config(c); !e.empty()) {
    std::fprintf(stderr, "phui stress: --%s\n", e.c_str());
    return 2;
  }

  // count allocations (operator new, and Bullet's allocator) from here on
  bullet_heap::install();
  set_alloc_counter(heap_allocations);

  std::optional<Scenario> base;
  if (!scenario_path.empty()) {
    Result<Scenario> loaded = load_scenario(scenario_path);
    if (!loaded) {
      std::fprintf(stderr, "%s\n", loaded.error().c_str());
      return 2;
    }
    if (loaded.value().vehicles.empty()) {
      std::fprintf(stderr, "%s: vehicles: the template needs at least one vehicle\n", scenario_path.c_str());
      return 2;
    }
    base = std::move(loaded.value());
  }
  Result<Scenario> scenario = make_stress_scenario(c, base ? &*base : nullptr);
  if (!scenario) {
    std::fprintf(stderr, "phui stress: %s\n", scenario.error().c_str());
    return 2;
  }
  if (!dump_path.empty()) {
    std::ofstream f(dump_path);
    f << scenario_to_json(scenario.value()).dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "--dump-scenario %s: cannot write\n", dump_path.c_str());
      return 2;
    }
  }
  if (!quiet) std::fprintf(stderr, "building %d vehicles and %d avatars...\n", c.vehicles, c.avatars);
  Result<std::unique_ptr<StressRunner>> runner = StressRunner::create(scenario.value(), c);
  if (!runner) {
    std::fprintf(stderr, "%s\n", runner.error().c_str());
    return 2;
  }
  if (!memory_map_path.empty()) {
    if (std::string e = write_memory_map(runner.value()->world(), memory_map_path); !e.empty()) {
      std::fprintf(stderr, "--memory-map %s: %s\n", memory_map_path.c_str(), e.c_str());
      return 2;
    }
  }
  ProgressLine progress(!quiet, "%6.2f");
  const StressSummary& s = runner.value()->run([&](const StressProgress& p) {
    progress.update(p.t_s, p.duration_s, p.wall_s);
  });
  print_summary(s);
  if (bare_rounds > 0) {
    if (!quiet) std::fprintf(stderr, "comparing with bare Bullet (%d rounds)...\n", bare_rounds);
    print_bare_comparison(runner.value()->compare_bare(bare_rounds), s.threads);
  }
  if (!out_path.empty()) {
    std::ofstream f(out_path);
    f << s.to_json().dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "--out %s: cannot write\n", out_path.c_str());
      return 2;
    }
    std::printf("  summary: %s\n", out_path.c_str());
  }
  for (const VehicleFailure& f : s.failures)
    if (f.health.non_finite > 0 || f.health.bad_measurement > 0) return 1;
  return 0;
}

const CliRegistration kRegistration{"stress", "many vehicles and avatars headless: speed, stage times, memory, failures",
                                    run};

}  // namespace
}  // namespace phui::cli
