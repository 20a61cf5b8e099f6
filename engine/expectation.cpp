#include "engine/expectation.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace phui {

const char* to_string(WindowStat s) {
  switch (s) {
    case WindowStat::Mean: return "window_mean";
    case WindowStat::Min: return "window_min";
    case WindowStat::Max: return "window_max";
    case WindowStat::Rms: return "window_rms";
    case WindowStat::MaxAbs: return "window_max_abs";
  }
  return "window_?";
}

std::string fmt_metric(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", x);
  return buf;
}

std::string Expectation::describe_metric() const {
  if (!windowed) return metric;
  std::string s = std::string(to_string(stat)) + "(" + signal + ", " + fmt_metric(from_s) + "..";
  s += std::isinf(to_s) ? "end" : fmt_metric(to_s);
  return s + " s)";
}

std::string Expectation::describe_bound() const {
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (has_min && has_max) return "within [" + fmt_metric(min) + ", " + fmt_metric(max) + "]";
  if (has_max) return "<= " + fmt_metric(max);
  if (has_min) return ">= " + fmt_metric(min);
  return "any value";
}

ExpectationResult judge(const Expectation& e, const std::string& vehicle, double value, std::string reason) {
  ExpectationResult r;
  r.expectation = &e;
  r.vehicle = vehicle;
  r.value = value;
  r.reason = std::move(reason);
  if (std::isnan(value)) {
    r.pass = false;
    r.margin = -std::numeric_limits<double>::infinity();
    if (r.reason.empty()) r.reason = "no value";
    return r;
  }
  constexpr double kInf = std::numeric_limits<double>::infinity();
  if (std::isinf(value)) {
    // an infinite value (e.g. "never recovered") passes only a bound it cannot cross
    r.pass = value > 0 ? !std::isfinite(e.max) : !std::isfinite(e.min);
    r.margin = r.pass ? kInf : -kInf;
    return r;
  }
  // room left to each finite bound (negative: violated by that much)
  double margin = kInf;
  if (std::isfinite(e.min)) margin = std::min(margin, value - e.min);
  if (std::isfinite(e.max)) margin = std::min(margin, e.max - value);
  r.margin = margin;
  r.pass = margin >= 0.0;
  return r;
}

std::string ExpectationResult::line() const {
  const Expectation& e = *expectation;
  std::string s = pass ? "PASS " : "FAIL ";
  s += vehicle.empty() ? std::string("(world)") : vehicle;
  s += ": " + e.describe_metric() + " = " + fmt_metric(value) + ", expected " + e.describe_bound();
  if (!reason.empty()) {
    s += " (" + reason + ")";
  } else if (std::isfinite(margin)) {
    s += pass ? " (margin " + fmt_metric(margin) + ")" : " (off by " + fmt_metric(-margin) + ")";
  } else if (!pass) {
    s += " (off by inf)";
  }
  return s;
}

}  // namespace phui
