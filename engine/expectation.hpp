#pragma once
// Expectation: one metric threshold of a scenario's `expect` list (docs/scenarios.md),
// and its verdict after a run.
// (expectation, measured value) => (pass?, margin, "FAIL uav: ... (off by x)" line)
//
// Two kinds of metric:
//   summary  a named scalar of the run's summary (metrics.hpp: "rmse.F_ext_H.x",
//            "contacts.undetected", "pushes.max_recovery_s", ...);
//   window   a statistic (mean, min, max, rms, max_abs) of one telemetry signal
//            (telemetry_signals.hpp: "F_int_H.y", "err_p_d.norm", ...) over [from_s, to_s).
// A threshold is a lower bound, an upper bound, or both ("within").
#include <limits>
#include <string>
#include <vector>

namespace phui {

enum class WindowStat : unsigned char { Mean, Min, Max, Rms, MaxAbs };
const char* to_string(WindowStat s);  // "window_mean", ...

struct Expectation {
  std::string key_path;   // where it was written ("expect[3]"), for messages
  std::string vehicle;    // vehicle name; "" = every vehicle of the scenario
  bool windowed = false;  // window statistic (else a summary metric)
  std::string metric;     // summary metric name (windowed: "window_mean", ...)
  WindowStat stat = WindowStat::Mean;
  std::string signal;     // windowed: the telemetry signal
  double from_s = 0.0;    // windowed: [from_s, to_s) (half-open, like every time window), sim time
  double to_s = std::numeric_limits<double>::infinity();
  double min = -std::numeric_limits<double>::infinity();  // pass when min <= value <= max
  double max = std::numeric_limits<double>::infinity();
  std::string note;       // why (free text, e.g. the paper's section)

  // "window_mean(F_int_H.y, 26.5..30 s)" or "rmse.F_ext_H.x"
  std::string describe_metric() const;
  // "within [-2.3, -1.7]", "<= 0.139", ">= 0"
  std::string describe_bound() const;
};

struct ExpectationResult {
  const Expectation* expectation = nullptr;
  std::string vehicle;      // the vehicle it was evaluated for
  double value = 0.0;       // measured (NaN when the metric has no value, e.g. empty window)
  bool pass = false;
  // distance to the nearest bound: >= 0 inside (how much room was left), < 0 outside
  // (how far off); -inf when the value is NaN.
  double margin = 0.0;
  std::string reason;       // why there is no value (empty window, unknown vehicle, ...)

  // "PASS uav: rmse.F_ext_H.x = 0.0412, expected <= 0.139 (margin 0.0978)" /
  // "FAIL uav: window_mean(F_int_H.y, 26..30 s) = -1.52, expected within [-2.3, -1.7] (off by 0.18)"
  std::string line() const;
};

// (expectation, value) => verdict (NaN or ±inf values fail, with the reason filled in).
ExpectationResult judge(const Expectation& e, const std::string& vehicle, double value,
                        std::string reason = "");

// Compact number formatting shared by messages and tables (4 significant digits).
std::string fmt_metric(double x);

}  // namespace phui
