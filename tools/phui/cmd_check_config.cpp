// phui check-config FILE...: validates config files without running anything.
// (files) => ("ok: FILE" on stdout or the error on stderr, per file; exit 0 if all are valid,
//            1 if any is not, 2 on bad usage)
//
//   phui check-config configs/vehicles/*.json
//   phui check-config --print configs/vehicles/mk-quadro-plus.json   # the resolved full set
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::cli {
namespace {

// What a file is checked against. `check` returns "" when the file is valid (and fills
// `resolved` with the complete configuration it stands for, for --print).
//
// Extension point: scenario files get an entry {"scenario", check_scenario} here once the
// scenario loader exists, and kind_of() below already routes configs/scenarios/ to it.
struct ConfigKind {
  const char* name;
  std::string (*check)(const std::string& path, nlohmann::json& resolved);
};

std::string check_vehicle(const std::string& path, nlohmann::json& resolved) {
  const Result<VehicleParams> r = load_vehicle_params(path);
  if (!r) return r.error();
  resolved = vehicle_params_to_json(r.value());
  return "";
}

constexpr ConfigKind kKinds[] = {
    {"vehicle", check_vehicle},
};

const ConfigKind* find_kind(const std::string& name) {
  for (const ConfigKind& k : kKinds)
    if (name == k.name) return &k;
  return nullptr;
}

// --kind auto: by the folder the file sits in (…/scenarios/x.json is a scenario),
// vehicle otherwise.
std::string kind_of(const std::string& path, const std::string& requested) {
  if (requested != "auto") return requested;
  const std::string folder = std::filesystem::path(path).parent_path().filename().string();
  return folder == "scenarios" ? "scenario" : "vehicle";
}

int run(int argc, char** argv) {
  CLI::App app{"Validate config files: prints \"ok: FILE\" or the error of each file.", "phui check-config"};
  std::vector<std::string> files;
  std::string kind = "auto";
  bool print = false;
  app.add_option("files", files, "config files (JSON)")->required();
  app.add_option("--kind", kind, "what the files are: auto (by folder) or vehicle")
      ->check(CLI::IsMember({"auto", "vehicle", "scenario"}))
      ->capture_default_str();
  app.add_flag("--print", print, "also print the complete configuration each valid file resolves to");
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help is not an error
  }

  int failures = 0;
  for (const std::string& path : files) {
    const std::string k = kind_of(path, kind);
    const ConfigKind* checker = find_kind(k);
    nlohmann::json resolved;
    const std::string error = checker ? checker->check(path, resolved)
                                      : path + ": cannot check " + k + " files yet (no " + k + " loader)";
    if (error.empty()) {
      std::printf("ok: %s\n", path.c_str());
      if (print) std::printf("%s\n", resolved.dump(2).c_str());
    } else {
      std::fprintf(stderr, "%s\n", error.c_str());
      ++failures;
    }
  }
  return failures ? 1 : 0;
}

const CliRegistration kRegistration{"check-config", "validate vehicle config files", run};

}  // namespace
}  // namespace phui::cli
