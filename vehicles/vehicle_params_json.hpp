#pragma once
// Loading and validating VehicleParams from JSON (configs/vehicles/*.json).
// Every key is optional and defaults to default_vehicle_params(); unknown keys are
// errors (typos must not pass silently). Errors name the source, the key path and
// what was expected: "configs/vehicles/x.json: ring.sensors[3].normal: expected 3 numbers".
#include <string>

#include <nlohmann/json.hpp>

#include "vehicles/result.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui {

// Reads and validates a vehicle config file.
Result<VehicleParams> load_vehicle_params(const std::string& path);

// Validates a parsed JSON object on top of `base` (`source` names it in errors).
// Used for files, for scenario overrides and for the server's set_params.
Result<VehicleParams> vehicle_params_from_json(const nlohmann::json& j, const std::string& source,
                                               const VehicleParams& base = default_vehicle_params());

// The full parameter set as JSON (same schema the loader accepts).
nlohmann::json vehicle_params_to_json(const VehicleParams& p);

// Range/consistency checks of a complete parameter set ("" when valid).
std::string validate_vehicle_params(const VehicleParams& p);

}  // namespace phui
