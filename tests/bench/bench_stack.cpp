// bench_stack: per-tick costs of the stack (Google Benchmark; reported, not asserted).
//
//   BM_SplitFast/N, BM_SplitCgalReduced/N, BM_SplitCgalPaper/N   wrench split (§5.2) with
//       N = 1…8 active sensors of the paper ring, cycling over a fixed set of realistic
//       inputs; counters: heap allocations and solver iterations per solve.
//   BM_StackStep/A   one full Stack::step (observer → split → admittance → tracker →
//       mixer, §5–6) at 500 Hz, replaying a recorded closed-loop flight of the ideal rigid
//       body (tests/vehicles/rigid_body_sim.hpp): A = 0 hover without contact, A = 1 a 2 N
//       push on s3 (button active, split and admittance working); counter: allocs/step.
//
// Every benchmark runs 5 repetitions and reports aggregates; after the run a summary table
// prints the median CPU times (robust on a shared machine; for this single-threaded code
// they equal wall-clock times on an idle one) and the ratio cgal/fast of this same run.
// To add a benchmark (e.g. a full Stack::step): write a BM_ function below, register it with
// `->Apply(phui_bench::standard)` (or your own settings), and it appears in the summary's
// "other benchmarks" list; count allocations with phui_bench::AllocationCounter.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "tests/vehicles/rigid_body_sim.hpp"
#include "vehicles/stack.hpp"
#include "vehicles/wrench_splitter.hpp"

// The test suite's counting replacement of the global operator new/delete (a pure counter
// forwarding to malloc). Replacement allocation functions must be defined in the binary
// itself, so the one shared implementation is compiled into this translation unit.
#include "tests/vehicles/alloc_counter.cpp"  // NOLINT(bugprone-suspicious-include)

namespace phui_bench {

using namespace phui;

// Counts heap allocations from construction to per_iteration().
class AllocationCounter {
 public:
  AllocationCounter() : start_(phui::test::allocation_count()) {}
  double per_iteration(const benchmark::State& state) const {
    const auto n = static_cast<double>(phui::test::allocation_count() - start_);
    return state.iterations() > 0 ? n / static_cast<double>(state.iterations()) : n;
  }

 private:
  std::uint64_t start_;
};

// Repetitions and aggregates shared by every benchmark of this binary (medians wanted).
void standard(benchmark::internal::Benchmark* b) {
  b->Repetitions(5)->ReportAggregatesOnly(true)->Unit(benchmark::kNanosecond);
}

// ---- wrench split ----

constexpr int kInputsPerN = 64;

// Realistic split inputs with n active sensors: hover-like attitude (tilt ≤ 15°, any yaw),
// a 1-3 N horizontal push plus a 0.3 N wind-like disturbance and small torques, a random
// subset of n sensors of the paper ring (a fixed seed: the same set every run).
const std::vector<SplitInput>& split_inputs(int n) {
  static std::map<int, std::vector<SplitInput>> cache;
  auto& set = cache[n];
  if (!set.empty()) return set;
  Rng rng(derive_seed(20170707, static_cast<uint64_t>(n)));
  for (int k = 0; k < kInputsPerN; ++k) {
    SplitInput in;
    const double tilt = 15.0 * kPi / 180.0;
    in.R_HB = R_HB_of(R_from_rpy(rng.uniform(-tilt, tilt), rng.uniform(-tilt, tilt), rng.uniform(-kPi, kPi)));
    const double push_dir = rng.uniform(-kPi, kPi), push_N = rng.uniform(1.0, 3.0);
    const Vec3 push(push_N * std::cos(push_dir), push_N * std::sin(push_dir), 0.0);
    const Vec3 wind(rng.normal(0.0, 0.3), rng.normal(0.0, 0.3), rng.normal(0.0, 0.1));
    // (head and tail: GCC 12 warns about the dead 4-wide AVX path of a 3-vector sum in <<)
    in.r.head<3>() = push + wind;
    const double tx = rng.normal(0.0, 0.05), ty = rng.normal(0.0, 0.05);
    in.r.tail<3>() = Vec3(tx, ty, rng.normal(0.0, 0.02));
    std::array<int, 8> order{0, 1, 2, 3, 4, 5, 6, 7};
    std::array<bool, 8> chosen{};
    for (int i = 0; i < n; ++i) {
      std::swap(order[i], order[i + rng.next_u64() % (8 - i)]);
      chosen[order[i]] = true;
    }
    for (int s = 0; s < 8; ++s) {
      if (chosen[s]) in.active[in.n_active++] = s;  // ascending
    }
    set.push_back(in);
  }
  return set;
}

void run_split(benchmark::State& state, SplitSolver solver, SplitFormulation formulation) {
  const int n = static_cast<int>(state.range(0));
  const RingParams ring = paper_ring();
  SplitterParams params;
  params.solver = solver;
  params.formulation = formulation;
  const std::vector<SplitInput>& inputs = split_inputs(n);
  double solver_iterations = 0.0;
  int failures = 0;
  size_t k = 0;
  const AllocationCounter allocations;
  for (auto _ : state) {
    const SplitResult res = split_wrench(ring, params, inputs[k]);
    benchmark::DoNotOptimize(res);
    solver_iterations += res.iterations;
    failures += res.status != SplitStatus::Ok;
    k = k + 1 == inputs.size() ? 0 : k + 1;
  }
  state.counters["allocs/solve"] = allocations.per_iteration(state);
  state.counters["iters/solve"] = solver_iterations / static_cast<double>(state.iterations());
  if (failures > 0) state.SkipWithError("split status not Ok");
}

void BM_SplitFast(benchmark::State& state) { run_split(state, SplitSolver::Fast, SplitFormulation::Reduced); }
void BM_SplitCgalReduced(benchmark::State& state) {
  run_split(state, SplitSolver::Cgal, SplitFormulation::Reduced);
}
void BM_SplitCgalPaper(benchmark::State& state) { run_split(state, SplitSolver::Cgal, SplitFormulation::Paper); }

// ---- full stack step ----

constexpr double kStackDt = 1.0 / 500.0;

// A recorded closed loop of the ideal rigid body under the stack, hovering at 1 m; with
// `push`, a 2 N horizontal force pushes along −N_3 through s3 from t = 1 s (button active):
// the stack sees a real residual, one active sensor, and the admittance reference moving.
const std::vector<Measurement>& recorded_flight(bool push) {
  static std::map<bool, std::vector<Measurement>> cache;
  auto& log = cache[push];
  if (!log.empty()) return log;
  const VehicleParams p = default_vehicle_params();
  phui::test::RigidBodySim sim(p, true);
  sim.p_W = Vec3(0, 0, 1);
  sim.set_hover_rotors();
  Stack stack(p);
  stack.reset(sim.measurement());
  stack.set_armed(true);
  const int s3 = 2;  // sensor s3 (0-based index)
  const Vec3 N3_B = p.ring.sensors[s3].normal_B;
  for (int k = 0; k < 2500; ++k) {
    const bool pressed = push && sim.t >= 1.0;
    sim.F_ext_W = pressed ? Vec3(2.0 * N3_B.x(), 2.0 * N3_B.y(), 0.0) : Vec3::Zero();
    Measurement m = sim.measurement();
    m.t_s = sim.t;
    m.n_sensors = static_cast<int>(p.ring.sensors.size());
    m.ring[s3].active = pressed;
    if (k >= 1000) log.push_back(m);  // steady state (after the push has started)
    sim.rotor_cmd = stack.step(m, kStackDt).rotor_speed_radps;
    for (int sub = 0; sub < 2; ++sub) sim.step(kStackDt / 2);
  }
  return log;
}

void BM_StackStep(benchmark::State& state) {
  const bool push = state.range(0) != 0;
  const std::vector<Measurement>& log = recorded_flight(push);
  const VehicleParams p = default_vehicle_params();
  Stack stack(p);
  stack.reset(log.front());
  stack.set_armed(true);
  size_t k = 0;
  int failures = 0;
  const AllocationCounter allocations;
  for (auto _ : state) {
    const Command& c = stack.step(log[k], kStackDt);
    benchmark::DoNotOptimize(c.rotor_speed_radps.data());
    failures += !std::isfinite(c.rotor_speed_radps[0]);
    k = k + 1 == log.size() ? 0 : k + 1;
  }
  state.counters["allocs/solve"] = allocations.per_iteration(state);
  if (push && stack.telemetry().split.n_active != 1) state.SkipWithError("s3 is not active in the replay");
  if (failures > 0) state.SkipWithError("non-finite rotor command");
}

BENCHMARK(BM_SplitFast)->DenseRange(1, 8)->Apply(standard)->MinTime(0.05);
BENCHMARK(BM_SplitCgalReduced)->DenseRange(1, 8)->Apply(standard)->MinTime(0.1);
BENCHMARK(BM_SplitCgalPaper)->DenseRange(1, 8)->Apply(standard)->MinTime(0.2);
BENCHMARK(BM_StackStep)->Arg(0)->Arg(1)->Apply(standard)->MinTime(0.1);

// ---- summary ----

// The console output plus a record of every median, for the table printed at the end.
class SummaryReporter : public benchmark::ConsoleReporter {
 public:
  // colours only on a terminal (the table is meant to be pasted into docs/performance.md)
  SummaryReporter() : ConsoleReporter(::isatty(::fileno(stdout)) ? OO_ColorTabular : OO_Tabular) {}

  struct Median {
    double cpu_ns = 0.0;   // what the table shows: robust on a shared machine
    double real_ns = 0.0;  // wall clock (the same on an idle machine: one thread)
    double allocs = -1.0;
  };

  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& run : runs) {
      if (run.run_type != Run::RT_Aggregate || run.aggregate_name != "median" || run.error_occurred) continue;
      Median m;
      m.cpu_ns = run.GetAdjustedCPUTime() * to_ns(run.time_unit);
      m.real_ns = run.GetAdjustedRealTime() * to_ns(run.time_unit);
      if (auto it = run.counters.find("allocs/solve"); it != run.counters.end()) m.allocs = it->second.value;
      medians_[run.run_name.function_name][run.run_name.args] = m;
      order_.push_back({run.run_name.function_name, run.run_name.args});
    }
  }

  void print_summary() const {
    std::printf("\nsplit per solve, paper ring, N active sensors: median CPU time of 5 repetitions\n");
    std::printf("%2s  %14s  %18s  %17s  %17s  %11s\n", "N", "fast [ns]", "cgal reduced [ns]",
                "cgal paper [ns]", "cgal reduced/fast", "fast allocs");
    for (int n = 1; n <= 8; ++n) {
      const std::string arg = std::to_string(n);
      const Median* fast = find("BM_SplitFast", arg);
      const Median* reduced = find("BM_SplitCgalReduced", arg);
      const Median* paper = find("BM_SplitCgalPaper", arg);
      if (!fast && !reduced && !paper) continue;
      std::printf("%2d  %14s  %18s  %17s  %17s  %11s\n", n, num(fast, "%.0f").c_str(), num(reduced, "%.0f").c_str(),
                  num(paper, "%.0f").c_str(),
                  fast && reduced ? fmt("%.0fx", reduced->cpu_ns / fast->cpu_ns).c_str() : "-",
                  fast && fast->allocs >= 0 ? fmt("%.2f", fast->allocs).c_str() : "-");
    }
    bool header = false;
    for (const auto& [family, arg] : order_) {
      if (family.rfind("BM_Split", 0) == 0) continue;
      if (!header) std::printf("\nother benchmarks (median)\n"), header = true;
      const Median* m = find(family, arg);
      std::printf("  %-40s %12.0f ns CPU %12.0f ns wall%s\n", (family + (arg.empty() ? "" : "/" + arg)).c_str(),
                  m->cpu_ns, m->real_ns,
                  m->allocs >= 0 ? fmt("   allocs %.2f", m->allocs).c_str() : "");
    }
  }

 private:
  static double to_ns(benchmark::TimeUnit u) {
    switch (u) {
      case benchmark::kNanosecond: return 1.0;
      case benchmark::kMicrosecond: return 1e3;
      case benchmark::kMillisecond: return 1e6;
      case benchmark::kSecond: return 1e9;
    }
    return 1.0;
  }
  static std::string fmt(const char* f, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, v);
    return buf;
  }
  static std::string num(const Median* m, const char* f) { return m ? fmt(f, m->cpu_ns) : "-"; }
  const Median* find(const std::string& family, const std::string& arg) const {
    auto f = medians_.find(family);
    if (f == medians_.end()) return nullptr;
    auto a = f->second.find(arg);
    return a == f->second.end() ? nullptr : &a->second;
  }

  std::map<std::string, std::map<std::string, Median>> medians_;
  std::vector<std::pair<std::string, std::string>> order_;
};

}  // namespace phui_bench

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  phui_bench::SummaryReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_summary();
  benchmark::Shutdown();
  return 0;
}
