// `phui run` end to end: the built binary runs a short scenario (a hover under a known
// force, so the expectations have a physical answer), writes the run directory, and its
// exit status follows the contract: 0 all expectations pass, 1 one fails (with a line
// saying which and by how much), 2 a malformed scenario (with the loader's message).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct RunOutput {
  int exit_status = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};

fs::path scratch(const std::string& test) {
  const fs::path dir = fs::path(PHUI_BINARY_DIR) / "test-scratch" / "run_cli" / test;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

RunOutput phui_run(const fs::path& dir, const std::string& args) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const std::string command = std::string("\"") + PHUI_BINARY_DIR + "/phui\" run " + args + " > \"" +
                              out.string() + "\" 2> \"" + err.string() + "\" < /dev/null";
  const int status = std::system(command.c_str());
  RunOutput r;
  r.exit_status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

// 3 s of hover with F = (0, 1, 0) N in H from 1 s on, exact sensors: the residual reaches
// 1 − e^(−K_I·2 s) = 99.995 % of it by the end (K_I = 5/s), all of it disturbance.
std::string scenario(const std::string& expect) {
  return R"({
    "description": "cli test",
    "duration_s": 3,
    "telemetry_rate_Hz": 50,
    "vehicles": [{"name": "uav", "sensors": {"mode": "truth"},
                  "disturbances": [{"type": "constant_wrench", "F_N": [0, 1, 0], "start_s": 1}]}],
    "expect": [)" + expect + "]}";
}

// "text" (built with += : GCC 12 flags `"\"" + s + "\""` with a false -Wrestrict)
std::string quote(const std::string& text) {
  std::string q;
  q += '"';
  q += text;
  q += '"';
  return q;
}

std::string write(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

TEST(RunCli, BinaryExists) {
  ASSERT_TRUE(fs::exists(fs::path(PHUI_BINARY_DIR) / "phui")) << "build the phui target first";
}

TEST(RunCli, PassingScenarioWritesTheRunDirectoryAndExitsZero) {
  const fs::path dir = scratch("pass");
  const std::string file = write(dir / "hover.json", scenario(R"(
      {"metric": "window_mean", "signal": "F_ext_H.y", "from_s": 2.5, "to_s": 3, "within": [0.98, 1.02]},
      {"metric": "window_max", "signal": "F_int_H.norm", "max": 0})"));
  const RunOutput r = phui_run(dir, quote(file) + " --out " + quote((dir / "run").string()));
  EXPECT_EQ(r.exit_status, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("PASS uav: window_mean(F_ext_H.y, 2.5..3 s) = "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("all 2 expectations passed"), std::string::npos) << r.out;
  // progress on a non-terminal: a line per 10 %, the last at 100 %
  EXPECT_NE(r.err.find("t =    3.00 / 3.00 s (100 %)"), std::string::npos) << r.err;

  // telemetry CSV: header, then 50 rows per second (first control tick, 0.02 .. 3 s)
  std::ifstream csv(dir / "run" / "telemetry_uav.csv");
  std::string header;
  std::getline(csv, header);
  EXPECT_EQ(header.rfind("t_s,p_W.x,p_W.y,p_W.z,", 0), 0u) << header;
  for (const char* column : {",button.s1,", ",F_ext_H.y,", ",F_int_H.x,", ",F_dis_H.y,", ",F_dis_true_H.y,", ",p_a_W.x,",
                             ",p_d_W.x,", ",err_p_d.norm,", ",rotor_cmd.1,", ",flags,"})
    EXPECT_NE(header.find(column), std::string::npos) << column;
  EXPECT_EQ(header.substr(header.rfind(',') + 1), "split.solve_time_us") << "the wall-clock column is last";
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 1 + 3 * 50);

  // summary.json: verdicts and the metrics of the vehicle
  std::ifstream sj(dir / "run" / "summary.json");
  const json summary = json::parse(sj);
  EXPECT_EQ(summary["passed"], true);
  EXPECT_EQ(summary["scenario"], "hover");
  ASSERT_EQ(summary["expectations"].size(), 2u);
  for (const auto& e : summary["expectations"])
    for (const char* key : {"vehicle", "metric", "expected", "value", "pass", "margin", "line"})
      EXPECT_TRUE(e.contains(key)) << key;
  const json& m = summary["vehicles"]["uav"]["metrics"];
  for (const char* key : {"rmse.F_ext_H.x", "rmse.tau_ext_B.z", "rmse.F_int_H.y", "rmse.F_dis_H.y",
                          "tracking.max_err_p_d_m", "contacts.count", "solver.fallbacks", "nonfinite_ticks"})
    EXPECT_TRUE(m.contains(key)) << key;
  EXPECT_EQ(m["contacts.count"], 0);
  EXPECT_TRUE(summary.contains("telemetry_hash"));
  // scenario.json and events.jsonl exist
  EXPECT_TRUE(fs::exists(dir / "run" / "scenario.json"));
  EXPECT_TRUE(fs::exists(dir / "run" / "events.jsonl"));
}

TEST(RunCli, ThreadsChangeNothingButTheSpeed) {
  // the multi-vehicle scenario (four vehicles bumping, four avatars pushing) with 1 and 2
  // threads: the same telemetry hash, the same CSV bytes; a bad count is refused. The 2-thread
  // run has --parallel-min 0: 8 bodies are below the default, at which every pass would run
  // on one thread
  const fs::path dir = scratch("threads");
  const std::string file = std::string(PHUI_SOURCE_DIR) + "/configs/scenarios/multi-uav.json";
  std::string hash[2], csv[2];
  for (int t = 1; t <= 2; ++t) {
    const fs::path out = dir / ("run" + std::to_string(t));
    const std::string parallel = t > 1 ? " --parallel-min 0" : "";
    const RunOutput r =
        phui_run(dir, quote(file) + " --quiet --threads " + std::to_string(t) + parallel + " --out " + quote(out.string()));
    ASSERT_EQ(r.exit_status, 0) << r.out << r.err;
    std::ifstream sj(out / "summary.json");
    hash[t - 1] = json::parse(sj)["telemetry_hash"].get<std::string>();
    // the CSV minus its last column (split.solve_time_us, wall clock)
    std::ifstream in(out / "telemetry_runner-w.csv");
    for (std::string line; std::getline(in, line);) csv[t - 1] += line.substr(0, line.rfind(',')) + "\n";
  }
  EXPECT_EQ(hash[0], hash[1]);
  EXPECT_GT(csv[0].size(), 10000u);
  EXPECT_EQ(csv[0], csv[1]);
  const RunOutput bad = phui_run(dir, quote(file) + " --threads 0");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.err.find("--threads"), std::string::npos) << bad.err;
  const RunOutput bad_min = phui_run(dir, quote(file) + " --parallel-min -1");
  EXPECT_EQ(bad_min.exit_status, 2);
  EXPECT_NE(bad_min.err.find("--parallel-min"), std::string::npos) << bad_min.err;
}

TEST(RunCli, FailingExpectationExitsOneWithALineSayingByHowMuch) {
  const fs::path dir = scratch("fail");
  // impossible: the residual settles at +1 N, not below 0.5 N
  const std::string file =
      write(dir / "impossible.json",
            scenario(R"({"metric": "window_mean", "signal": "F_ext_H.y", "from_s": 2.5, "to_s": 3, "max": 0.5})"));
  const RunOutput r = phui_run(dir, quote(file) + " --quiet");
  EXPECT_EQ(r.exit_status, 1) << r.out << r.err;
  const std::string prefix = "FAIL uav: window_mean(F_ext_H.y, 2.5..3 s) = ";
  const size_t at = r.out.find(prefix);
  ASSERT_NE(at, std::string::npos) << r.out;
  const std::string line = r.out.substr(at, r.out.find('\n', at) - at);
  // "... = 0.9996, expected <= 0.5 (off by 0.4996)": the value is the settled residual and
  // the excess is value − bound
  const size_t comma = line.find(", expected <= 0.5 (off by ");
  ASSERT_NE(comma, std::string::npos) << line;
  const double value = std::stod(line.substr(prefix.size(), comma - prefix.size()));
  const double off = std::stod(line.substr(comma + std::string(", expected <= 0.5 (off by ").size()));
  EXPECT_NEAR(value, 1.0, 0.02) << line;
  EXPECT_NEAR(off, value - 0.5, 1e-3) << line;
  EXPECT_EQ(line.back(), ')') << line;
  EXPECT_NE(r.err.find("1 of 1 expectations failed"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("PASS"), std::string::npos) << "--quiet prints failures only";
}

TEST(RunCli, MalformedScenarioExitsTwoWithTheLoadersMessage) {
  const fs::path dir = scratch("malformed");
  const std::string file = write(dir / "bad.json", R"({"duration_s": 3, "vehicles": [{"name": "uav"}],
      "avatars": [{"script": [{"t": 1, "action": "push_sensor", "vehicle": "uav", "sensor": 9}]}]})");
  const RunOutput r = phui_run(dir, quote(file));
  EXPECT_EQ(r.exit_status, 2);
  EXPECT_EQ(r.err, file + ": avatars[0].script[0].sensor: expected an integer in 1..8, got 9\n");
  EXPECT_TRUE(r.out.empty()) << r.out;
  // a missing file and bad usage are exit 2 as well
  EXPECT_EQ(phui_run(dir, quote((dir / "nope.json").string())).exit_status, 2);
  EXPECT_EQ(phui_run(dir, "").exit_status, 2);
}

}  // namespace
