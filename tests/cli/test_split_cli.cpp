// `phui split` end to end: the built binary is run on files of JSON lines, and its output
// lines are checked against the §7 numbers (closed form, see test_wrench_splitter.cpp:
// a push along a sensor's normal gives f = w·(N·F)/(w + 1)) and against the error contract
// (bad line → error line naming the line number, the tool goes on, exit status 1).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "tests/cli/run_phui.hpp"

namespace {

using nlohmann::json;

struct SplitRun {
  int exit_status = -1;
  std::vector<json> lines;  // parsed output lines
  std::string raw;
};

// Writes `input` to a temporary file and runs `phui split <args> < file`.
SplitRun run_split(const std::string& input, const std::string& args = "") {
  static int counter = 0;
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("phui_split_test_" + std::to_string(::getpid()) + "_" +
                                      std::to_string(counter++) + ".jsonl");
  {
    std::ofstream out(file);
    out << input;
  }
  const phui_cli_test::Cmd c = phui_cli_test::run_phui("split " + args, "< \"" + file.string() + "\" 2>/dev/null");
  SplitRun run;
  run.raw = c.out;
  run.exit_status = c.exit_status;
  std::filesystem::remove(file);
  size_t start = 0;
  while (start < run.raw.size()) {
    const size_t end = run.raw.find('\n', start);
    const std::string line = run.raw.substr(start, end == std::string::npos ? std::string::npos : end - start);
    if (!line.empty()) run.lines.push_back(json::parse(line));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return run;
}

void expect_vec(const json& j, double x, double y, double z, double tol, const std::string& what) {
  ASSERT_TRUE(j.is_array() && j.size() == 3) << what << ": " << j.dump();
  EXPECT_NEAR(j[0].get<double>(), x, tol) << what;
  EXPECT_NEAR(j[1].get<double>(), y, tol) << what;
  EXPECT_NEAR(j[2].get<double>(), z, tol) << what;
}

constexpr double kW = 50.0;

TEST(SplitCli, BinaryExists) {
  ASSERT_TRUE(std::filesystem::exists(std::string(PHUI_BINARY_DIR) + "/phui")) << "build the phui target first";
}

TEST(SplitCli, Section7LinesGiveThePaperNumbers) {
  // F_ext = (2, −2, 0) N at hover; s3 (pushes along −Y) active, then s7 (along +Y)
  const SplitRun run = run_split(
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [3]}\n"
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [7]}\n");
  ASSERT_EQ(run.exit_status, 0) << run.raw;
  ASSERT_EQ(run.lines.size(), 2u) << run.raw;

  const json& s3 = run.lines[0];
  EXPECT_EQ(s3["line"], 1);
  EXPECT_EQ(s3["status"], "ok");
  const double f = kW * 2.0 / (kW + 1.0);  // 1.96 N, the w weighting keeps 0.04 N
  expect_vec(s3["F_int_H"], 0.0, -f, 0.0, 1e-12, "s3 F_int_H");
  expect_vec(s3["F_dis_B"], 2.0, -2.0 + f, 0.0, 1e-12, "s3 F_dis_B");
  ASSERT_EQ(s3["interactions"].size(), 1u);
  EXPECT_EQ(s3["interactions"][0]["sensor"], 3);
  expect_vec(s3["interactions"][0]["F_B"], 0.0, -f, 0.0, 1e-12, "s3 F_B");
  EXPECT_NEAR(s3["objective"].get<double>(), kW * (4.0 + (2.0 - f) * (2.0 - f)) + f * f, 1e-9);

  const json& s7 = run.lines[1];
  EXPECT_EQ(s7["line"], 2);
  // against the force: only the activation threshold F_sa = 0.5 N (paper ring default)
  expect_vec(s7["F_int_H"], 0.0, 0.5, 0.0, 1e-12, "s7 F_int_H");
  expect_vec(s7["F_dis_B"], 2.0, -2.5, 0.0, 1e-12, "s7 F_dis_B");
}

TEST(SplitCli, BadLinesGetNumberedErrorsAndTheToolGoesOn) {
  const SplitRun run = run_split(
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [3]}\n"   // 1 ok
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [3, 9]}\n"  // 2 range
      "\n"                                                                       // 3 skipped
      "this is not json\n"                                                       // 4
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0], \"active\": [3]}\n"        // 5 length
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 1e999], \"active\": [3]}\n" // 6 inf
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [2, 2]}\n"  // 7 duplicate
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0]}\n"                      // 8 missing
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [\"3\"]}\n" // 9 type
      "{\"R\": [1, 0, 0, 0, 1, 0, 0, 0, 2], \"r\": [0, 0, 0, 0, 0, 0], \"active\": []}\n"  // 10
      "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [7]}\n");  // 11 ok
  EXPECT_EQ(run.exit_status, 1);
  ASSERT_EQ(run.lines.size(), 10u) << run.raw;  // one output per non-empty input line

  struct Expected {
    int line;
    const char* error;  // nullptr: a result
  };
  const Expected expected[] = {
      {1, nullptr},
      {2, "line 2: active[1]: sensor 9 out of range 1..8"},
      {4, "line 4: not valid JSON"},
      {5, "line 5: r: expected 6 numbers"},
      {6, "line 6: not valid JSON (number overflow"},
      {7, "line 7: active[1]: sensor 2 listed twice"},
      {8, "line 8: missing key: active"},
      {9, "line 9: active[0]: expected a sensor number"},
      {10, "line 10: R: not a rotation matrix"},
      {11, nullptr},
  };
  for (size_t k = 0; k < run.lines.size(); ++k) {
    const json& out = run.lines[k];
    EXPECT_EQ(out["line"], expected[k].line) << out.dump();
    if (expected[k].error) {
      ASSERT_TRUE(out.contains("error")) << out.dump();
      EXPECT_EQ(out["error"].get<std::string>().rfind(expected[k].error, 0), 0u)
          << out["error"] << " should start with " << expected[k].error;
      EXPECT_FALSE(out.contains("status"));
    } else {
      EXPECT_EQ(out["status"], "ok") << out.dump();
    }
  }
  // the line after all the bad ones is still split correctly (s7 against the force)
  expect_vec(run.lines.back()["F_int_H"], 0.0, 0.5, 0.0, 1e-12, "line 11 F_int_H");
}

TEST(SplitCli, SolversWeightsAndThresholdsFromOptionsAndLines) {
  const std::string s3 = "{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [3]}\n";
  const double f50 = 2.0 * kW / (kW + 1.0);
  for (const char* args : {"--solver cgal", "--solver cgal --formulation paper"}) {
    const SplitRun run = run_split(s3, args);
    ASSERT_EQ(run.exit_status, 0) << args;
    ASSERT_EQ(run.lines.size(), 1u) << args;
    expect_vec(run.lines[0]["F_int_H"], 0.0, -f50, 0.0, 1e-12, args);
  }
  // w = 20 on the command line, and on the line (which wins)
  const double f20 = 2.0 * 20.0 / 21.0;
  expect_vec(run_split(s3, "--w 20").lines.at(0)["F_int_H"], 0.0, -f20, 0.0, 1e-12, "--w 20");
  const SplitRun per_line = run_split("{\"rpy\": [0, 0, 0], \"r\": [2, -2, 0, 0, 0, 0], \"active\": [3], \"w\": 20}\n",
                                 "--w 5");
  expect_vec(per_line.lines.at(0)["F_int_H"], 0.0, -f20, 0.0, 1e-12, "line w");
  // a threshold above the push holds the button at F_sa
  expect_vec(run_split(s3, "--F-sa 2.5").lines.at(0)["F_int_H"], 0.0, -2.5, 0.0, 1e-12, "--F-sa 2.5");
  // the paper form needs CGAL; a bad option is a usage error
  EXPECT_EQ(run_split(s3, "--formulation paper").exit_status, 2);
  EXPECT_EQ(run_split(s3, "--solver qp").exit_status, 2);
}

TEST(SplitCli, AttitudeAsRpyOrMatrixAndYawDoesNotMatter) {
  // r is given in H, so yaw alone changes nothing; R (flat or nested) equals rpy
  const double roll = 0.2, pitch = -0.1, yaw = 1.3;
  const double cr = std::cos(roll), sr = std::sin(roll), cp = std::cos(pitch), sp = std::sin(pitch);
  const double cy = std::cos(yaw), sy = std::sin(yaw);
  // R_B^W = R_z(yaw) R_y(pitch) R_x(roll)
  const double R[3][3] = {{cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr},
                          {sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr},
                          {-sp, cp * sr, cp * cr}};
  json flat = json::array(), nested = json::array();
  for (const auto& row : R) {
    nested.push_back(json::array({row[0], row[1], row[2]}));
    for (double v : row) flat.push_back(v);
  }
  const std::string rest = ", \"r\": [1.5, -2, 0.3, 0.05, -0.02, 0.01], \"active\": [2, 3]}\n";
  const SplitRun run = run_split("{\"rpy\": [0.2, -0.1, 1.3]" + rest + "{\"rpy\": [0.2, -0.1, 0]" + rest +
                            "{\"R\": " + flat.dump() + rest + "{\"R\": " + nested.dump() + rest);
  ASSERT_EQ(run.exit_status, 0) << run.raw;
  ASSERT_EQ(run.lines.size(), 4u);
  for (size_t k = 1; k < 4; ++k) {
    for (const char* key : {"F_dis_B", "tau_dis_B", "F_int_H"}) {
      for (int a = 0; a < 3; ++a) {
        EXPECT_NEAR(run.lines[k][key][a].get<double>(), run.lines[0][key][a].get<double>(), 1e-12)
            << key << " line " << k + 1;
      }
    }
  }
}

TEST(SplitCli, RingFromAVehicleConfigWithForceSensors) {
  // configs/vehicles/force-ring-4bit.json: 4-bit force sensors, Δ = 0.25 N. A 2 N push
  // along s3's normal: level 7 means f ∈ [1.75, 2.0] (the unconstrained 1.96 N fits),
  // level 3 means f ∈ [0.75, 1.0] (held at 1.0 N).
  const std::string ring = std::string(PHUI_SOURCE_DIR) + "/configs/vehicles/force-ring-4bit.json";
  const std::string base = "{\"rpy\": [0, 0, 0], \"r\": [0, -2, 0, 0, 0, 0], \"active\": [3], \"ring\": \"" + ring + "\"";
  const SplitRun run = run_split(base + ", \"levels\": [7]}\n" + base + ", \"levels\": [3]}\n" + base + "}\n" + base +
                            ", \"levels\": [16]}\n");
  EXPECT_EQ(run.exit_status, 1);
  ASSERT_EQ(run.lines.size(), 4u) << run.raw;
  ASSERT_EQ(run.lines[0]["status"], "ok") << run.lines[0].dump();
  expect_vec(run.lines[0]["F_int_H"], 0.0, -2.0 * kW / (kW + 1.0), 0.0, 1e-9, "level 7");
  expect_vec(run.lines[1]["F_int_H"], 0.0, -1.0, 0.0, 1e-9, "level 3");
  EXPECT_EQ(run.lines[2]["error"].get<std::string>().rfind("line 3: levels: required", 0), 0u) << run.lines[2];
  EXPECT_EQ(run.lines[3]["error"].get<std::string>().rfind("line 4: levels[0]: level 16 out of range 0..15", 0), 0u)
      << run.lines[3];
}

}  // namespace
