// Scenarios: the shipped files load (and their resolved form round-trips), malformed
// files fail with one exact message each, every paper scenario runs in-process and meets
// its `expect` plus physics checks stated here from the paper's numbers, and a run is
// deterministic (same seed: identical telemetry; another seed: different noise).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "engine/scenario.hpp"
#include "engine/scenario_runner.hpp"
#include "engine/telemetry_signals.hpp"

namespace phui {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const fs::path kSourceDir = PHUI_SOURCE_DIR;
const fs::path kScenarios = kSourceDir / "configs" / "scenarios";

fs::path scratch_dir(const std::string& test) {
  const fs::path dir = fs::path(PHUI_BINARY_DIR) / "test-scratch" / "scenarios" / test;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string write_file(const fs::path& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
  return path.string();
}

Scenario load_ok(const fs::path& path) {
  Result<Scenario> r = load_scenario(path.string());
  EXPECT_TRUE(r.ok()) << r.error();
  return r.ok() ? r.value() : Scenario{};
}

const std::vector<std::string> kPaperScenarios = {
    "paper-hil-sec7",        "paper-estimator-sec8-force",   "paper-estimator-sec8-torque-x",
    "paper-estimator-sec8-torque-z", "paper-phui-sec9-1",    "paper-tracking-sec9-2-sigma0",
    "paper-tracking-sec9-2-sigma0.1", "paper-tracking-sec9-2-sigma0.5"};

// ---- loading -------------------------------------------------------------------------------

TEST(ScenarioFiles, EveryShippedScenarioLoadsAndTheIssueListIsShipped) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(kScenarios)) {
    if (e.path().extension() != ".json") continue;
    const Scenario s = load_ok(e.path());
    EXPECT_EQ(s.name, e.path().stem().string()) << "the name matches the file";
    EXPECT_FALSE(s.description.empty()) << e.path();
    EXPECT_FALSE(s.expect.empty()) << e.path() << ": a shipped scenario is a regression test";
    names.push_back(s.name);
  }
  std::vector<std::string> required = kPaperScenarios;
  required.push_back("multi-uav");
  for (const std::string& n : required)
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n << " is not shipped";
}

TEST(ScenarioFiles, ResolvedFormRoundTripsExactly) {
  for (const auto& e : fs::directory_iterator(kScenarios)) {
    if (e.path().extension() != ".json") continue;
    const Scenario s = load_ok(e.path());
    const json resolved = scenario_to_json(s);
    const Result<Scenario> again = scenario_from_json(resolved, "resolved");
    ASSERT_TRUE(again.ok()) << e.path() << ": " << again.error();
    EXPECT_EQ(scenario_to_json(again.value()), resolved) << e.path();
    // the vehicle params inline are the file's: same physics
    for (size_t i = 0; i < s.vehicles.size(); ++i) {
      EXPECT_EQ(again.value().vehicles[i].def.nominal.mass_kg, s.vehicles[i].def.nominal.mass_kg);
      EXPECT_EQ(again.value().vehicles[i].def.nominal.admittance.sigma_Npm,
                s.vehicles[i].def.nominal.admittance.sigma_Npm);
    }
  }
}

TEST(ScenarioFiles, PaperNumbersAreWhatTheFilesSay) {
  // §7: F_ext = (2, -2, 0) N in H from 8.5 s; s3 pressed on [25, 30); s4 + s5 together at 54 s
  const Scenario hil = load_ok(kScenarios / "paper-hil-sec7.json");
  ASSERT_EQ(hil.vehicles.size(), 1u);
  const VehicleDef& v = hil.vehicles[0].def;
  ASSERT_EQ(v.disturbances.size(), 1u);
  const auto& c = std::get<ConstantWrench>(v.disturbances[0]);
  EXPECT_EQ(c.F_N, Vec3(2.0, -2.0, 0.0));
  EXPECT_EQ(c.frame, ForceFrame::H);
  EXPECT_EQ(c.start_s, 8.5);
  EXPECT_TRUE(std::isinf(c.end_s));
  const auto& hb = hil.vehicles[0].hil_buttons;
  ASSERT_GE(hb.size(), 4u);
  EXPECT_EQ(hb[0].mask, 1u << 2);
  EXPECT_EQ(hb[0].from_s, 25.0);
  EXPECT_EQ(hb[0].to_s, 30.0);
  EXPECT_EQ(hb[3].mask, (1u << 3) | (1u << 4));

  // §8: the weights' forces (m g) and the -60° azimuth of the horizontal pulls
  const Scenario f = load_ok(kScenarios / "paper-estimator-sec8-force.json");
  const auto& d = f.vehicles[0].def.disturbances;
  ASSERT_EQ(d.size(), 6u);
  double z_total_at_60 = 0.0;
  for (const Disturbance& x : d) {
    const auto& w = std::get<HangingWeight>(x);
    if (w.add_s <= 60.0 && 60.0 < w.remove_s) z_total_at_60 += w.mass_kg;
  }
  EXPECT_NEAR(z_total_at_60, 0.443, 1e-12);  // 443 g at 57..69 s
  const auto& pull = std::get<HangingWeight>(d[5]);
  EXPECT_NEAR(pull.mass_kg * kGravity_mps2, 1.34, 1e-12);  // force_N → mass = F / g
  EXPECT_NEAR(std::atan2(pull.pull_direction_W.y(), pull.pull_direction_W.x()), -kPi / 3.0, 1e-12);
  EXPECT_EQ(pull.pull_direction_W.z(), 0.0);

  // §8 torques: 27 g at 0.375 m → 0.0993 N m about x / about z
  for (const char* name : {"paper-estimator-sec8-torque-x", "paper-estimator-sec8-torque-z"}) {
    const Scenario t = load_ok(kScenarios / (std::string(name) + ".json"));
    const auto& w = std::get<HangingWeight>(t.vehicles[0].def.disturbances.at(0));
    const Vec3 tau = w.attachment_B_m.cross(w.mass_kg * w.gravity_mps2 * w.pull_direction_W);
    const int axis = std::string(name).back() == 'x' ? 0 : 2;
    EXPECT_NEAR(tau[axis], 0.375 * 0.027 * kGravity_mps2, 1e-12) << name;
    EXPECT_NEAR(tau.norm(), std::abs(tau[axis]), 1e-12) << name << ": about one axis only";
  }

  // §9.2: circle of 3 m at 0.3 m/s; sigma per file; the stack override sits on the params file
  for (const auto& [file, sigma] : std::vector<std::pair<std::string, double>>{
           {"paper-tracking-sec9-2-sigma0", 0.0}, {"paper-tracking-sec9-2-sigma0.1", 0.1},
           {"paper-tracking-sec9-2-sigma0.5", 0.5}}) {
    const Scenario t = load_ok(kScenarios / (file + ".json"));
    const VehicleDef& vd = t.vehicles[0].def;
    EXPECT_EQ(vd.trajectory.kind, TrajectoryKind::Circle);
    EXPECT_EQ(vd.trajectory.diameter_m, 3.0);
    EXPECT_EQ(vd.trajectory.speed_mps, 0.3);
    EXPECT_EQ(vd.nominal.admittance.sigma_Npm, Vec3::Constant(sigma)) << file;
    EXPECT_EQ(vd.nominal.admittance.delta_Nspm, Vec3::Constant(1.0)) << file << ": δ = 1 (eq. 40)";
    EXPECT_EQ(vd.nominal.tracker.K_p, Vec3::Constant(25.0)) << file << ": §9 gains from the params file";
    EXPECT_EQ(t.vehicles[0].params_file, "configs/vehicles/mk-quadro.json");
  }
}

TEST(ScenarioLoader, ParamsFileIsFoundNextToTheScenarioOrAboveItAndOverridesApply) {
  const fs::path dir = scratch_dir("params_lookup");
  fs::create_directories(dir / "vehicles");
  fs::create_directories(dir / "scenarios");
  write_file(dir / "vehicles" / "light.json", R"({"name": "light", "mass_kg": 1.2})");
  const std::string path = write_file(dir / "scenarios" / "s.json", R"({
    "duration_s": 1,
    "vehicles": [{"params": "vehicles/light.json",
                  "stack": {"admittance": {"sigma_Npm": 0.25}},
                  "plant": {"mass_kg": 1.32, "inertia_diag_kgm2": [0.033, 0.033, 0.06]}}]})");
  const Scenario s = load_ok(path);
  ASSERT_EQ(s.vehicles.size(), 1u);
  const VehicleDef& v = s.vehicles[0].def;
  EXPECT_EQ(v.name, "uav1");                // default name
  EXPECT_EQ(v.nominal.mass_kg, 1.2);        // from the file (found one folder up)
  EXPECT_EQ(v.nominal.admittance.sigma_Npm, Vec3::Constant(0.25));
  ASSERT_TRUE(v.plant.has_value());         // the true plant: 10 % heavier
  EXPECT_EQ(v.plant->mass_kg, 1.32);
  EXPECT_EQ(v.plant->admittance.sigma_Npm, Vec3::Constant(0.25)) << "the plant starts from the stack's params";
  EXPECT_EQ(v.trajectory.kind, TrajectoryKind::Hover);
  EXPECT_EQ(v.trajectory.position_W_m, v.p_W_m) << "hover defaults to the initial position";
  EXPECT_EQ(s.name, "s");
}

// ---- malformed files: one exact message each --------------------------------------------------

struct BadCase {
  const char* what;
  std::string text;      // the whole file
  std::string message;   // after "<file>: "
};

// A valid scenario with one vehicle and two avatars; `patch` edits it.
std::string base_with(const std::string& vehicle_extra, const std::string& avatars, const std::string& top_extra = "") {
  return R"({"duration_s": 30, )" + top_extra + R"("vehicles": [{"name": "uav")" + vehicle_extra + "}]" +
         (avatars.empty() ? "" : R"(, "avatars": )" + avatars) + "}";
}

TEST(ScenarioLoader, MalformedScenariosFailWithExactMessages) {
  const std::string script_ok = R"([{"t": 1, "action": "push_sensor", "vehicle": "uav", "sensor": 1},
      {"t": 3, "action": "retreat"}, {"t": 4, "action": "impact", "vehicle": "uav", "angle_deg": 90}])";
  const std::vector<BadCase> cases = {
      {"missing duration", R"({"vehicles": [{}]})", "missing required key \"duration_s\""},
      {"required key misspelt", R"({"duration_s": 1, "vehicls": [{}]})",
       "missing required key \"vehicles\" (\"vehicls\" is there: a typo?)"},
      {"typo at the top", R"({"duration_s": 1, "vehicles": [{}], "telemetry_rate_hz": 10})",
       "telemetry_rate_hz: unknown key (did you mean \"telemetry_rate_Hz\"?)"},
      {"negative duration", R"({"duration_s": -1, "vehicles": [{}]})", "duration_s: expected > 0, got -1"},
      {"no vehicle", R"({"duration_s": 1, "vehicles": []})", "vehicles: expected at least one vehicle, got an array of 0"},
      {"params file missing", base_with(R"(, "params": "configs/vehicles/nope.json")", ""),
       "vehicles[0].params: cannot find \"configs/vehicles/nope.json\" (looked next to the scenario, in the folders "
       "above it and in the working directory)"},
      {"stack override out of range", base_with(R"(, "stack": {"admittance": {"sigma_Npm": -1}})", ""),
       "vehicles[0].stack.admittance.sigma_Npm: expected >= 0, got -1"},
      {"plant override typo", base_with(R"(, "plant": {"mass_k": 2})", ""),
       "vehicles[0].plant.mass_k: unknown key (did you mean \"mass_kg\"?)"},
      {"trajectory kind", base_with(R"(, "trajectory": {"kind": "spiral"})", ""),
       "vehicles[0].trajectory.kind: expected one of \"hover\", \"takeoff\", \"land\", \"circle\", \"waypoints\", got "
       "\"spiral\""},
      {"circle without centre", base_with(R"(, "trajectory": {"kind": "circle"})", ""),
       "vehicles[0].trajectory: missing required key \"position_W_m\" (the centre of the circle)"},
      {"short vector", base_with(R"(, "initial": {"p_W_m": [0, 0]})", ""),
       "vehicles[0].initial.p_W_m: expected 3 numbers, got an array of 2"},
      {"sensor mode", base_with(R"(, "sensors": {"mode": "perfect"})", ""),
       "vehicles[0].sensors.mode: expected \"truth\" or \"simulated\", got \"perfect\""},
      {"disturbance without type", base_with(R"(, "disturbances": [{"F_N": [1, 0, 0]}])", ""),
       "vehicles[0].disturbances[0]: missing required key \"type\""},
      {"weight given twice", base_with(R"(, "disturbances": [{"type": "hanging_weight", "mass_kg": 0.1, "force_N": 1}])", ""),
       "vehicles[0].disturbances[0]: expected either \"mass_kg\" or \"force_N\", not both"},
      {"weight removed before added",
       base_with(R"(, "disturbances": [{"type": "hanging_weight", "mass_kg": 0.1, "add_s": 5, "remove_s": 2}])", ""),
       "vehicles[0].disturbances[0].remove_s: expected > add_s (5), got 2"},
      {"HIL button 9 of 8", base_with(R"(, "hil_buttons": [{"sensors": [9], "from_s": 1, "to_s": 2}])", ""),
       "vehicles[0].hil_buttons[0].sensors[0]: expected an integer in 1..8, got 9"},
      {"sensor 9 in a script (the issue's example)",
       base_with("", R"([{"name": "a", "script": [{"t": 1, "action": "retreat"}]},
                         {"name": "b", "script": [{"t": 1, "action": "retreat"}, {"t": 2, "action": "retreat"},
                                                  {"t": 3, "action": "retreat"},
                                                  {"t": 4, "action": "push_sensor", "vehicle": "uav", "sensor": 9}]}])"),
       "avatars[1].script[3].sensor: expected an integer in 1..8, got 9"},
      {"unknown target vehicle",
       base_with("", R"([{"script": [{"t": 1, "action": "push_sensor", "vehicle": "uav2", "sensor": 1}]}])"),
       "avatars[0].script[0].vehicle: unknown vehicle \"uav2\" (vehicles: \"uav\")"},
      {"key of another action",
       base_with("", R"([{"script": [{"t": 1, "action": "impact", "vehicle": "uav", "angle_deg": 0, "sensor": 2}]}])"),
       "avatars[0].script[0].sensor: not used by action \"impact\" (it uses: vehicle, angle_deg, speed_mps)"},
      {"missing action parameter", base_with("", R"([{"script": [{"t": 1, "action": "push_angle", "vehicle": "uav"}]}])"),
       "avatars[0].script[0]: missing required key \"angle_deg\" (action \"push_angle\")"},
      {"action parameter misspelt",
       base_with("", R"([{"script": [{"t": 1, "action": "push_angle", "vehicle": "uav", "angle_dg": 90}]}])"),
       "avatars[0].script[0]: missing required key \"angle_deg\" (action \"push_angle\") (\"angle_dg\" is there: a typo?)"},
      {"script out of order",
       base_with("", R"([{"script": [{"t": 5, "action": "retreat"}, {"t": 2, "action": "retreat"}]}])"),
       "avatars[0].script[1].t: expected >= 5 (the previous action's t; a script is in time order), got 2"},
      {"action after the end", base_with("", R"([{"script": [{"t": 31, "action": "retreat"}]}])"),
       "avatars[0].script[0].t: expected <= 30, got 31"},
      {"duplicate avatar names", base_with("", R"([{"name": "h", "script": )" + script_ok + R"(}, {"name": "h"}])"),
       "avatars[1].name: expected a unique name, got \"h\" (also avatars[0])"},
      {"metric typo", base_with("", "", R"("expect": [{"metric": "rmse.F_ext.x", "max": 1}], )"),
       "expect[0].metric: unknown metric \"rmse.F_ext.x\" (did you mean \"rmse.F_ext_H.x\"?)"},
      {"signal typo",
       base_with("", "", R"("expect": [{"metric": "window_mean", "signal": "F_int_H.w", "within": [0, 1]}], )"),
       "expect[0].signal: unknown signal \"F_int_H.w\" (did you mean \"F_int_H.x\"?)"},
      {"no bound", base_with("", "", R"("expect": [{"metric": "contacts.count"}], )"),
       "expect[0]: missing a bound: \"min\", \"max\" or \"within\""},
      {"window beyond the run",
       base_with("", "", R"("expect": [{"metric": "window_max", "signal": "p_W.z", "to_s": 40, "max": 2}], )"),
       "expect[0].to_s: expected <= 30, got 40"},
      {"wall-clock signal",
       base_with("", "", R"("expect": [{"metric": "window_max", "signal": "split.solve_time_us", "max": 2}], )"),
       "expect[0].signal: \"split.solve_time_us\" is wall-clock time (not deterministic): it cannot be expected"},
      {"inverted bound", base_with("", "", R"("expect": [{"metric": "ticks", "within": [3, 1]}], )"),
       "expect[0].within: expected max >= min (3), got 1"},
      {"duplicate vehicle", R"({"duration_s": 1, "vehicles": [{"name": "a"}, {"name": "a"}]})",
       "vehicles[1].name: expected a unique name, got \"a\" (also vehicles[0])"},
      {"duplicate key", R"({"duration_s": 1, "duration_s": 2, "vehicles": [{}]})", "duration_s: duplicate key"},
  };
  ASSERT_GE(cases.size(), 15u);
  const fs::path dir = scratch_dir("malformed");
  int i = 0;
  for (const BadCase& c : cases) {
    const std::string path = write_file(dir / ("bad" + std::to_string(i++) + ".json"), c.text);
    const Result<Scenario> r = load_scenario(path);
    ASSERT_FALSE(r.ok()) << c.what;
    EXPECT_EQ(r.error(), path + ": " + c.message) << c.what;
  }
  // a syntax error names line and column (the JSON reader shared with vehicle configs)
  const std::string path = write_file(dir / "syntax.json", "{\n  \"duration_s\": 1,\n  \"vehicles\": [{]\n}");
  const Result<Scenario> r = load_scenario(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().rfind(path + ":3:17: invalid JSON: ", 0), 0u) << r.error();
}

// ---- expectations ------------------------------------------------------------------------------

TEST(Expectation, FailureLineSaysWhichAndByHowMuch) {
  Expectation e;
  e.windowed = true;
  e.metric = "window_mean";
  e.stat = WindowStat::Mean;
  e.signal = "F_int_H.y";
  e.from_s = 26.0;
  e.to_s = 30.0;
  e.min = -2.3;
  e.max = -1.7;
  const ExpectationResult r = judge(e, "uav", -1.52);
  EXPECT_FALSE(r.pass);
  EXPECT_NEAR(r.margin, -0.18, 1e-12);
  EXPECT_EQ(r.line(), "FAIL uav: window_mean(F_int_H.y, 26..30 s) = -1.52, expected within [-2.3, -1.7] (off by 0.18)");
  const ExpectationResult ok = judge(e, "uav", -2.0);
  EXPECT_TRUE(ok.pass);
  EXPECT_NEAR(ok.margin, 0.3, 1e-12);
  // no value (e.g. no contact happened) and infinite values (never recovered)
  EXPECT_FALSE(judge(e, "uav", std::nan("")).pass);
  Expectation rec;
  rec.metric = "pushes.max_recovery_s";
  rec.max = 5.0;
  const ExpectationResult never = judge(rec, "uav", std::numeric_limits<double>::infinity());
  EXPECT_FALSE(never.pass);
  EXPECT_EQ(never.line(), "FAIL uav: pushes.max_recovery_s = inf, expected <= 5 (off by inf)");
  Expectation unrec;
  unrec.metric = "pushes.min_recovery_s";
  unrec.min = 10.0;
  EXPECT_TRUE(judge(unrec, "uav", std::numeric_limits<double>::infinity()).pass);
}

// ---- the paper scenarios run and meet their expectations -----------------------------------------

// Extra physics checks stated here from the paper (independent of the files' thresholds).
Expectation window(const std::string& signal, WindowStat stat, double from, double to, double lo, double hi) {
  Expectation e;
  e.key_path = "test";
  e.vehicle = "uav";
  e.windowed = true;
  e.metric = to_string(stat);
  e.stat = stat;
  e.signal = signal;
  e.from_s = from;
  e.to_s = to;
  e.min = lo;
  e.max = hi;
  return e;
}

std::vector<Expectation> physics_checks(const std::string& name) {
  const double w = 50.0;  // splitter weight (eq. 29)
  std::vector<Expectation> x;
  if (name == "paper-hil-sec7") {
    // s3 along -y: f3 = w/(w+1)·2 N (PAPER-NOTES §4); s7 against the force: f7 = F_sa
    x.push_back(window("F_int_H.y", WindowStat::Mean, 27.0, 30.0, -2.0 * w / (w + 1) - 0.15, -2.0 * w / (w + 1) + 0.15));
    x.push_back(window("F_int_H.norm", WindowStat::Mean, 80.0, 84.0, 0.5 - 0.02, 0.5 + 0.02));
  } else if (name == "paper-estimator-sec8-force") {
    // the residual is a first-order low-pass of the truth (1/K_I = 0.2 s): settled means
    x.push_back(window("F_ext_H.z", WindowStat::Mean, 36.0, 46.0, -0.087 * kGravity_mps2 - 0.05, -0.087 * kGravity_mps2 + 0.05));
    x.push_back(window("F_ext_H.z", WindowStat::Mean, 73.0, 83.0, -0.221 * kGravity_mps2 - 0.05, -0.221 * kGravity_mps2 + 0.05));
    x.push_back(window("err_F_ext_H.norm", WindowStat::Rms, 152.0, 160.0, 0.0, 0.1));  // 10/K_I after the last step
  } else if (name == "paper-estimator-sec8-torque-x") {
    x.push_back(window("tau_ext_B.x", WindowStat::Mean, 20.0, 45.0, 0.0993 - 0.005, 0.0993 + 0.005));
    x.push_back(window("tau_ext_B.x", WindowStat::Mean, 50.0, 60.0, -0.005, 0.005));
  } else if (name == "paper-estimator-sec8-torque-z") {
    x.push_back(window("tau_ext_B.z", WindowStat::Mean, 20.0, 45.0, 0.0993 - 0.005, 0.0993 + 0.005));
  } else if (name == "paper-phui-sec9-1") {
    x.push_back(window("F_int_H.norm", WindowStat::Max, 0.0, 25.0, 0.0, 0.0));  // nobody touches before 25 s
  }
  return x;
}

class PaperScenario : public ::testing::TestWithParam<std::string> {};

TEST_P(PaperScenario, RunsAndMeetsItsExpectations) {
  Scenario s = load_ok(kScenarios / (GetParam() + ".json"));
  const size_t n_file = s.expect.size();
  for (Expectation& e : physics_checks(GetParam())) s.expect.push_back(e);
  Result<std::unique_ptr<ScenarioRunner>> runner = ScenarioRunner::create(s);
  ASSERT_TRUE(runner.ok()) << runner.error();
  const RunResult& r = runner.value()->run();
  EXPECT_NEAR(r.sim_s, s.duration_s, 1e-9);
  for (size_t i = 0; i < r.expectations.size(); ++i)
    EXPECT_TRUE(r.expectations[i].pass) << r.expectations[i].line()
                                        << (r.expectations[i].expectation - s.expect.data() >= static_cast<long>(n_file)
                                                ? "  [test's physics check]" : "");
  EXPECT_TRUE(r.passed);
  for (const std::string& v : runner.value()->metrics().vehicles())
    EXPECT_EQ(runner.value()->metrics().value(v, "nonfinite_ticks").value(), 0.0) << v;
}

INSTANTIATE_TEST_SUITE_P(Paper, PaperScenario,
                         ::testing::Values("paper-hil-sec7", "paper-estimator-sec8-force",
                                           "paper-estimator-sec8-torque-x", "paper-estimator-sec8-torque-z",
                                           "paper-phui-sec9-1", "paper-tracking-sec9-2-sigma0",
                                           "paper-tracking-sec9-2-sigma0.1", "paper-tracking-sec9-2-sigma0.5",
                                           "multi-uav"),
                         [](const ::testing::TestParamInfo<std::string>& param) {
                           std::string n = param.param;
                           for (char& c : n)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return n;
                         });

// ---- the run directory and determinism -----------------------------------------------------------

std::vector<std::string> read_lines(const fs::path& p) {
  std::ifstream in(p);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

// CSV rows without the last column (the wall-clock solve time)
std::vector<std::string> deterministic_rows(const fs::path& csv) {
  std::vector<std::string> rows = read_lines(csv);
  for (std::string& r : rows) r = r.substr(0, r.rfind(','));
  return rows;
}

RunResult run_short(const std::string& file, double duration_s, uint64_t seed, const fs::path& out) {
  Scenario s = load_ok(kScenarios / file);
  s.duration_s = duration_s;
  s.expect.clear();
  for (ScenarioAvatar& a : s.avatars) a.script.clear();
  RunOptions o;
  o.seed = seed;
  o.out_dir = out.string();
  Result<std::unique_ptr<ScenarioRunner>> runner = ScenarioRunner::create(s, o);
  EXPECT_TRUE(runner.ok()) << runner.error();
  return runner.ok() ? runner.value()->run() : RunResult{};
}

TEST(ScenarioRun, SameSeedGivesIdenticalTelemetryAndAnotherSeedDiffers) {
  const fs::path dir = scratch_dir("determinism");
  // §8 torque-x: simulated sensors with noise on, a weight from 15 s (here: 16 s run)
  const RunResult a = run_short("paper-estimator-sec8-torque-x.json", 16.0, 7, dir / "a");
  const RunResult b = run_short("paper-estimator-sec8-torque-x.json", 16.0, 7, dir / "b");
  const RunResult c = run_short("paper-estimator-sec8-torque-x.json", 16.0, 8, dir / "c");
  EXPECT_EQ(a.telemetry_hash, b.telemetry_hash);
  EXPECT_EQ(a.world_hash, b.world_hash);
  EXPECT_NE(a.telemetry_hash, c.telemetry_hash) << "noise is seeded: another seed, other samples";
  EXPECT_NE(a.world_hash, c.world_hash);
  // the hash stands for the CSV: identical files apart from the wall-clock column
  const auto rows_a = deterministic_rows(dir / "a" / "telemetry_uav.csv");
  EXPECT_EQ(rows_a, deterministic_rows(dir / "b" / "telemetry_uav.csv"));
  EXPECT_NE(rows_a, deterministic_rows(dir / "c" / "telemetry_uav.csv"));
  EXPECT_EQ(a.summary["seed"], 7);
  EXPECT_EQ(c.summary["seed"], 8);
}

TEST(ScenarioRun, RunDirectoryHoldsTelemetryScenarioSummaryAndEvents) {
  const fs::path dir = scratch_dir("run_dir");
  Scenario s = load_ok(kScenarios / "paper-hil-sec7.json");
  s.duration_s = 26.0;  // through the start of the s3 press at 25 s
  s.expect.resize(1);   // F_dis_x over 12..25 s
  s.vehicles[0].hil_buttons.resize(1);  // (the later presses would start after the end)
  RunOptions o;
  o.out_dir = (dir / "run").string();
  Result<std::unique_ptr<ScenarioRunner>> runner = ScenarioRunner::create(s, o);
  ASSERT_TRUE(runner.ok()) << runner.error();
  const RunResult& r = runner.value()->run();
  EXPECT_TRUE(r.passed);
  EXPECT_TRUE(r.recorder_error.empty()) << r.recorder_error;

  // CSV: the signal table as header, one row per telemetry tick (100 Hz: the first control
  // tick at 2 ms, then 0.01 s .. 26 s)
  const std::vector<std::string> lines = read_lines(dir / "run" / "telemetry_uav.csv");
  std::string header;
  for (const TelemetrySignal& sig : telemetry_signals(8)) header += (header.empty() ? "" : ",") + sig.name;
  ASSERT_FALSE(lines.empty());
  EXPECT_EQ(lines[0], header);
  EXPECT_EQ(lines.size(), 2u + 26u * 100u);
  EXPECT_EQ(lines[1].substr(0, lines[1].find(',')), "0.002") << "first row at the first control tick";
  EXPECT_EQ(lines[2].substr(0, lines[2].find(',')), "0.01");
  EXPECT_EQ(lines.back().substr(0, lines.back().find(',')), "26");

  // scenario.json: the resolved scenario, loadable again
  std::ifstream sj(dir / "run" / "scenario.json");
  const json resolved = json::parse(sj);
  const Result<Scenario> again = scenario_from_json(resolved, "scenario.json");
  EXPECT_TRUE(again.ok()) << again.error();
  EXPECT_EQ(resolved["vehicles"][0]["params"]["mass_kg"], 1.6);

  // summary.json: metrics per vehicle, expectations with verdicts
  std::ifstream sm(dir / "run" / "summary.json");
  const json summary = json::parse(sm);
  EXPECT_EQ(summary["passed"], true);
  EXPECT_EQ(summary["expectations"].size(), 1u);
  EXPECT_EQ(summary["expectations"][0]["pass"], true);
  for (const std::string& m : RunMetrics::summary_metric_names())
    EXPECT_TRUE(summary["vehicles"]["uav"]["metrics"].contains(m)) << m;
  EXPECT_EQ(summary["vehicles"]["uav"]["metrics"]["contacts.count"], 0);

  // events.jsonl: the s3 press at 25 s (HIL) as a button event
  bool s3_on = false;
  for (const std::string& l : read_lines(dir / "run" / "events.jsonl")) {
    const json e = json::parse(l);
    if (e["kind"] == "button_changed" && e["sensor"] == 3 && e["active"] == true) {
      EXPECT_NEAR(e["t_s"].get<double>(), 25.0, 1e-9);
      s3_on = true;
    }
  }
  EXPECT_TRUE(s3_on);
}

}  // namespace
}  // namespace phui
