#include "engine/scenario_runner.hpp"

#include "engine/scenario_world.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <thread>

namespace phui {
namespace {

double wall_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string hex64(uint64_t x) {
  char buf[24];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(x));
  return buf;
}

nlohmann::json number(double x) {
  if (std::isnan(x)) return nullptr;
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  return x;
}

}  // namespace

ScenarioRunner::ScenarioRunner(const Scenario& scenario, const RunOptions& options)
    : scenario_(scenario), options_(options), metrics_(scenario.metrics) {}

ScenarioRunner::~ScenarioRunner() = default;

Result<std::unique_ptr<ScenarioRunner>> ScenarioRunner::create(const Scenario& scenario, const RunOptions& options) {
  using R = Result<std::unique_ptr<ScenarioRunner>>;
  std::unique_ptr<ScenarioRunner> r(new ScenarioRunner(scenario, options));
  try {
    if (std::string e = r->setup(); !e.empty()) return R::failure(scenario.source + ": " + e);
  } catch (const std::exception& e) {
    return R::failure(scenario.source + ": " + e.what());
  }
  return R(std::move(r));
}

std::string ScenarioRunner::setup() {
  WorldDef wd = scenario_.world;
  if (options_.seed) wd.seed = *options_.seed;
  wd.reserve_vehicles = std::max<int>(wd.reserve_vehicles, static_cast<int>(scenario_.vehicles.size()));
  wd.reserve_avatars = std::max<int>(wd.reserve_avatars, static_cast<int>(scenario_.avatars.size()));
  if (std::string e = validate_world_def(wd); !e.empty()) return e;
  world_ = std::make_unique<World>(wd);
  result_.scenario = scenario_.name;
  result_.seed = wd.seed;

  for (size_t i = 0; i < scenario_.vehicles.size(); ++i) {
    const ScenarioVehicle& v = scenario_.vehicles[i];
    Result<VehicleId> id = add_scenario_vehicle(*world_, v, i);
    if (!id) return id.error();
    vehicle_ids_.push_back(id.value());
    metrics_.add_vehicle(*world_, id.value());
    HashTrack h;
    h.id = id.value();
    for (TelemetrySignal& s : telemetry_signals(world_->vehicle(id.value()).n_sensors))
      if (!s.wall_clock) h.signals.push_back(std::move(s));
    hash_tracks_.push_back(std::move(h));
  }
  if (std::string e = add_scenario_avatars(*world_, scenario_.avatars); !e.empty()) return e;
  for (size_t i = 0; i < scenario_.expect.size(); ++i) {
    const Expectation& e = scenario_.expect[i];
    if (!e.windowed) continue;
    for (const ScenarioVehicle& v : scenario_.vehicles) {
      if (!e.vehicle.empty() && e.vehicle != v.def.name) continue;
      Result<WindowId> w = metrics_.add_window(v.def.name, e.signal, e.stat, e.from_s, e.to_s);
      if (!w) return e.key_path + ": " + w.error();
      windows_.push_back({i, v.def.name, w.value()});
    }
  }
  if (!options_.out_dir.empty()) {
    nlohmann::json resolved = scenario_to_json(scenario_);
    resolved["world"]["seed"] = wd.seed;
    if (std::string e = recorder_.open(options_.out_dir, *world_, resolved, scenario_.telemetry_rate_Hz); !e.empty())
      return e;
  }
  events_.reserve(1024);
  wall_start_s_ = wall_now_s();
  next_progress_s_ = options_.progress_interval_s;
  return "";
}

void ScenarioRunner::after_step() {
  const World& w = *world_;
  metrics_.on_step(w);
  if (recorder_.is_open()) {
    recorder_.on_tick(w);
    events_.clear();
    world_->drain_events(events_);
    if (!events_.empty()) recorder_.on_events(w, events_);
  } else {
    world_->clear_events();
  }
  // telemetry hash: the rows a recorder at telemetry_rate_Hz would write
  const double t = w.time_s();
  const double period = 1.0 / scenario_.telemetry_rate_Hz;
  for (HashTrack& h : hash_tracks_) {
    const VehicleSnapshot* s = w.find_vehicle(h.id);
    if (!s || !s->control_tick || t < h.next_s - 1e-9) continue;
    for_each_telemetry_value(h.signals, *s, [this](double x) {
      unsigned char bytes[sizeof(double)];
      std::memcpy(bytes, &x, sizeof x);
      for (const unsigned char b : bytes) {
        hash_ ^= b;
        hash_ *= 0x100000001B3ull;
      }
    });
    while (h.next_s <= t + 1e-9) h.next_s = static_cast<double>(++h.k) * period;
  }
}

bool ScenarioRunner::advance(double until_s) {
  const double end_s = std::min(until_s, scenario_.duration_s);
  // steps are counted, not accumulated: the run ends at round(duration / dt) steps
  const int64_t end_step = static_cast<int64_t>(std::llround(end_s / world_->dt_s()));
  while (world_->step_count() < end_step) {
    world_->step();
    after_step();
  }
  return world_->step_count() < static_cast<int64_t>(std::llround(scenario_.duration_s / world_->dt_s()));
}

const RunResult& ScenarioRunner::run() {
  const double chunk_s = 0.05;  // pacing and progress granularity (sim time)
  for (double t = chunk_s; ; t += chunk_s) {
    const bool more = advance(t);
    const double sim = world_->time_s();
    const double wall = wall_now_s() - wall_start_s_;
    if (options_.realtime && sim > wall)
      std::this_thread::sleep_for(std::chrono::duration<double>(sim - wall));
    if (options_.progress && (sim >= next_progress_s_ - 1e-9 || !more)) {
      options_.progress(RunProgress{sim, scenario_.duration_s, wall_now_s() - wall_start_s_});
      while (next_progress_s_ <= sim + 1e-9) next_progress_s_ += options_.progress_interval_s;
    }
    if (!more) break;
  }
  return finish();
}

const RunResult& ScenarioRunner::finish() {
  if (finished_) return result_;
  finished_ = true;
  const World& w = *world_;
  metrics_.finish(w.time_s());
  result_.sim_s = w.time_s();
  result_.steps = w.step_count();
  result_.wall_s = wall_now_s() - wall_start_s_;
  result_.telemetry_hash = hash_;
  result_.world_hash = w.state_hash();

  // expectations, in file order; per vehicle when one applies to all
  nlohmann::json expectations = nlohmann::json::array();
  for (size_t i = 0; i < scenario_.expect.size(); ++i) {
    const Expectation& e = scenario_.expect[i];
    for (const ScenarioVehicle& v : scenario_.vehicles) {
      const std::string& name = v.def.name;
      if (!e.vehicle.empty() && e.vehicle != name) continue;
      ExpectationResult r;
      if (e.windowed) {
        WindowId id;
        for (const ExpectWindow& x : windows_)
          if (x.expectation == i && x.vehicle == name) id = x.window;
        const int n = metrics_.window_samples(id);
        r = judge(e, name, metrics_.window_value(id), n == 0 ? "no tick in the window" : "");
      } else {
        const std::optional<double> value = metrics_.value(name, e.metric);
        r = judge(e, name, value ? *value : std::numeric_limits<double>::quiet_NaN(),
                  value ? (std::isnan(*value) ? "no samples (e.g. no contact)" : "") : "unknown metric");
      }
      result_.passed = result_.passed && r.pass;
      nlohmann::json j = {{"vehicle", name},
                          {"metric", e.describe_metric()},
                          {"expected", e.describe_bound()},
                          {"min", number(e.min)},
                          {"max", number(e.max)},
                          {"value", number(r.value)},
                          {"pass", r.pass},
                          {"margin", number(r.margin)},
                          {"line", r.line()}};
      if (!e.note.empty()) j["note"] = e.note;
      expectations.push_back(std::move(j));
      result_.expectations.push_back(std::move(r));
    }
  }

  nlohmann::json& s = result_.summary;
  s = nlohmann::json::object();
  s["scenario"] = scenario_.name;
  s["source"] = scenario_.source;
  s["seed"] = result_.seed;
  s["duration_s"] = scenario_.duration_s;
  s["sim_s"] = result_.sim_s;
  s["steps"] = result_.steps;
  s["passed"] = result_.passed;
  s["expectations"] = std::move(expectations);
  s["vehicles"] = metrics_.to_json();
  s["telemetry_hash"] = hex64(result_.telemetry_hash);
  s["world_hash"] = hex64(result_.world_hash);
  s["wall_clock"] = {{"wall_s", result_.wall_s},
                     {"realtime_factor", result_.wall_s > 0 ? result_.sim_s / result_.wall_s : 0.0},
                     {"note", "wall-clock values are not deterministic"}};
  if (recorder_.is_open()) {
    recorder_.write_json("summary.json", s);
    recorder_.close();
    result_.recorder_error = recorder_.error();
  }
  return result_;
}

}  // namespace phui
