#pragma once
// The world `phui serve` runs when no --scenario is given: two vehicles hovering 2 m
// apart at 1 m and one avatar standing by, realistic sensors (noise on), no script.
// Replaceable by any scenario file (configs/scenarios/*.json, docs/scenarios.md).
#include "engine/scenario.hpp"

namespace phui::server {

Scenario default_serve_scenario();

}  // namespace phui::server
