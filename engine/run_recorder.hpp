#pragma once
// RunRecorder: writes a run directory while a World steps.
// (World after each step, its events) => RUN_DIR/
//   telemetry_<vehicle>.csv   one row per telemetry tick (telemetry_signals.hpp columns,
//                             header first; the last column is wall-clock solve time)
//   avatars.csv               one row per avatar per telemetry tick (hand, phase, contact)
//   events.jsonl              one JSON object per World event (buttons, contacts, actions)
//   scenario.json             what was run (the resolved scenario, or any description)
//   summary.json              metrics and expectations (write_json("summary.json", ...))
//
// Rows are taken at the first control tick of a vehicle at or after each telemetry instant
// (k / telemetry_rate_Hz), so every row carries fresh stack telemetry. Vehicles added
// after open() get their CSV when first seen (the server spawns vehicles live).
// Numbers are written with 7 significant digits (std::to_chars: locale-independent).
// Not thread-safe: call from the thread that steps the World. I/O errors are reported by
// ok()/error() and stop the recording, never the simulation.
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "engine/world.hpp"

namespace phui {

class RunRecorder {
 public:
  RunRecorder();
  ~RunRecorder();  // closes
  RunRecorder(const RunRecorder&) = delete;
  RunRecorder& operator=(const RunRecorder&) = delete;

  // Creates `dir` (and its parents), writes scenario.json from `description` (skipped when
  // null) and opens the files. Returns "" or the error.
  std::string open(const std::string& dir, const World& world, const nlohmann::json& description,
                   double telemetry_rate_Hz);

  // After each World::step(): telemetry rows that are due.
  void on_tick(const World& world);

  // Events of the step (the caller drains the World; events are its to keep).
  void on_events(const World& world, const std::vector<WorldEvent>& events);

  // Writes RUN_DIR/<name> (pretty JSON). Returns "" or the error.
  std::string write_json(const std::string& name, const nlohmann::json& j);

  // Flushes and closes every file (idempotent).
  void close();

  bool is_open() const { return open_; }
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  const std::string& dir() const { return dir_; }
  int64_t rows_written() const { return rows_; }

  // File name of a vehicle's CSV ("telemetry_<name>.csv", unsafe characters replaced).
  static std::string telemetry_file_name(const std::string& vehicle);

 private:
  struct VehicleFile;
  VehicleFile* file_for(const World& world, const VehicleSnapshot& s);
  void set_error(const std::string& e);

  bool open_ = false;
  std::string dir_;
  std::string error_;
  double period_s_ = 0.01;
  std::vector<std::unique_ptr<VehicleFile>> vehicles_;
  std::FILE* avatars_ = nullptr;
  double avatars_next_s_ = 0.0;
  int64_t avatars_k_ = 0;
  std::FILE* events_ = nullptr;
  int64_t rows_ = 0;
  std::string line_;  // row buffer (reused)
};

}  // namespace phui
