#pragma once
// Scenario: a headless experiment — the world, its vehicles (params file + overrides,
// pose, trajectory, sensors, disturbances, HIL button presses), scripted avatars, how
// long to run, how often to record, and `expect`: the metric thresholds that make it a
// regression test. Loaded from configs/scenarios/*.json; the schema (every key, unit,
// default) is documented in docs/scenarios.md.
// (JSON file) => (Scenario | "<file>: <key.path>: <expected ...>, got <x>")
//
// Errors read like the vehicle config loader's (vehicles/vehicle_params_json.hpp), e.g.
//   "configs/scenarios/x.json: avatars[1].script[3].sensor: expected an integer in 1..8, got 9"
// Unknown keys are errors. A vehicle's `stack` and `plant` overrides are vehicle configs
// themselves and report their inner key path after the scenario's:
//   "configs/scenarios/x.json: vehicles[0].stack.admittance.sigma_Npm: expected >= 0, got -1"
// None of these functions throws.
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/expectation.hpp"
#include "engine/metrics.hpp"
#include "engine/world_def.hpp"
#include "vehicles/result.hpp"

namespace phui {

// Buttons forced active in a time window, as in the paper's hardware-in-the-loop runs (§7):
// the forces were virtual, the buttons were pressed on the real ring. The stack sees the
// forced readings; the true ring forces are untouched.
struct HilButtonWindow {
  double from_s = 0.0;  // forced on [from_s, to_s)
  double to_s = 0.0;
  uint32_t mask = 0;    // bit i: sensor i + 1
  uint8_t level = 1;    // level reported by a ForceSensor (push buttons: active)
};

struct ScenarioVehicle {
  VehicleDef def;                          // name, nominal/plant params, pose, trajectory,
                                           // sensors, plant options, disturbances
  std::vector<HilButtonWindow> hil_buttons;
  std::string params_file;                 // the vehicle config it was built on ("" inline)
};

// One scripted avatar action; the target vehicle is named (resolved to an id at run time).
struct ScriptedAction {
  AvatarAction action;
  std::string vehicle;  // "" when the action has no target (retreat, release, push_point)
};

struct ScenarioAvatar {
  AvatarDef def;
  std::vector<ScriptedAction> script;  // in time order
};

struct Scenario {
  std::string name;          // the file's stem unless given
  std::string description;
  std::string source;        // where it was loaded from (messages, scenario.json)
  WorldDef world;
  double duration_s = 10.0;
  double telemetry_rate_Hz = 100.0;  // CSV rows per second (metrics use every control tick)
  MetricsParams metrics;
  std::vector<ScenarioVehicle> vehicles;
  std::vector<ScenarioAvatar> avatars;
  std::vector<Expectation> expect;

  const ScenarioVehicle* find_vehicle(const std::string& name) const;
};

// Reads, parses and validates a scenario file. Relative vehicle `params` paths are
// looked up next to the file, then in every folder above it (so "configs/vehicles/x.json"
// works from configs/scenarios/), then in the working directory.
Result<Scenario> load_scenario(const std::string& path);

// The same for a parsed document. `source` names it in errors; `base_dir` is where
// relative params paths start ("" = the working directory only).
Result<Scenario> scenario_from_json(const nlohmann::json& j, const std::string& source,
                                    const std::string& base_dir = "");

// The resolved scenario: every key written out, vehicle params inline (no file
// references), so that scenario_from_json(scenario_to_json(s)) reproduces s exactly.
nlohmann::json scenario_to_json(const Scenario& s);

}  // namespace phui
