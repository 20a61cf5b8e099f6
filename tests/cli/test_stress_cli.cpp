// `phui stress` end to end: the built binary, whose operator new counts every heap
// allocation (tools/phui/alloc_counter.cpp) on top of Bullet's allocator, steps a crowded
// world (vehicles bumping, avatars pushing rings) on one and on two threads. Asserted: no
// heap allocation from the first step of the loop to the last — the World reserves what
// its passes need when objects are added, not lazily in a step — and the run really had
// contacts and button presses (else the contact paths would not have been exercised); the
// telemetry hash is the same on both thread counts. --memory-map writes a parseable map of
// every vehicle's objects (for tools/pages_per_step.py --by-object). --compare-bare adds
// rounds against bare Bullet stepping the same bodies after the run, without changing what
// the run reported.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "tests/cli/run_phui.hpp"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using phui_cli_test::Cmd;
using phui_cli_test::run_phui;

json stress_summary(int threads) {
  const fs::path out = fs::temp_directory_path() /
                       ("phui_stress_test_" + std::to_string(::getpid()) + "_" + std::to_string(threads) + ".json");
  const Cmd c = run_phui("stress -n 100 -m 20 --duration 5 --seed 3 --threads " + std::to_string(threads) +
                         " --quiet --out \"" + out.string() + "\"");
  EXPECT_EQ(c.exit_status, 0) << c.out;
  std::ifstream f(out);
  json j = json::parse(f, nullptr, false);
  fs::remove(out);
  return j;
}

TEST(StressCli, CrowdedWorldStepsWithoutAHeapAllocationOnOneAndTwoThreads) {
  std::string hash;
  for (int threads : {1, 2}) {
    const json s = stress_summary(threads);
    ASSERT_TRUE(s.is_object()) << threads << " threads: no summary";
    EXPECT_EQ(s["allocations"]["in_loop"].get<int64_t>(), 0) << threads << " threads";
    EXPECT_GT(s["counts"]["contacts_vehicle_vehicle"].get<int64_t>(), 0);
    EXPECT_GT(s["counts"]["contacts_avatar"].get<int64_t>(), 0);
    EXPECT_GT(s["counts"]["button_presses"].get<int64_t>(), 0);
    if (hash.empty()) {
      hash = s["telemetry_hash"].get<std::string>();
    } else {
      EXPECT_EQ(s["telemetry_hash"].get<std::string>(), hash);
    }
  }
}

TEST(StressCli, MemoryMapListsTheObjectsOfEveryVehicle) {
  const fs::path map = fs::temp_directory_path() / ("phui_stress_map_" + std::to_string(::getpid()) + ".txt");
  const Cmd c = run_phui("stress -n 3 --duration 0.01 --quiet --memory-map \"" + map.string() + "\"");
  EXPECT_EQ(c.exit_status, 0) << c.out;
  std::ifstream f(map);
  std::string line;
  ASSERT_TRUE(std::getline(f, line));
  EXPECT_EQ(line, "# vehicle object address bytes");
  std::map<int, int> objects;  // vehicle => objects listed
  int estimators = 0;
  while (std::getline(f, line)) {
    std::istringstream in(line);
    int vehicle = -1;
    std::string name, address;
    long long bytes = -1;
    ASSERT_TRUE(in >> vehicle >> name >> address >> bytes) << line;
    EXPECT_EQ(address.rfind("0x", 0), 0u) << line;
    EXPECT_GT(bytes, 0) << line;
    ++objects[vehicle];
    if (name == "estimator") ++estimators;
  }
  fs::remove(map);
  EXPECT_EQ(objects.size(), 3u);
  EXPECT_EQ(estimators, 3);
  for (const auto& [vehicle, n] : objects) EXPECT_GE(n, 10) << "vehicle " << vehicle;

  const Cmd bad = run_phui("stress -n 1 --duration 0.01 --quiet --memory-map /nonexistent-dir/map.txt");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.out.find("--memory-map /nonexistent-dir/map.txt: cannot write"), std::string::npos) << bad.out;
}

TEST(StressCli, AnOptionWhereAValueBelongsIsAnErrorNotAFileName) {
  // `--memory-map --quiet` once wrote a file named "--quiet" (CLI11 takes the next word as
  // the value) and ran without --quiet: now the run stops before it starts, naming both
  fs::remove("--quiet");
  for (const char* option : {"--memory-map", "--out", "--scenario"}) {
    const Cmd c = run_phui(std::string("stress -n 2 --duration 0.01 ") + option + " --quiet");
    EXPECT_EQ(c.exit_status, 2) << option << ": " << c.out;
    EXPECT_NE(c.out.find(std::string(option) + ": expected a value, got the option --quiet"), std::string::npos)
        << c.out;
    EXPECT_EQ(c.out.find("telemetry hash"), std::string::npos) << option << ": the run started";
    EXPECT_FALSE(fs::exists("--quiet")) << option;
  }
  // such a file is still reachable as ./--name
  const std::string dir = fs::temp_directory_path() / ("phui_stress_dashes_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const Cmd c = run_phui("stress -n 2 --duration 0.01 --quiet --out \"" + dir + "/--summary.json\"");
  EXPECT_EQ(c.exit_status, 0) << c.out;
  EXPECT_TRUE(fs::exists(dir + "/--summary.json"));
  fs::remove_all(dir);
}

TEST(StressCli, CompareBareMeasuresTheSameBodiesAfterTheRunWithoutChangingIt) {
  const std::string base = fs::temp_directory_path() / ("phui_stress_bare_" + std::to_string(::getpid()));
  auto summary = [&](const std::string& extra, const std::string& tag, std::string* text) {
    const std::string out = base + tag + ".json";
    const Cmd c = run_phui("stress -n 4 --duration 0.3 --seed 2 --quiet " + extra + " --out \"" + out + "\"");
    EXPECT_EQ(c.exit_status, 0) << c.out;
    if (text) *text = c.out;
    std::ifstream f(out);
    json j = json::parse(f, nullptr, false);
    fs::remove(out);
    return j;
  };
  std::string text;
  const json plain = summary("", "_plain", nullptr);
  const json with = summary("--compare-bare 3", "_bare", &text);
  ASSERT_TRUE(plain.is_object() && with.is_object());
  EXPECT_FALSE(plain.contains("vs_bare"));
  ASSERT_TRUE(with.contains("vs_bare")) << with.dump(1);
  // the run itself is the same: the comparison steps the world only after its summary
  EXPECT_EQ(with["telemetry_hash"], plain["telemetry_hash"]);
  EXPECT_EQ(with["world_hash"], plain["world_hash"]);
  EXPECT_EQ(with["steps"], plain["steps"]);
  const json& b = with["vs_bare"];
  EXPECT_EQ(b["rounds"].get<int>(), 3);
  EXPECT_EQ(b["steps_per_round"].get<int>(), 50000 / 4);  // max(100, 50 000 / N) per side
  EXPECT_GT(b["ours_cpu_us_per_vehicle_step"].get<double>(), 0.0);
  EXPECT_GT(b["bare_cpu_us_per_vehicle_step"].get<double>(), 0.0);
  EXPECT_LE(b["ratio_min"].get<double>(), b["ratio_median"].get<double>());
  EXPECT_LE(b["ratio_median"].get<double>(), b["ratio_max"].get<double>());
  // the bare bodies are the stress world's vehicles at hover thrust: after 3 × 12 501 steps
  // (37.5 s) they still hold the grid's altitude (1.5 m) — the same bodies, really hovering
  EXPECT_NEAR(b["bare_mean_height_m"].get<double>(), 1.5, 0.02);
  EXPECT_NE(text.find("vs bare Bullet (the same bodies hovering; 3 rounds of 12500 steps"), std::string::npos) << text;

  const Cmd bad = run_phui("stress -n 1 --duration 0.01 --quiet --compare-bare 1001");
  EXPECT_EQ(bad.exit_status, 2);
  EXPECT_NE(bad.out.find("--compare-bare: must be in [0, 1000] rounds (got 1001)"), std::string::npos) << bad.out;
}

}  // namespace
