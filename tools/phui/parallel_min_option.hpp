#pragma once
// --parallel-min N, shared by `phui run`, `serve` and `stress`: passes over fewer vehicles
// or bodies than N run on the calling thread (WorldDef::parallel_min_items).
#include <CLI/CLI.hpp>

namespace phui::cli {

inline CLI::Option* add_parallel_min_option(CLI::App& app, int& parallel_min) {
  return app
      .add_option("--parallel-min", parallel_min,
                  "passes over fewer vehicles or bodies run on one thread (0: every pass on --threads)")
      ->capture_default_str()
      ->check(CLI::Range(0, 1 << 30));
}

}  // namespace phui::cli
