// libFuzzer target: scenario loading (configs/scenarios/*.json; the server's world.load):
// parse_json_text then scenario_from_json (engine/scenario.hpp), relative vehicle params
// paths resolved from configs/scenarios/ as load_scenario would.
//   (bytes) => (no crash, sanitizer report or leak; the loader's promises hold)
// Promises checked: an error is a clear message (never "internal error"); an accepted
// scenario holds finite numbers only and scenario_from_json(scenario_to_json(s))
// reproduces it (the header's round-trip promise).
// fuzz-seeds: configs/scenarios
#include <cstddef>
#include <cstdint>
#include <string>

#include "engine/scenario.hpp"
#include "tests/fuzz/fuzz_support.hpp"
#include "vehicles/vehicle_params_json.hpp"

using phui::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  static const std::string base_dir = std::string(PHUI_SOURCE_DIR) + "/configs/scenarios";
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto j = phui::parse_json_text(text, "fuzz.json");
  if (!j) {
    phui::fuzz::check_error_message(j.error(), "parse_json_text", text);
    return 0;
  }
  const auto s = phui::scenario_from_json(j.value(), "fuzz.json", base_dir);
  if (!s) {
    phui::fuzz::check_error_message(s.error(), "scenario_from_json", text);
    return 0;
  }
  const nlohmann::json out = phui::scenario_to_json(s.value());
  check(phui::fuzz::all_finite(out), "accepted scenario holds a non-finite number", out.dump());
  const auto again = phui::scenario_from_json(out, "round-trip", base_dir);
  check(again.ok(), "scenario_to_json output is rejected", again.ok() ? "" : again.error());
  const nlohmann::json out2 = phui::scenario_to_json(again.value());
  check(out2 == out, "scenario_to_json -> scenario_from_json does not reproduce the scenario",
        nlohmann::json::diff(out, out2).dump());
  return 0;
}
