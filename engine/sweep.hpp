#pragma once
// Sweep: many independent runs of one scenario (seeds × parameter values), each in its own
// process, and one table of their results. Spec format and cluster use: docs/sweeps.md.
//   load_sweep_spec:  (spec JSON file) => SweepSpec | "<file>: <key>: <what is wrong>"
//   prepare_sweep:    (spec) => runs (cartesian product), each run's directory with its
//                     input.json (the scenario with the run's values, fully resolved: vehicle
//                     params inline, so it runs anywhere) — every run is validated before
//                     anything is started; errors name the run and the key
//   execute_sweep:    (runs, phui binary, jobs) => `phui run` per run as a child process
//                     (posix_spawn; at most `jobs` at a time), its output in the run's log.txt
//   aggregate_sweep:  (runs, outcomes) => one row per run: index, seed, the parameter values,
//                     status (pass / fail / error / missing), failed expectations, summary
//                     metrics (<vehicle>.<metric>) read from each run's summary.json →
//                     OUT/aggregate.csv and OUT/aggregate.json
// Expansion order: the parameters in the order the spec lists them, the first varying
// slowest, seeds fastest; run i lives in OUT/run-<i> (zero-padded).
// Not thread-safe. I/O and process errors are returned, never thrown.
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vehicles/result.hpp"

namespace phui {

struct SweepParam {
  std::string key;                       // scenario key path: "vehicles[0].stack.admittance.sigma_Npm"
  std::vector<nlohmann::json> values;    // at least one
};

struct SweepSpec {
  std::string source;                    // the spec file ("" inline)
  std::string scenario;                  // scenario path, as resolved (relative to the spec's
                                         // folder, else the working directory)
  std::vector<uint64_t> seeds;           // empty: the scenario's own seed, one run per combination
  std::vector<SweepParam> params;        // empty: seeds only
  int jobs = 1;                          // processes at a time
  std::string out = "runs/sweep";        // output folder (relative to the working directory)
  std::vector<std::string> metrics;      // summary metric columns ("rmse.F_int_H.x"); empty: all
};

Result<SweepSpec> load_sweep_spec(const std::string& path);
// `base_dir`: where a relative scenario path starts ("" = the working directory).
Result<SweepSpec> sweep_spec_from_json(const nlohmann::ordered_json& j, const std::string& source,
                                       const std::string& base_dir = "");

struct SweepRun {
  int index = 0;
  std::optional<uint64_t> seed;          // nullopt: the scenario's
  std::vector<nlohmann::json> values;    // one per SweepSpec::params, in order
  std::string dir;                       // OUT/run-<index>
  std::string input;                     // dir/input.json
};

// "seed=3 vehicles[0].stack.admittance.sigma_Npm=0.1"
std::string sweep_run_label(const SweepSpec& spec, const SweepRun& run);

// The runs of a spec, without touching the disk.
std::vector<SweepRun> expand_sweep(const SweepSpec& spec);

// Sets `value` at `key_path` in a JSON document ("a.b[2].c"): missing object members are
// created, array indices must exist. Returns "" or what is wrong.
std::string set_json_path(nlohmann::json& doc, const std::string& key_path, const nlohmann::json& value);

// Expands, validates every run (the scenario loader's own checks) and writes OUT/plan.json
// and every run's input.json. Errors: "<spec>: run 3 (sigma=-1): <loader message>".
Result<std::vector<SweepRun>> prepare_sweep(const SweepSpec& spec);

// The command line of one run: phui run <input> --out <dir> --quiet [--seed S].
std::vector<std::string> run_argv(const SweepRun& run, const std::string& phui_binary);
// The same, quoted for a POSIX shell (one line of `phui sweep --list`).
std::string run_shell_command(const SweepRun& run, const std::string& phui_binary);

struct SweepOutcome {
  bool started = false;
  int exit_code = -1;                    // the process's exit status (-1: not exited)
  int signal = 0;                        // the signal that ended it (0: none)
  double wall_s = 0.0;
  std::string error;                     // could not start it
};

// Runs `runs` with at most `jobs` child processes at a time; `on_done(run, outcome, done,
// total)` after each (may be empty). Outcomes in run order.
std::vector<SweepOutcome> execute_sweep(
    const std::vector<SweepRun>& runs, const std::string& phui_binary, int jobs,
    const std::function<void(const SweepRun&, const SweepOutcome&, int, int)>& on_done = {});

struct SweepTotals {
  int runs = 0, passed = 0, failed = 0, errors = 0, missing = 0;
};

// Reads every run's summary.json and writes OUT/aggregate.csv and OUT/aggregate.json.
// `outcomes` may be empty (runs executed elsewhere, e.g. on a cluster): the status then
// comes from summary.json alone. Returns the totals, or an I/O error.
Result<SweepTotals> aggregate_sweep(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                    const std::vector<SweepOutcome>& outcomes);

// The path of the running executable (/proc/self/exe), "" if unknown.
std::string self_executable();

}  // namespace phui
