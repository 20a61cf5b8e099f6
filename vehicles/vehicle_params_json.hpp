#pragma once
// Loading and validating VehicleParams from JSON (configs/vehicles/*.json).
// Every key is optional and defaults to default_vehicle_params(); unknown keys are
// errors (typos must not pass silently). Errors name the source, the key path and
// what was expected: "configs/vehicles/x.json: ring.sensors[3].normal_B: expected 3 numbers".
// The schema (every key, unit, default and range) is documented in docs/vehicle-params.md.
//
// None of these functions throws: failures come back as Result errors / strings.
#include <string>

#include <nlohmann/json.hpp>

#include "vehicles/result.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// Reads and validates a vehicle config file.
Result<VehicleParams> load_vehicle_params(const std::string& path);

// Validates a parsed JSON object on top of `base` (`source` names it in errors).
// Used for files, for scenario overrides and for the server's set_params.
// Rotors are re-derived with rotor_layout(layout, arm_length_m); sensor normals are
// normalised (a zero normal is an error). The result passes validate_vehicle_params().
Result<VehicleParams> vehicle_params_from_json(const nlohmann::json& j, const std::string& source,
                                               const VehicleParams& base = default_vehicle_params());

// The full parameter set as JSON (same schema the loader accepts; sensors written
// explicitly). vehicle_params_from_json(vehicle_params_to_json(p), ...) gives p back
// exactly, for every valid p.
nlohmann::json vehicle_params_to_json(const VehicleParams& p);

// Range/consistency checks of a complete parameter set ("" when valid), e.g.
// "rotors.omega_max_radps: expected > omega_min_radps (100.0), got 50.0". Key paths are those
// of the JSON schema, so the caller only prefixes its source.
std::string validate_vehicle_params(const VehicleParams& p);

// Reads a JSON document with the loader's error reporting (shared with other config
// loaders, e.g. scenarios): "<path>: cannot open: ...", "<path>:<line>:<column>: invalid
// JSON: ...", "<path>: <key.path>: duplicate key". Comments are not allowed (strict JSON).
Result<nlohmann::json> read_json_file(const std::string& path);

// The same for text in memory; `source` names it in errors.
Result<nlohmann::json> parse_json_text(const std::string& text, const std::string& source);

}  // namespace phui
