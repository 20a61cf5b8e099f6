// phui run SCENARIO: runs a scenario headless, prints its metrics and expectations.
// (scenario file, options) => (progress on stderr, summary table + expectation lines on
//   stdout, RUN_DIR with --out; exit 0 all expectations pass, 1 one fails, 2 bad usage or
//   a bad scenario file, with the loader's message)
//
//   phui run configs/scenarios/paper-hil-sec7.json --out runs/hil
//   phui run configs/scenarios/multi-uav.json --seed 7 --realtime
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/scenario.hpp"
#include "engine/scenario_runner.hpp"
#include "tools/phui/cli_command.hpp"

namespace phui::cli {
namespace {

std::string fmt(double x, const char* format = "%.3g") {
  if (std::isnan(x)) return "-";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, format, x);
  return buf;
}

std::string fmt_duration(double s) {
  if (!std::isfinite(s)) return "?";
  char buf[32];
  if (s < 60.0) std::snprintf(buf, sizeof buf, "%.1f s", s);
  else std::snprintf(buf, sizeof buf, "%d min %02d s", static_cast<int>(s / 60.0), static_cast<int>(std::fmod(s, 60.0)));
  return buf;
}

// Progress: one updating line on a terminal, a line every 10 % otherwise.
class Progress {
 public:
  explicit Progress(bool enabled) : enabled_(enabled), tty_(isatty(STDERR_FILENO) == 1) {}

  void update(const RunProgress& p) {
    if (!enabled_) return;
    const double fraction = p.duration_s > 0 ? p.t_s / p.duration_s : 1.0;
    const double rtf = p.wall_s > 0 ? p.t_s / p.wall_s : 0.0;
    const double eta = rtf > 0 ? (p.duration_s - p.t_s) / rtf : NAN;
    char line[160];
    std::snprintf(line, sizeof line, "t = %7.2f / %.2f s (%3.0f %%)  %7.1fx real time  ETA %s", p.t_s, p.duration_s,
                  100.0 * fraction, rtf, fmt_duration(eta).c_str());
    if (tty_) {
      std::fprintf(stderr, "\r%-78s", line);
      if (fraction >= 1.0) std::fputc('\n', stderr);
      std::fflush(stderr);
    } else if (fraction >= next_decile_ - 1e-9) {
      std::fprintf(stderr, "%s\n", line);
      while (next_decile_ <= fraction + 1e-9) next_decile_ += 0.1;
    }
  }

 private:
  bool enabled_;
  bool tty_;
  double next_decile_ = 0.1;
};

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
  bool realtime = false, quiet = false;
  app.add_option("scenario", scenario_path, "scenario file (configs/scenarios/*.json)")->required();
  app.add_option("--out", out_dir, "write the run directory (telemetry CSV, scenario.json, summary.json, events.jsonl)");
  CLI::Option* seed_opt = app.add_option("--seed", seed, "replace the scenario's world seed");
  app.add_flag("--realtime", realtime, "pace the simulation to wall-clock time");
  app.add_flag("--quiet", quiet, "no progress and no table: only failed expectations");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  Result<Scenario> scenario = load_scenario(scenario_path);
  if (!scenario) {
    std::fprintf(stderr, "%s\n", scenario.error().c_str());
    return 2;
  }
  RunOptions options;
  if (*seed_opt) options.seed = seed;
  options.realtime = realtime;
  options.out_dir = out_dir;
  Progress progress(!quiet);
  options.progress = [&](const RunProgress& p) { progress.update(p); };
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
