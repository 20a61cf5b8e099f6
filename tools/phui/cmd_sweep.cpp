// phui sweep SPEC: seeds × parameter values of one scenario, one `phui run` process each.
// (spec file, options) => (run directories OUT/run-*/ with input.json, log.txt and the
//   run's files; OUT/plan.json; OUT/aggregate.csv + aggregate.json; a line per finished
//   run on stderr; exit 0 every run passed its expectations, 1 some failed or errored,
//   2 bad usage or a bad spec/scenario, with the loader's message)
//
//   phui sweep configs/sweeps/sigma.json --jobs 2
//   phui sweep spec.json --list > commands.txt     # prepare, print one command per run
//   phui sweep spec.json --run-index 3              # run one of them (cluster array task;
//                                                   #   needs the directories --list prepared)
//   phui sweep spec.json --aggregate                # collect the table afterwards
// Spec format and cluster recipes (SLURM array, Kubernetes indexed Job): docs/sweeps.md.
#include <cstdio>
#include <string>

#include <CLI/CLI.hpp>

#include "engine/sweep.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"

namespace phui::cli {
namespace {

int run(int argc, char** argv) {
  CLI::App app{"Run a scenario over seeds x parameter values (one `phui run` process per run, a local pool of "
               "--jobs processes) and write an aggregate table.",
               "phui sweep"};
  std::string spec_path, out, phui_bin;
  int jobs = 0, run_index = -1;
  bool list = false, aggregate_only = false, quiet = false;
  app.add_option("spec", spec_path, "sweep spec (JSON: scenario, seeds, params, jobs, out; docs/sweeps.md)")->required();
  app.add_option("--jobs,-j", jobs, "processes at a time (default: the spec's, else 1)");
  app.add_option("--out", out, "output folder (default: the spec's, else runs/sweep)");
  app.add_flag("--list", list, "prepare the run directories and print one command per run (for a scheduler)");
  app.add_option("--run-index", run_index, "run only run I of the plan (e.g. $SLURM_ARRAY_TASK_ID)");
  app.add_flag("--aggregate", aggregate_only, "only collect OUT/run-*/summary.json into the aggregate table");
  app.add_option("--phui", phui_bin, "phui binary the runs use (default: this one)");
  app.add_flag("--quiet", quiet, "no per-run lines");
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if ((list ? 1 : 0) + (aggregate_only ? 1 : 0) + (run_index >= 0 ? 1 : 0) > 1) {
    std::fprintf(stderr, "phui sweep: --list, --run-index and --aggregate exclude each other\n");
    return 2;
  }
  Result<SweepSpec> loaded = load_sweep_spec(spec_path);
  if (!loaded) {
    std::fprintf(stderr, "%s\n", loaded.error().c_str());
    return 2;
  }
  SweepSpec spec = loaded.value();
  if (jobs > 0) spec.jobs = jobs;
  if (!out.empty()) spec.out = out;
  if (phui_bin.empty()) phui_bin = self_executable();
  if (phui_bin.empty()) {
    std::fprintf(stderr, "phui sweep: cannot find the phui binary (/proc/self/exe); pass --phui PATH\n");
    return 2;
  }

  std::vector<SweepRun> runs;
  if (aggregate_only || run_index >= 0) {
    // the same plan, nothing written: array tasks run concurrently and must neither rewrite
    // the inputs nor clear the results of runs that have already finished
    runs = expand_sweep(spec);
  } else {
    Result<std::vector<SweepRun>> prepared = prepare_sweep(spec);
    if (!prepared) {
      std::fprintf(stderr, "%s\n", prepared.error().c_str());
      return 2;
    }
    runs = std::move(prepared.value());
  }
  if (list) {
    for (const SweepRun& r : runs) std::printf("%s\n", run_shell_command(r, phui_bin).c_str());
    return 0;
  }
  if (run_index >= 0) {
    if (run_index >= static_cast<int>(runs.size())) {
      std::fprintf(stderr, "phui sweep: --run-index %d: the plan has %zu runs (0..%zu)\n", run_index, runs.size(),
                   runs.size() - 1);
      return 2;
    }
    const std::vector<SweepRun> one = {runs[static_cast<size_t>(run_index)]};
    if (std::FILE* in = std::fopen(one[0].input.c_str(), "r")) {
      std::fclose(in);
    } else {
      std::fprintf(stderr, "phui sweep: --run-index %d: %s is missing; prepare the run directories first with "
                   "`phui sweep %s --list` (with the same --out)\n", run_index, one[0].input.c_str(), spec_path.c_str());
      return 2;
    }
    const std::vector<SweepOutcome> o = execute_sweep(one, phui_bin, 1);
    if (!o[0].error.empty()) std::fprintf(stderr, "%s\n", o[0].error.c_str());
    return o[0].exit_code == 0 ? 0 : 1;
  }

  std::vector<SweepOutcome> outcomes;
  if (!aggregate_only) {
    if (!quiet)
      std::fprintf(stderr, "sweep: %zu runs of %s, %d at a time, into %s\n", runs.size(), spec.scenario.c_str(),
                   spec.jobs, spec.out.c_str());
    outcomes = execute_sweep(runs, phui_bin, spec.jobs, [&](const SweepRun& r, const SweepOutcome& o, int done, int total) {
      if (quiet) return;
      const char* verdict = !o.error.empty() ? "error"
                            : o.signal       ? "killed"
                            : o.exit_code == 0 ? "pass"
                            : o.exit_code == 1 ? "FAIL"
                                               : "error";
      std::fprintf(stderr, "[%d/%d] %s %s: %s (%.1f s)%s%s\n", done, total, r.dir.c_str(),
                   sweep_run_label(spec, r).c_str(), verdict, o.wall_s, o.error.empty() ? "" : " ", o.error.c_str());
    });
  }
  Result<SweepTotals> totals = aggregate_sweep(spec, runs, outcomes);
  if (!totals) {
    std::fprintf(stderr, "phui sweep: %s\n", totals.error().c_str());
    return 2;
  }
  const SweepTotals& t = totals.value();
  std::printf("sweep: %d runs: %d passed, %d failed, %d errors, %d missing\n", t.runs, t.passed, t.failed, t.errors,
              t.missing);
  std::printf("aggregate: %s/aggregate.csv, %s/aggregate.json\n", spec.out.c_str(), spec.out.c_str());
  return t.passed == t.runs ? 0 : 1;
}

const CliRegistration kRegistration{"sweep", "seeds x parameters of a scenario as separate processes, aggregate table",
                                    run};

}  // namespace
}  // namespace phui::cli
