#pragma once
// ScenarioRunner: runs a Scenario headless.
// (Scenario, options) => World stepped to duration_s → RunMetrics, expectation verdicts,
//   a telemetry hash, and (with out_dir) a run directory written by RunRecorder
//
// Setup: a World from scenario.world (seed overridable), every vehicle added in file
// order (HIL button windows installed as World button overrides), every avatar added and
// its whole script queued with World::act (the World starts each action at its time).
// Loop, per physics step: World::step → RunMetrics::on_step → RunRecorder::on_tick and
// on_events (the runner drains the World's events) → telemetry hash at telemetry ticks.
// The telemetry hash is FNV-1a over the bits of every deterministic telemetry signal
// (telemetry_signals.hpp, wall-clock columns excluded) of every vehicle at every telemetry
// tick — the rows the CSV would hold — so equal hashes mean identical telemetry.
// Paced mode (realtime) sleeps so that sim time follows wall time; results are the same.
// Not thread-safe; one runner per thread.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/expectation.hpp"
#include "engine/metrics.hpp"
#include "engine/run_recorder.hpp"
#include "engine/scenario.hpp"
#include "engine/telemetry_signals.hpp"
#include "engine/world.hpp"

namespace phui {

struct RunProgress {
  double t_s = 0.0;          // sim time reached
  double duration_s = 0.0;
  double wall_s = 0.0;       // wall clock since the start (informative only)
};

struct RunOptions {
  std::optional<uint64_t> seed;  // replaces scenario.world.seed
  bool realtime = false;         // pace sim time to wall time
  std::string out_dir;           // "" = no run directory
  // called every progress_interval_s of sim time and at the end (may be empty)
  std::function<void(const RunProgress&)> progress;
  double progress_interval_s = 0.5;
};

struct RunResult {
  std::string scenario;
  uint64_t seed = 0;
  double sim_s = 0.0;
  int64_t steps = 0;
  double wall_s = 0.0;                        // wall clock (not deterministic)
  bool passed = true;                         // every expectation passed
  std::vector<ExpectationResult> expectations;
  uint64_t telemetry_hash = 0;
  uint64_t world_hash = 0;                    // World::state_hash() at the end
  nlohmann::json summary;                     // what summary.json holds
  std::string recorder_error;                 // "" unless writing the run directory failed
};

class ScenarioRunner {
 public:
  // Builds the world. Errors name the scenario part the World rejected.
  static Result<std::unique_ptr<ScenarioRunner>> create(const Scenario& scenario, const RunOptions& options = {});
  ~ScenarioRunner();

  // Steps up to min(until_s, duration_s). Returns false once the duration is reached.
  bool advance(double until_s);

  // Finishes the metrics, evaluates the expectations, writes summary.json (once).
  const RunResult& finish();

  // advance() to the end (with progress and pacing), then finish().
  const RunResult& run();

  const World& world() const { return *world_; }
  const Scenario& scenario() const { return scenario_; }
  const RunMetrics& metrics() const { return metrics_; }

 private:
  ScenarioRunner(const Scenario& scenario, const RunOptions& options);
  std::string setup();
  void after_step();

  Scenario scenario_;
  RunOptions options_;
  std::unique_ptr<World> world_;
  RunMetrics metrics_;
  RunRecorder recorder_;
  std::vector<VehicleId> vehicle_ids_;
  // windows registered for windowed expectations: (expectation index, vehicle, window)
  struct ExpectWindow {
    size_t expectation;
    std::string vehicle;
    WindowId window;
  };
  std::vector<ExpectWindow> windows_;
  // telemetry hash: per vehicle its signals and next tick
  struct HashTrack {
    VehicleId id;
    std::vector<TelemetrySignal> signals;  // the deterministic ones
    int64_t k = 0;
    double next_s = 0.0;
  };
  std::vector<HashTrack> hash_tracks_;
  std::vector<WorldEvent> events_;
  uint64_t hash_ = 0xCBF29CE484222325ull;
  double wall_start_s_ = 0.0;
  double next_progress_s_ = 0.0;
  bool finished_ = false;
  RunResult result_;
};

}  // namespace phui
