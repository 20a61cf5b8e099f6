#pragma once
// Populating a World from a Scenario: what ScenarioRunner, the stress runner and the
// server's WorldRunner all do with a loaded scenario's vehicles and avatars.
//   add_scenario_vehicle: (world, vehicles[i]) => the vehicle and its HIL button windows
//   add_scenario_avatars: (world, avatars) => every avatar with its script queued
// Errors name the scenario part: "vehicles[2].hil_buttons: ...", "avatars[0].script[1]: ...".
#include <cstddef>
#include <string>
#include <vector>

#include "engine/scenario.hpp"
#include "engine/world.hpp"
#include "vehicles/result.hpp"

namespace phui {

Result<VehicleId> add_scenario_vehicle(World& world, const ScenarioVehicle& vehicle, std::size_t index);

// Script actions naming a vehicle are resolved against the vehicles already in `world`.
std::string add_scenario_avatars(World& world, const std::vector<ScenarioAvatar>& avatars);

}  // namespace phui
