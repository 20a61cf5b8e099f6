// What one dependent load costs on this machine, by how many distinct 4 KiB pages the loads
// spread over: a machine fact behind the World's per-vehicle cost at many vehicles
// (docs/performance.md §2, session 10).
//
// A World step touches ~115 cache lines on ~9 pages per vehicle (slot, snapshot, Bullet
// body, sensors, estimator, stack: separate objects, ~44 KiB per vehicle); bare Bullet ~33
// lines on < 1 page per body. Once the pages a step touches outnumber what the TLB maps,
// every vehicle's first touch of each of its pages pays for an address translation as well
// as for the line. These benchmarks separate the two costs:
//   BM_LoadsOnePerPage/P  P lines, one on each of P pages, visited in a random cycle
//   BM_LoadsPacked/P      the same number of lines packed contiguously (P / 64 pages)
//   BM_LoadsOnePerPageTHP/P  as OnePerPage, in memory madvised for 2 MiB huge pages (where
//                         a host maps its guests' memory in 4 KiB pages, this changes nothing)
//   BM_LoadsPacked/P for P up to 1M lines (64 MiB) as well: where the last-level cache ends
//                         (session 12: on this VM between 4 and 8 MiB, around the ~7.4 MB a
//                         World step touches at 1000 vehicles)
// All have the same lines in the caches; only the number of pages differs. The summary
// prints the extra cost per page and the first P where it is a page-table walk (≥ 10 ns):
// the TLB's reach. (Session 11 cut a third of the World's pages per vehicle-step and the
// time did not change: the page walks measured here are real, but they are not what limits
// the World; its cost follows the lines it touches. docs/performance.md §2, session 11.)
//   build/bench_memory
#include <benchmark/benchmark.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <memory>
#include <numeric>
#include <random>
#include <vector>

#include <sys/mman.h>

namespace phui {
namespace {

constexpr std::size_t kPage = 4096;
constexpr std::size_t kLine = 64;
constexpr std::size_t kHugePage = std::size_t{2} << 20;
constexpr int kLoadsPerIteration = 1 << 20;
// extra cost of a load on its own page that marks a page-table walk (a second-level TLB hit
// costs a few cycles, ~1-3 ns; a walk tens of cycles, more under virtualisation)
constexpr double kWalk_ns = 10.0;

struct FreeDeleter {
  void operator()(void* p) const { std::free(p); }
};

// (n lines, stride between line slots in bytes) => a buffer whose lines form one random
// cycle (each line holds the address of the next); the line within each slot is hashed so
// that one-per-page lines do not all fall into the same cache sets
class Chain {
 public:
  Chain(std::size_t n, std::size_t slot_bytes, bool huge_pages = false) {
    const std::size_t bytes = n * slot_bytes;
    const std::size_t align = huge_pages ? kHugePage : kPage;
    const std::size_t size = (bytes + align - 1) / align * align;
    mem_.reset(static_cast<char*>(std::aligned_alloc(align, size)));
    if (!mem_) return;  // ok() is false
    if (huge_pages) madvise(mem_.get(), size, MADV_HUGEPAGE);  // a hint: the kernel may decline
    std::memset(mem_.get(), 0, bytes);  // fault every page in before timing
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::mt19937_64 rng(1);  // the same cycle every run
    std::shuffle(order.begin(), order.end(), rng);
    auto line = [&](std::size_t i) -> char* {
      const std::size_t in_slot = slot_bytes / kLine;
      const std::size_t k = in_slot > 1 ? ((i * 2654435761u) >> 11) % in_slot : 0;
      return mem_.get() + i * slot_bytes + k * kLine;
    };
    for (std::size_t i = 0; i < n; ++i) {
      *reinterpret_cast<char**>(line(order[i])) = line(order[(i + 1) % n]);
    }
    start_ = line(order[0]);
  }

  bool ok() const { return mem_ != nullptr; }

  // (loads) => the cycle followed that many steps; the end, so the loads cannot be elided
  const char* follow(int loads) const {
    const char* p = start_;
    for (int i = 0; i < loads; ++i) p = *reinterpret_cast<const char* const*>(p);
    return p;
  }

 private:
  std::unique_ptr<char, FreeDeleter> mem_;
  const char* start_ = nullptr;
};

struct Row {
  double packed_ns = 0.0;
  double per_page_ns = 0.0;
  double per_page_thp_ns = 0.0;
};
std::map<int, Row>& table() {
  static std::map<int, Row> t;
  return t;
}

// (a chain) => timed following it; counter ns_per_load (reported in seconds per load)
void run(benchmark::State& state, const Chain& chain) {
  if (!chain.ok()) {
    state.SkipWithError("could not allocate the chain's memory");
    return;
  }
  benchmark::DoNotOptimize(chain.follow(kLoadsPerIteration));  // warm: caches and TLB
  for (auto _ : state) benchmark::DoNotOptimize(chain.follow(kLoadsPerIteration));
  const auto loads = static_cast<double>(state.iterations()) * kLoadsPerIteration;
  state.counters["ns_per_load"] =
      benchmark::Counter(loads, benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void BM_LoadsPacked(benchmark::State& state) {
  const int pages = static_cast<int>(state.range(0));
  const Chain chain(static_cast<std::size_t>(pages), kLine);
  run(state, chain);
}

void BM_LoadsOnePerPage(benchmark::State& state) {
  const int pages = static_cast<int>(state.range(0));
  const Chain chain(static_cast<std::size_t>(pages), kPage);
  run(state, chain);
}

// the same, in memory madvised for transparent huge pages (2 MiB): where the TLB maps those,
// the P lines need P / 512 entries, and the extra cost per page disappears
void BM_LoadsOnePerPageTHP(benchmark::State& state) {
  const int pages = static_cast<int>(state.range(0));
  const Chain chain(static_cast<std::size_t>(pages), kPage, true);
  run(state, chain);
}

// Reporter hook: the ns per load of each run goes into the table.
class TableReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      const auto it = r.counters.find("ns_per_load");
      if (it == r.counters.end()) continue;
      const std::string name = r.benchmark_name();
      const int pages = std::atoi(name.substr(name.find('/') + 1).c_str());
      const double ns = it->second.value * 1e9;  // the counter is seconds per load
      Row& row = table()[pages];
      if (name.rfind("BM_LoadsPacked/", 0) == 0) row.packed_ns = ns;
      if (name.rfind("BM_LoadsOnePerPage/", 0) == 0) row.per_page_ns = ns;
      if (name.rfind("BM_LoadsOnePerPageTHP/", 0) == 0) row.per_page_thp_ns = ns;
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

#define PHUI_PAGE_ARGS ->RangeMultiplier(2)->Range(256, 32768)->Arg(3072)->Arg(6144)->Arg(12288)->MinTime(0.2)
BENCHMARK(BM_LoadsPacked) PHUI_PAGE_ARGS;
BENCHMARK(BM_LoadsOnePerPage) PHUI_PAGE_ARGS;
BENCHMARK(BM_LoadsOnePerPageTHP) PHUI_PAGE_ARGS;
#undef PHUI_PAGE_ARGS
// packed only, beyond the L2 (one line per page would need P × 4 KiB): 4–64 MiB, where the
// last-level cache ends (the World's step touches ~7.4 MB at 1000 vehicles)
BENCHMARK(BM_LoadsPacked)->RangeMultiplier(2)->Range(65536, 1048576)->MinTime(0.2);

}  // namespace
}  // namespace phui

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  phui::TableReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  if (phui::table().empty()) return 0;
  std::printf("\nOne dependent load, P lines packed in a random cycle, by working set (where the caches end)\n");
  std::printf("%12s %10s %12s\n", "working set", "P", "packed ns");
  for (const auto& [lines, row] : phui::table()) {
    if (row.packed_ns <= 0.0) continue;
    const double kib = lines * 64.0 / 1024.0;
    if (kib < 1024.0) {
      std::printf("%8.0f KiB %10d %12.1f\n", kib, lines, row.packed_ns);
    } else {
      std::printf("%8.0f MiB %10d %12.1f\n", kib / 1024.0, lines, row.packed_ns);
    }
  }
  std::printf("\nOne dependent load, P lines in a random cycle: packed (P/64 pages) vs one line per 4 KiB page\n");
  std::printf("%8s %12s %16s %18s %20s\n", "P", "packed ns", "one/page ns", "extra per page ns", "one/page, THP ns");
  int walks_from = 0, rows = 0;
  for (const auto& [pages, row] : phui::table()) {
    if (row.packed_ns <= 0.0 || row.per_page_ns <= 0.0) continue;
    ++rows;
    const double extra = row.per_page_ns - row.packed_ns;
    std::printf("%8d %12.1f %16.1f %18.1f %20.1f\n", pages, row.packed_ns, row.per_page_ns, extra, row.per_page_thp_ns);
    if (walks_from == 0 && extra >= phui::kWalk_ns) walks_from = pages;
  }
  if (rows == 0) {
    std::printf("(no P with both BM_LoadsPacked and BM_LoadsOnePerPage: run them together)\n");
  } else if (walks_from > 0) {
    std::printf("from %d pages (%d MiB of 4 KiB pages) a page costs >= %.0f ns more than its line: the TLB no longer\n"
                "holds them and each first touch walks the page tables\n",
                walks_from, walks_from * 4 / 1024, phui::kWalk_ns);
  } else {
    std::printf("a page never cost %.0f ns more than its line in this range\n", phui::kWalk_ns);
  }
  return 0;
}
