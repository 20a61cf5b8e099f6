// phui: physical human-UAV interaction sandbox and teleoperation server.
// Usage: phui <command> [options]; `phui <command> --help` for each command.
#include <algorithm>
#include <cstdio>
#include <cstring>
#include <exception>

#include "tools/phui/cli_command.hpp"

namespace phui::cli {
std::vector<CliCommand>& registry() {
  static std::vector<CliCommand> commands;
  return commands;
}
}  // namespace phui::cli

namespace {
void print_usage() {
  auto cmds = phui::cli::registry();
  std::sort(cmds.begin(), cmds.end(), [](const auto& a, const auto& b) { return a.name < b.name; });
  std::printf("phui — physical human-UAV interaction sandbox (built for %s)\n\nusage: phui <command> [options]\n\ncommands:\n",
              PHUI_BUILD_ARCH);
  for (const auto& c : cmds) std::printf("  %-18s %s\n", c.name.c_str(), c.summary.c_str());
  std::printf("\n`phui <command> --help` shows the options of a command.\n");
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") ||
      !std::strcmp(argv[1], "help")) {
    print_usage();
    return argc < 2 ? 2 : 0;
  }
  for (const auto& c : phui::cli::registry()) {
    if (c.name == argv[1]) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "phui %s: error: %s\n", argv[1], e.what());
        return 1;
      }
    }
  }
  std::fprintf(stderr, "phui: unknown command '%s'\n\n", argv[1]);
  print_usage();
  return 2;
}
