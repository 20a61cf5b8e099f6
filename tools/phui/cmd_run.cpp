// phui run SCENARIO: runs a scenario headless, prints its metrics and expectations.
// (scenario file, options) => (progress on stderr, summary table + expectation lines on
//   stdout, RUN_DIR with --out; exit 0 all expectations pass, 1 one fails, 2 bad usage or
//   a bad scenario file, with the loader's message)
//
//   phui run configs/scenarios/paper-hil-sec7.json --out runs/hil
//   phui run configs/scenarios/multi-uav.json --seed 7 --realtime

#include <cmath>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/scenario.hpp"
#include "engine/scenario_runner.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "tools/phui/parallel_min_option.hpp"
#include "tools/phui/progress_line.hpp"

namespace phui::cli {
namespace {

std::string fmt(double x, const char* format = "%.3g") {
  if (std::isnan(x)) return "-";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

double metric(const ScenarioRunner& r, const std::string& vehicle, const std::string& name) {
  const std::optional<double> v = r.metrics().value(vehicle, name);
  return v ? *v : NAN;
}

void print_table(const ScenarioRunner& runner, const RunResult& res) {
  std::printf("scenario %s: %.2f s simulated (%lld steps, seed %llu) in %.2f s wall (%.0fx real time)\n\n",
              res.scenario.c_str(), res.sim_s, static_cast<long long>(res.steps),
              static_cast<unsigned long long>(res.seed), res.wall_s, res.wall_s > 0 ? res.sim_s / res.wall_s : 0.0);
  std::printf("%-10s %-22s %-22s %-22s %-22s %-10s %-9s %-9s %-9s %s\n", "vehicle", "rmse F_ext_H x/y/z [N]",
              "rmse tau_ext_B [N m]", "rmse F_int_H [N]", "rmse F_dis_H [N]", "contacts", "latency", "max|p-pd|",
              "recovery", "fallbacks");
  for (const std::string& v : runner.metrics().vehicles()) {
    auto triple = [&](const char* q, const char* f) {
      std::string s;
      for (const char* axis : {"x", "y", "z"})
        s += (s.empty() ? "" : " ") + fmt(metric(runner, v, std::string("rmse.") + q + "." + axis), f);
      return s;
    };
    const double n = metric(runner, v, "contacts.count");
    const std::string contacts = fmt(metric(runner, v, "contacts.detected"), "%.0f") + "/" + fmt(n, "%.0f");
    std::printf("%-10s %-22s %-22s %-22s %-22s %-10s %-9s %-9s %-9s %s\n", v.c_str(), triple("F_ext_H", "%.3f").c_str(),
                triple("tau_ext_B", "%.4f").c_str(), triple("F_int_H", "%.3f").c_str(), triple("F_dis_H", "%.3f").c_str(),
                contacts.c_str(), (fmt(metric(runner, v, "contacts.max_latency_s") * 1e3, "%.0f") + " ms").c_str(),
                (fmt(metric(runner, v, "tracking.max_err_p_d_m"), "%.2f") + " m").c_str(),
                (fmt(metric(runner, v, "pushes.max_recovery_s"), "%.1f") + " s").c_str(),
                fmt(metric(runner, v, "solver.fallbacks"), "%.0f").c_str());
  }
  std::printf("\n");
}

int run(int argc, char** argv) {
  CLI::App app{"Run a scenario headless: progress, metrics, expectations (exit 1 if one fails).", "phui run"};
  std::string scenario_path, out_dir;
  uint64_t seed = 0;
  int threads = 1;
  int parallel_min = WorldDef{}.parallel_min_items;
  bool realtime = false, quiet = false;
  app.add_option("scenario", scenario_path, "scenario file (configs/scenarios/*.json)")->required();
  app.add_option("--out", out_dir, "write the run directory (telemetry CSV, scenario.json, summary.json, events.jsonl)");
  CLI::Option* seed_opt = app.add_option("--seed", seed, "replace the scenario's world seed");
  app.add_option("--threads,-j", threads, "threads for the per-vehicle work and Bullet's per-body loops (results are identical for any)")
      ->check(CLI::Range(1, 64));
  add_parallel_min_option(app, parallel_min);
  app.add_flag("--realtime", realtime, "pace the simulation to wall-clock time");
  app.add_flag("--quiet", quiet, "no progress and no table: only failed expectations");
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  Result<Scenario> scenario = load_scenario(scenario_path);
  if (!scenario) {
    std::fprintf(stderr, "%s\n", scenario.error().c_str());
    return 2;
  }
  scenario.value().world.threads = threads;
  scenario.value().world.parallel_min_items = parallel_min;
  RunOptions options;
  if (*seed_opt) options.seed = seed;
  options.realtime = realtime;
  options.out_dir = out_dir;
  ProgressLine progress(!quiet, "%7.1f");
  options.progress = [&](const RunProgress& p) { progress.update(p.t_s, p.duration_s, p.wall_s); };
  options.progress_interval_s = std::max(0.05, scenario.value().duration_s / 200.0);

  Result<std::unique_ptr<ScenarioRunner>> runner = ScenarioRunner::create(scenario.value(), options);
  if (!runner) {
    std::fprintf(stderr, "%s\n", runner.error().c_str());
    return 2;
  }
  const RunResult& res = runner.value()->run();

  if (!quiet) print_table(*runner.value(), res);
  int failed = 0;
  for (const ExpectationResult& e : res.expectations) {
    if (!e.pass) ++failed;
    if (!e.pass || !quiet) std::printf("%s\n", e.line().c_str());
  }
  if (!res.recorder_error.empty()) std::fprintf(stderr, "run directory: %s\n", res.recorder_error.c_str());
  if (!out_dir.empty() && !quiet && res.recorder_error.empty()) std::printf("\nrun directory: %s\n", out_dir.c_str());
  if (failed) {
    std::fprintf(stderr, "%d of %zu expectations failed\n", failed, res.expectations.size());
    return 1;
  }
  if (!quiet && !res.expectations.empty()) std::printf("all %zu expectations passed\n", res.expectations.size());
  return 0;
}

const CliRegistration kRegistration{"run", "run a scenario headless (metrics, expectations, run directory)", run};

}  // namespace
}  // namespace phui::cli
