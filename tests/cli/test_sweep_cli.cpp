// `phui sweep` end to end: the built binary expands a tiny 2 × 2 sweep (two seeds × two
// values of an expectation bound) over a short hover scenario, runs each as its own
// `phui run` process (two at a time), and writes one directory per run plus the aggregate
// table. Asserted: four rows with the right seeds and values; the run directories hold the
// resolved input and `phui run`'s summary; a bound that a hover cannot meet (max |p − p_d|
// <= 0) fails exactly its two runs and the sweep's exit status; same seed and value give
// the same telemetry hash whatever the order the processes ran in; --list prints one
// runnable command per run; bad specs fail before any run, naming the key.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/cli/run_phui.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

using phui_cli_test::Cmd;
using phui_cli_test::run_phui;

class SweepCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("phui_sweep_test_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // 0.3 s of one hovering vehicle (truth sensors), one expectation on its tracking error
    const json scenario = {
        {"name", "tiny-hover"},
        {"duration_s", 0.3},
        {"telemetry_rate_Hz", 20},
        {"vehicles",
         {{{"name", "uav"},
           {"params", std::string(PHUI_SOURCE_DIR) + "/configs/vehicles/mk-quadro.json"},
           {"initial", {{"p_W_m", {0, 0, 1}}}},
           {"trajectory", {{"kind", "hover"}, {"position_W_m", {0, 0, 1}}}}}}},
        {"expect", {{{"metric", "tracking.max_err_p_d_m"}, {"max", 1.0}}}}};
    std::ofstream(dir_ / "tiny.json") << scenario.dump(1);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write_spec(const json& spec) {
    const fs::path p = dir_ / "spec.json";
    std::ofstream(p) << spec.dump(1);
    return p.string();
  }

  fs::path dir_;
};

TEST_F(SweepCli, TwoByTwoRowsDirectoriesAndFailures) {
  const std::string out = (dir_ / "out").string();
  // expect[0].max = 1 m passes (a hover tracks within millimetres), = 0 m cannot pass
  const std::string spec = write_spec({{"scenario", "tiny.json"},
                                       {"seeds", {3, 4}},
                                       {"params", {{"expect[0].max", {1.0, 0.0}}}},
                                       {"jobs", 2},
                                       {"out", out}});
  const Cmd c = run_phui("sweep \"" + spec + "\" --quiet");
  EXPECT_EQ(c.exit_status, 1) << c.out;  // two runs fail their expectation
  EXPECT_NE(c.out.find("4 runs: 2 passed, 2 failed, 0 errors, 0 missing"), std::string::npos) << c.out;

  std::ifstream f(fs::path(out) / "aggregate.json");
  ASSERT_TRUE(f) << c.out;
  const json agg = json::parse(f);
  ASSERT_EQ(agg["rows"].size(), 4u);
  const uint64_t seeds[] = {3, 4, 3, 4};     // seeds fastest
  const double bounds[] = {1.0, 1.0, 0.0, 0.0};  // the parameter slowest
  for (int i = 0; i < 4; ++i) {
    const json& row = agg["rows"][static_cast<size_t>(i)];
    EXPECT_EQ(row["run"], i);
    EXPECT_EQ(row["seed"].get<uint64_t>(), seeds[i]);
    EXPECT_EQ(row["params"]["expect[0].max"].get<double>(), bounds[i]);
    EXPECT_EQ(row["exit_code"], bounds[i] > 0 ? 0 : 1);
    EXPECT_EQ(row["status"], bounds[i] > 0 ? "pass" : "fail");
    EXPECT_EQ(row["failed_expectations"].size(), bounds[i] > 0 ? 0u : 1u);
    // the metric is there and physical: a hover from rest at its set point stays within 5 cm
    const double err = row["metrics"]["uav.tracking.max_err_p_d_m"].get<double>();
    EXPECT_GT(err, 0.0);
    EXPECT_LT(err, 0.05);
    // the run directory: resolved input (no file references) and phui run's summary
    const fs::path run_dir = row["dir"].get<std::string>();
    EXPECT_TRUE(fs::exists(run_dir / "input.json"));
    EXPECT_TRUE(fs::exists(run_dir / "summary.json"));
    EXPECT_TRUE(fs::exists(run_dir / "log.txt"));
    std::ifstream in(run_dir / "input.json");
    const json input = json::parse(in);
    EXPECT_TRUE(input["vehicles"][0]["params"].is_object()) << "params must be inline, not a file reference";
    std::ifstream sm(run_dir / "summary.json");
    EXPECT_EQ(json::parse(sm)["seed"].get<uint64_t>(), seeds[i]);
  }
  // the bound does not change the physics: same seed, same telemetry
  EXPECT_EQ(agg["rows"][0]["telemetry_hash"], agg["rows"][2]["telemetry_hash"]);
  EXPECT_EQ(agg["rows"][1]["telemetry_hash"], agg["rows"][3]["telemetry_hash"]);
  // CSV: header + 4 rows, the parameter a column
  std::ifstream csv(fs::path(out) / "aggregate.csv");
  std::string header, line;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("run,status,seed,expect[0].max,failed_expectations,exit_code,wall_s,telemetry_hash", 0), 0u)
      << header;
  EXPECT_NE(header.find("uav.tracking.max_err_p_d_m"), std::string::npos);
  int rows = 0;
  while (std::getline(csv, line)) ++rows;
  EXPECT_EQ(rows, 4);
}

TEST_F(SweepCli, ListPrintsOneRunnableCommandPerRun) {
  const std::string out = (dir_ / "listed").string();
  const std::string spec = write_spec({{"scenario", "tiny.json"}, {"seeds", {{"from", 5}, {"to", 7}}}, {"out", out}});
  const Cmd c = run_phui("sweep \"" + spec + "\" --list");
  ASSERT_EQ(c.exit_status, 0) << c.out;
  std::istringstream lines(c.out);
  std::vector<std::string> cmds;
  for (std::string l; std::getline(lines, l);) cmds.push_back(l);
  ASSERT_EQ(cmds.size(), 3u) << c.out;
  EXPECT_NE(cmds[0].find(" run "), std::string::npos);
  EXPECT_NE(cmds[0].find("--seed 5"), std::string::npos);
  EXPECT_NE(cmds[2].find("--seed 7"), std::string::npos);
  // nothing has run yet; the inputs are prepared
  EXPECT_TRUE(fs::exists(fs::path(out) / "run-0001" / "input.json"));
  EXPECT_FALSE(fs::exists(fs::path(out) / "run-0001" / "summary.json"));
  // a scheduler runs one line; aggregating then sees 1 of 3
  ASSERT_EQ(std::system((cmds[1] + " > /dev/null 2>&1").c_str()), 0);
  const Cmd agg = run_phui("sweep \"" + spec + "\" --aggregate");
  EXPECT_EQ(agg.exit_status, 1) << agg.out;
  EXPECT_NE(agg.out.find("3 runs: 1 passed, 0 failed, 0 errors, 2 missing"), std::string::npos) << agg.out;
  // an array task (--run-index) runs its own run and leaves the finished ones alone
  const Cmd task = run_phui("sweep \"" + spec + "\" --run-index 2");
  EXPECT_EQ(task.exit_status, 0) << task.out;
  EXPECT_TRUE(fs::exists(fs::path(out) / "run-0001" / "summary.json")) << "run 1's result must survive task 2";
  const Cmd agg2 = run_phui("sweep \"" + spec + "\" --aggregate");
  EXPECT_NE(agg2.out.find("3 runs: 2 passed, 0 failed, 0 errors, 1 missing"), std::string::npos) << agg2.out;
  // without prepared directories a task refuses, naming the missing input and the fix
  const Cmd unprepared = run_phui("sweep \"" + spec + "\" --run-index 0 --out \"" + (dir_ / "fresh").string() + "\"");
  EXPECT_EQ(unprepared.exit_status, 2) << unprepared.out;
  EXPECT_NE(unprepared.out.find("input.json is missing"), std::string::npos) << unprepared.out;
  EXPECT_NE(unprepared.out.find("--list"), std::string::npos) << unprepared.out;
}

TEST_F(SweepCli, BadSpecsFailBeforeAnyRunNamingTheKey) {
  struct Case {
    json spec;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{{"scenario", "tiny.json"}, {"seedz", {1}}}, "seedz: unknown key"},
      {{{"scenario", "nope.json"}}, "scenario: no such file: nope.json"},
      {{{"scenario", "tiny.json"}, {"params", {{"vehicles[3].stack.mass_kg", {1.0}}}}},
       "vehicles has 1 entries (index 3)"},
      {{{"scenario", "tiny.json"}, {"params", {{"vehicles[0].stack.admittance.sigma_Npm", {0.1, -1}}}}},
       "run 1 (vehicles[0].stack.admittance.sigma_Npm=-1)"},
      {{{"scenario", "tiny.json"}, {"jobs", 0}}, "jobs: expected an integer in 1..1024, got 0"},
      {{{"scenario", "tiny.json"}, {"params", {{"duration_s", json::array()}}}}, "params.duration_s: expected a non-empty list"},
  };
  for (const Case& k : cases) {
    json spec = k.spec;
    spec["out"] = (dir_ / "bad").string();
    const Cmd c = run_phui("sweep \"" + write_spec(spec) + "\"");
    EXPECT_EQ(c.exit_status, 2) << spec.dump();
    EXPECT_NE(c.out.find(k.message), std::string::npos) << "expected \"" << k.message << "\" in: " << c.out;
    EXPECT_FALSE(fs::exists(dir_ / "bad" / "aggregate.json"));
  }
}

}  // namespace
