#pragma once
// reject_option_values: an option's value that is another option is an error, not a name.
// (a subcommand's CLI::App, its options and subcommands added) => every option that takes a
// value, the subcommands' too, rejects one that starts with "--" (CLI11 names the option).
// Why: CLI11 takes the word after a value option as its value whatever it is, so
// `phui stress --memory-map --quiet` wrote a file named "--quiet" and ran without --quiet.
// A file whose name starts with "--" is still reachable as ./--name; negative numbers
// (one dash) pass.
#include <CLI/CLI.hpp>
#include <string>

namespace phui::cli {

inline void reject_option_values(CLI::App& app) {
  for (CLI::Option* option : app.get_options()) {
    if (option->get_expected_min() < 1 || option->get_type_size_min() < 1) continue;  // a flag
    option->check(CLI::Validator(
        [](std::string& value) -> std::string {
          if (value.rfind("--", 0) != 0) return "";
          return "expected a value, got the option " + value + " (a file whose name starts with -- is ./" +
                 value + ")";
        },
        ""));
  }
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) reject_option_values(*sub);
}

}  // namespace phui::cli
