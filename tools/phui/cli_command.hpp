#pragma once
// A `phui` subcommand: each lives in its own cmd_<name>.cpp and registers itself with
// a static CliRegistration. main() dispatches on argv[1].
#include <string>
#include <vector>

namespace phui::cli {

// Runs the subcommand; argv[0] is the subcommand name. Returns the process exit status.
using CliMain = int (*)(int argc, char** argv);

struct CliCommand {
  std::string name;
  std::string summary;
  CliMain run;
};

std::vector<CliCommand>& registry();

struct CliRegistration {
  CliRegistration(std::string name, std::string summary, CliMain run) {
    registry().push_back({std::move(name), std::move(summary), run});
  }
};

}  // namespace phui::cli
