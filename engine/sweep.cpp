#include "engine/sweep.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "engine/scenario.hpp"

extern char** environ;

namespace phui {

namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

double wall_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string value_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

std::string pad_index(int i, int n) {
  int width = 4;
  for (int m = n - 1; m >= 10000; m /= 10) ++width;
  char buf[32];
  std::snprintf(buf, sizeof buf, "run-%0*d", width, i);
  return buf;
}

Result<ojson> read_ordered_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) return Result<ojson>::failure(path + ": cannot open");
  std::stringstream ss;
  ss << f.rdbuf();
  try {
    return Result<ojson>(ojson::parse(ss.str()));
  } catch (const std::exception& e) {
    return Result<ojson>::failure(path + ": not valid JSON: " + e.what());
  }
}

bool write_file(const std::string& path, const std::string& text, std::string& error) {
  std::ofstream f(path);
  f << text;
  f.close();
  if (!f) {
    error = path + ": cannot write";
    return false;
  }
  return true;
}

// a CSV field: quoted when it holds a comma, quote or newline
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string csv_number(const json& v) {
  if (v.is_null()) return "";
  if (v.is_number_float()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.9g", v.get<double>());
    return buf;
  }
  return value_text(v);
}

std::string shell_quote(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-./=:,+") ==
                        std::string::npos)
    return s;
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

// ---- spec -------------------------------------------------------------------------------

Result<SweepSpec> load_sweep_spec(const std::string& path) {
  Result<ojson> j = read_ordered_json(path);
  if (!j) return Result<SweepSpec>::failure(j.error());
  const std::string dir = fs::path(path).parent_path().string();
  return sweep_spec_from_json(j.value(), path, dir);
}

Result<SweepSpec> sweep_spec_from_json(const ojson& j, const std::string& source, const std::string& base_dir) {
  using R = Result<SweepSpec>;
  auto fail = [&](const std::string& key, const std::string& what) {
    std::string msg = source.empty() ? std::string("sweep spec") : source;
    msg.append(": ").append(key);
    if (!key.empty()) msg.append(": ");
    msg.append(what);
    return R::failure(msg);
  };
  if (!j.is_object()) return fail("", "expected a JSON object {scenario, seeds, params, jobs, out}");
  static const std::set<std::string> known = {"scenario", "seeds", "params", "jobs", "out", "metrics", "description"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (!known.count(it.key()))
      return fail(it.key(), "unknown key (expected scenario, seeds, params, jobs, out, metrics, description)");
  }
  SweepSpec s;
  s.source = source;
  if (!j.contains("scenario") || !j["scenario"].is_string() || j["scenario"].get<std::string>().empty())
    return fail("scenario", "missing required key: the scenario file to sweep (a string)");
  {
    const std::string given = j["scenario"].get<std::string>();
    fs::path p(given);
    if (p.is_relative() && !base_dir.empty() && fs::exists(fs::path(base_dir) / p)) p = fs::path(base_dir) / p;
    s.scenario = p.lexically_normal().string();
    if (!fs::exists(s.scenario)) return fail("scenario", "no such file: " + given);
  }
  if (j.contains("seeds")) {
    const ojson& sd = j["seeds"];
    auto seed_of = [&](const ojson& v, const std::string& key, uint64_t& out) -> std::string {
      if (!v.is_number_integer() || (v.is_number_integer() && v.get<int64_t>() < 0 && !v.is_number_unsigned()))
        return key + ": expected a non-negative integer, got " + v.dump();
      out = v.get<uint64_t>();
      return "";
    };
    if (sd.is_array()) {
      if (sd.empty()) return fail("seeds", "expected at least one seed");
      for (size_t i = 0; i < sd.size(); ++i) {
        uint64_t x = 0;
        if (std::string e = seed_of(sd[i], "seeds[" + std::to_string(i) + "]", x); !e.empty()) return fail("", e);
        s.seeds.push_back(x);
      }
    } else if (sd.is_object()) {
      for (auto it = sd.begin(); it != sd.end(); ++it)
        if (it.key() != "from" && it.key() != "to") return fail("seeds." + it.key(), "unknown key (expected from, to)");
      if (!sd.contains("from") || !sd.contains("to")) return fail("seeds", "expected {\"from\": a, \"to\": b}");
      uint64_t a = 0, b = 0;
      if (std::string e = seed_of(sd["from"], "seeds.from", a); !e.empty()) return fail("", e);
      if (std::string e = seed_of(sd["to"], "seeds.to", b); !e.empty()) return fail("", e);
      if (b < a) return fail("seeds", "to (" + std::to_string(b) + ") is below from (" + std::to_string(a) + ")");
      if (b - a >= 1000000) return fail("seeds", "more than a million seeds");
      for (uint64_t x = a; x <= b; ++x) s.seeds.push_back(x);
    } else {
      return fail("seeds", "expected a list of seeds or {\"from\": a, \"to\": b}, got " + sd.dump());
    }
  }
  if (j.contains("params")) {
    const ojson& ps = j["params"];
    if (!ps.is_object()) return fail("params", "expected an object {\"key.path\": [values...]}, got " + ps.dump());
    for (auto it = ps.begin(); it != ps.end(); ++it) {
      const std::string key = "params." + it.key();
      if (it.key().empty()) return fail("params", "empty key path");
      if (!it.value().is_array() || it.value().empty())
        return fail(key, "expected a non-empty list of values, got " + it.value().dump());
      SweepParam p;
      p.key = it.key();
      for (const ojson& v : it.value()) p.values.push_back(json::parse(v.dump()));
      s.params.push_back(std::move(p));
    }
  }
  if (j.contains("jobs")) {
    if (!j["jobs"].is_number_integer() || j["jobs"].get<int64_t>() < 1 || j["jobs"].get<int64_t>() > 1024)
      return fail("jobs", "expected an integer in 1..1024, got " + j["jobs"].dump());
    s.jobs = j["jobs"].get<int>();
  }
  if (j.contains("out")) {
    if (!j["out"].is_string() || j["out"].get<std::string>().empty())
      return fail("out", "expected a folder name, got " + j["out"].dump());
    s.out = j["out"].get<std::string>();
  }
  if (j.contains("metrics")) {
    if (!j["metrics"].is_array()) return fail("metrics", "expected a list of summary metric names");
    for (const ojson& m : j["metrics"]) {
      if (!m.is_string()) return fail("metrics", "expected metric names (strings), got " + m.dump());
      s.metrics.push_back(m.get<std::string>());
    }
  }
  size_t n = std::max<size_t>(1, s.seeds.size());
  for (const SweepParam& p : s.params) {
    n *= p.values.size();
    if (n > 1000000) return fail("params", "the sweep expands to more than a million runs");
  }
  return R(std::move(s));
}

// ---- expansion --------------------------------------------------------------------------

std::string sweep_run_label(const SweepSpec& spec, const SweepRun& r) {
  std::string s;
  if (r.seed) s.append("seed=").append(std::to_string(*r.seed));
  for (size_t k = 0; k < spec.params.size() && k < r.values.size(); ++k) {
    if (!s.empty()) s.push_back(' ');
    s.append(spec.params[k].key).append("=").append(value_text(r.values[k]));
  }
  return s;
}

std::vector<SweepRun> expand_sweep(const SweepSpec& spec) {
  // (spec) => cartesian product: params in spec order (first slowest), seeds fastest
  size_t n_comb = 1;
  for (const SweepParam& p : spec.params) n_comb *= p.values.size();
  const size_t n_seeds = std::max<size_t>(1, spec.seeds.size());
  const int total = static_cast<int>(n_comb * n_seeds);
  std::vector<SweepRun> runs;
  runs.reserve(static_cast<size_t>(total));
  for (size_t c = 0; c < n_comb; ++c) {
    std::vector<json> values(spec.params.size());
    size_t rest = c;
    for (size_t k = spec.params.size(); k-- > 0;) {
      const size_t m = spec.params[k].values.size();
      values[k] = spec.params[k].values[rest % m];
      rest /= m;
    }
    for (size_t si = 0; si < n_seeds; ++si) {
      SweepRun r;
      r.index = static_cast<int>(runs.size());
      if (!spec.seeds.empty()) r.seed = spec.seeds[si];
      r.values = values;
      r.dir = (fs::path(spec.out) / pad_index(r.index, total)).string();
      r.input = (fs::path(r.dir) / "input.json").string();
      runs.push_back(std::move(r));
    }
  }
  return runs;
}

std::string set_json_path(json& doc, const std::string& path, const json& value) {
  // "a.b[2].c" => doc["a"]["b"][2]["c"] = value
  json* node = &doc;
  size_t i = 0;
  std::string walked;
  while (i < path.size()) {
    if (path[i] == '[') {
      const size_t close = path.find(']', i);
      if (close == std::string::npos) return "'" + path + "': missing ']'";
      const std::string digits = path.substr(i + 1, close - i - 1);
      if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos)
        return "'" + path + "': index '" + digits + "' is not a number";
      const size_t idx = std::stoul(digits);
      if (!node->is_array()) return "'" + path + "': " + (walked.empty() ? "the document" : walked) + " is not a list";
      if (idx >= node->size())
        return "'" + path + "': " + walked + " has " + std::to_string(node->size()) + " entries (index " + digits + ")";
      walked += "[" + digits + "]";
      node = &(*node)[idx];
      i = close + 1;
      if (i < path.size() && path[i] == '.') ++i;
    } else {
      size_t end = path.find_first_of(".[", i);
      if (end == std::string::npos) end = path.size();
      const std::string key = path.substr(i, end - i);
      if (key.empty()) return "'" + path + "': empty key";
      if (node->is_null()) *node = json::object();
      if (!node->is_object()) return "'" + path + "': " + (walked.empty() ? "the document" : walked) + " is not an object";
      if (!walked.empty()) walked.push_back('.');
      walked.append(key);
      node = &(*node)[key];
      i = end;
      if (i < path.size() && path[i] == '.') ++i;
    }
  }
  *node = value;
  return "";
}

Result<std::vector<SweepRun>> prepare_sweep(const SweepSpec& spec) {
  // (spec) => every run validated, OUT/plan.json and OUT/run-*/input.json written
  using R = Result<std::vector<SweepRun>>;
  const std::string where = spec.source.empty() ? "sweep" : spec.source;
  Result<ojson> raw = read_ordered_json(spec.scenario);
  if (!raw) return R::failure(where + ": scenario: " + raw.error());
  const std::string base_dir = [&] {
    const std::string d = fs::path(spec.scenario).parent_path().string();
    return d.empty() ? std::string(".") : d;
  }();
  {  // the scenario itself must load (its own messages)
    Result<Scenario> plain = load_scenario(spec.scenario);
    if (!plain) return R::failure(where + ": scenario: " + plain.error());
  }
  std::vector<SweepRun> runs = expand_sweep(spec);
  std::error_code ec;
  fs::create_directories(spec.out, ec);
  if (ec) return R::failure(where + ": out: cannot create " + spec.out + ": " + ec.message());
  json plan = json::array();
  // runs that share parameter values share a resolved document (seeds differ on the command line)
  std::string last_key;
  json last_doc;
  for (SweepRun& r : runs) {
    const std::string label = sweep_run_label(spec, r);
    const std::string key = json(r.values).dump();
    if (key != last_key || r.index == 0) {
      json doc = json::parse(raw.value().dump());
      for (size_t k = 0; k < spec.params.size(); ++k) {
        if (std::string e = set_json_path(doc, spec.params[k].key, r.values[k]); !e.empty())
          return R::failure(where + ": params: " + e);
      }
      Result<Scenario> sc = scenario_from_json(doc, spec.scenario, base_dir);
      if (!sc) return R::failure(where + ": run " + std::to_string(r.index) + " (" + label + "): " + sc.error());
      last_doc = scenario_to_json(sc.value());
      last_key = key;
    }
    fs::create_directories(r.dir, ec);
    if (ec) return R::failure(where + ": cannot create " + r.dir + ": " + ec.message());
    // results of an earlier sweep into the same folder must not be aggregated as this one's
    fs::remove(fs::path(r.dir) / "summary.json", ec);
    fs::remove(fs::path(r.dir) / "log.txt", ec);
    std::string error;
    if (!write_file(r.input, last_doc.dump(1) + "\n", error)) return R::failure(where + ": " + error);
    json row = {{"index", r.index}, {"dir", r.dir}, {"input", r.input}};
    row["seed"] = r.seed ? json(*r.seed) : json(nullptr);
    json params = json::object();
    for (size_t k = 0; k < spec.params.size(); ++k) params[spec.params[k].key] = r.values[k];
    row["params"] = params;
    plan.push_back(std::move(row));
  }
  std::string error;
  const json plan_doc = {{"scenario", spec.scenario}, {"runs", plan}};
  if (!write_file((fs::path(spec.out) / "plan.json").string(), plan_doc.dump(1) + "\n", error))
    return R::failure(where + ": " + error);
  return R(std::move(runs));
}

std::vector<std::string> run_argv(const SweepRun& r, const std::string& phui) {
  std::vector<std::string> a = {phui, "run", r.input, "--out", r.dir, "--quiet"};
  if (r.seed) {
    a.push_back("--seed");
    a.push_back(std::to_string(*r.seed));
  }
  return a;
}

std::string run_shell_command(const SweepRun& r, const std::string& phui) {
  std::string s;
  for (const std::string& a : run_argv(r, phui)) {
    if (!s.empty()) s.push_back(' ');
    s.append(shell_quote(a));
  }
  return s;
}

std::string self_executable() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

// ---- process pool -----------------------------------------------------------------------

std::vector<SweepOutcome> execute_sweep(const std::vector<SweepRun>& runs, const std::string& phui, int jobs,
                                        const std::function<void(const SweepRun&, const SweepOutcome&, int, int)>& on_done) {
  // (runs, jobs) => at most `jobs` children of `phui run` at a time, reaped as they end
  std::vector<SweepOutcome> out(runs.size());
  std::map<pid_t, size_t> running;
  std::vector<double> started_at(runs.size(), 0.0);
  size_t next = 0;
  int done = 0;
  const int total = static_cast<int>(runs.size());
  jobs = std::max(1, jobs);
  auto finish = [&](size_t i) {
    ++done;
    if (on_done) on_done(runs[i], out[i], done, total);
  };
  while (next < runs.size() || !running.empty()) {
    while (next < runs.size() && static_cast<int>(running.size()) < jobs) {
      const size_t i = next++;
      const SweepRun& r = runs[i];
      const std::vector<std::string> args = run_argv(r, phui);
      std::vector<char*> argv;
      for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      const std::string log = (fs::path(r.dir) / "log.txt").string();
      posix_spawn_file_actions_t fa;
      posix_spawn_file_actions_init(&fa);
      posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
      posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
      pid_t pid = 0;
      const int rc = posix_spawn(&pid, phui.c_str(), &fa, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&fa);
      if (rc != 0) {
        out[i].error = "cannot start " + phui + ": " + std::strerror(rc);
        finish(i);
        continue;
      }
      out[i].started = true;
      started_at[i] = wall_now_s();
      running[pid] = i;
    }
    if (running.empty()) continue;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      // no children left that we know of (should not happen): mark the rest as errors
      for (auto& [p, i] : running) {
        out[i].error = "lost track of the process";
        finish(i);
      }
      running.clear();
      continue;
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;  // not ours
    const size_t i = it->second;
    running.erase(it);
    out[i].wall_s = wall_now_s() - started_at[i];
    if (WIFEXITED(status)) out[i].exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) out[i].signal = WTERMSIG(status);
    finish(i);
  }
  return out;
}

// ---- aggregate --------------------------------------------------------------------------

Result<SweepTotals> aggregate_sweep(const SweepSpec& spec, const std::vector<SweepRun>& runs,
                                    const std::vector<SweepOutcome>& outcomes) {
  // (run directories' summary.json, outcomes) => OUT/aggregate.csv, OUT/aggregate.json
  using R = Result<SweepTotals>;
  SweepTotals totals;
  totals.runs = static_cast<int>(runs.size());
  json rows = json::array();
  std::vector<std::string> metric_columns;  // "<vehicle>.<metric>", first-seen order
  std::set<std::string> seen_columns;
  const std::set<std::string> wanted(spec.metrics.begin(), spec.metrics.end());
  for (size_t i = 0; i < runs.size(); ++i) {
    const SweepRun& r = runs[i];
    json row = json::object();
    row["run"] = r.index;
    row["dir"] = r.dir;
    row["seed"] = r.seed ? json(*r.seed) : json(nullptr);
    json params = json::object();
    for (size_t k = 0; k < spec.params.size(); ++k) params[spec.params[k].key] = r.values[k];
    row["params"] = params;
    const SweepOutcome* o = i < outcomes.size() ? &outcomes[i] : nullptr;
    if (o) {
      row["exit_code"] = o->exit_code;
      row["wall_s"] = o->wall_s;
      if (o->signal) row["signal"] = o->signal;
      if (!o->error.empty()) row["error"] = o->error;
    }
    // summary.json of the run
    json summary;
    const fs::path sp = fs::path(r.dir) / "summary.json";
    bool have_summary = false;
    if (fs::exists(sp)) {
      std::ifstream f(sp);
      try {
        summary = json::parse(f);
        have_summary = summary.is_object();
      } catch (const std::exception&) {
        have_summary = false;
      }
    }
    std::string status;
    json failed = json::array();
    if (have_summary) {
      for (const json& e : summary.value("expectations", json::array()))
        if (!e.value("pass", true)) failed.push_back(e.value("line", std::string()));
      const bool passed = summary.value("passed", false);
      status = passed ? "pass" : "fail";
      // a run whose process failed otherwise (crash after writing, bad exit) is an error
      if (o && (o->signal != 0 || (o->exit_code != 0 && o->exit_code != 1) || (passed && o->exit_code != 0)))
        status = "error";
      row["telemetry_hash"] = summary.value("telemetry_hash", std::string());
      json metrics = json::object();
      if (summary.contains("vehicles") && summary["vehicles"].is_object()) {
        for (auto v = summary["vehicles"].begin(); v != summary["vehicles"].end(); ++v) {
          if (!v.value().contains("metrics")) continue;
          for (auto m = v.value()["metrics"].begin(); m != v.value()["metrics"].end(); ++m) {
            if (!wanted.empty() && !wanted.count(m.key())) continue;
            const std::string col = v.key() + "." + m.key();
            metrics[col] = m.value();
            if (seen_columns.insert(col).second) metric_columns.push_back(col);
          }
        }
      }
      row["metrics"] = metrics;
    } else {
      status = (o && o->started) || (o && !o->error.empty()) ? "error" : "missing";
    }
    row["status"] = status;
    row["failed_expectations"] = failed;
    if (status == "pass") ++totals.passed;
    else if (status == "fail") ++totals.failed;
    else if (status == "error") ++totals.errors;
    else ++totals.missing;
    rows.push_back(std::move(row));
  }

  // CSV: run, status, seed, params..., failed_expectations, exit_code, wall_s, metrics...
  std::string csv = "run,status,seed";
  auto cell = [&csv](const std::string& text) {
    csv.push_back(',');
    csv.append(text);
  };
  for (const SweepParam& p : spec.params) cell(csv_field(p.key));
  for (const char* c : {"failed_expectations", "exit_code", "wall_s", "telemetry_hash"}) cell(c);
  for (const std::string& c : metric_columns) cell(csv_field(c));
  csv.push_back('\n');
  for (const json& row : rows) {
    csv.append(std::to_string(row["run"].get<int>()));
    cell(row["status"].get<std::string>());
    cell(row["seed"].is_null() ? std::string() : std::to_string(row["seed"].get<uint64_t>()));
    for (const SweepParam& p : spec.params) cell(csv_field(value_text(row["params"][p.key])));
    cell(std::to_string(row["failed_expectations"].size()));
    cell(row.contains("exit_code") ? std::to_string(row["exit_code"].get<int>()) : std::string());
    cell(row.contains("wall_s") ? csv_number(row["wall_s"]) : std::string());
    cell(row.value("telemetry_hash", std::string()));
    const json no_metrics = json::object();
    const json& m = row.contains("metrics") ? row["metrics"] : no_metrics;
    for (const std::string& c : metric_columns) cell(m.contains(c) ? csv_field(csv_number(m[c])) : std::string());
    csv.push_back('\n');
  }
  std::string error;
  if (!write_file((fs::path(spec.out) / "aggregate.csv").string(), csv, error)) return R::failure(error);
  const json doc = {{"scenario", spec.scenario},
                    {"runs", totals.runs},
                    {"passed", totals.passed},
                    {"failed", totals.failed},
                    {"errors", totals.errors},
                    {"missing", totals.missing},
                    {"rows", rows}};
  if (!write_file((fs::path(spec.out) / "aggregate.json").string(), doc.dump(1) + "\n", error))
    return R::failure(error);
  return R(totals);
}

}  // namespace phui
