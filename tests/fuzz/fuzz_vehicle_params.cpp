// libFuzzer target: vehicle config loading (configs/vehicles/*.json and the params objects
// of scenarios / set_params): parse_json_text (strict JSON, line:column errors, duplicate
// keys) then vehicle_params_from_json (vehicles/vehicle_params_json.hpp).
//   (bytes) => (no crash, sanitizer report or leak; the loader's promises hold)
// Promises checked: an error is a clear message (never "internal error"); an accepted
// config passes validate_vehicle_params, holds finite numbers only, and survives
// to_json -> from_json unchanged (the header's round-trip promise).
// fuzz-seeds: configs/vehicles
#include <cstddef>
#include <cstdint>
#include <string>

#include "tests/fuzz/fuzz_support.hpp"
#include "vehicles/vehicle_params_json.hpp"

using phui::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const auto j = phui::parse_json_text(text, "fuzz.json");
  if (!j) {
    phui::fuzz::check_error_message(j.error(), "parse_json_text", text);
    return 0;
  }
  const auto p = phui::vehicle_params_from_json(j.value(), "fuzz.json");
  if (!p) {
    phui::fuzz::check_error_message(p.error(), "vehicle_params_from_json", text);
    return 0;
  }
  const std::string why = phui::validate_vehicle_params(p.value());
  check(why.empty(), "accepted params fail validate_vehicle_params", why);
  const nlohmann::json out = phui::vehicle_params_to_json(p.value());
  check(phui::fuzz::all_finite(out), "accepted params hold a non-finite number", out.dump());
  const auto again = phui::vehicle_params_from_json(out, "round-trip");
  check(again.ok(), "vehicle_params_to_json output is rejected", again.ok() ? "" : again.error());
  const nlohmann::json out2 = phui::vehicle_params_to_json(again.value());
  check(out2 == out, "to_json -> from_json does not give the params back",
        nlohmann::json::diff(out, out2).dump());
  return 0;
}
