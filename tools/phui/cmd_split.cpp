// phui split: the wrench split of paper §5.2 (PAPER-NOTES §2-4) offline, for re-analysing
// recorded residuals with other weights, thresholds or solvers.
// (JSON lines on stdin) => (one JSON line per non-empty input line on stdout; exit 0 if
//                           every line was good, 1 if any line had an error, 2 on bad usage)
//
//   echo '{"rpy":[0,0,0],"r":[2,-2,0,0,0,0],"active":[3]}' | phui split
//   phui split --solver cgal --formulation paper --w 20 < residuals.jsonl
//
// Input keys (per line):
//   rpy     [roll, pitch, yaw] rad, R_B^W = R_z(ψ)R_y(θ)R_x(φ) (eq. 2)      } exactly one
//   R       R_B^W: 9 numbers row-major or 3 rows of 3 (orthonormal to 1e-3;  } of the two
//           re-orthonormalised)
//   r       6 numbers: F̂_ext in H (N), τ̂_ext in B (N·m)   (eq. 24)
//   active  sensor numbers, 1-based as in the paper (any order, no repeats; [] = none)
//   levels  optional, one per active sensor: the level q of an m-bit force sensor
//           (required when an active sensor is a force sensor; ignored for push buttons)
//   w       optional disturbance weight (eq. 29)            default --w (50)
//   F_sa    optional activation threshold of every push button (N)   default --F-sa,
//           else the ring's own thresholds
//   ring    optional path to a vehicle config whose ring is used  default the paper's ring
// Output keys: line, status (ok | none_active | degenerate | solver_failure), F_dis_B,
// tau_dis_B, F_int_H (resultant), tau_int_B (resultant), interactions [{sensor, F_B, tau_B}],
// objective, iterations; "reason" when degenerate. A bad line gives
// {"line": n, "error": "line n: <key>: <problem>"} and the tool goes on with the next line.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"
#include "vehicles/vehicle_params_json.hpp"
#include "vehicles/wrench_splitter.hpp"

namespace phui::cli {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

// A line's problem, as "key: what is wrong".
struct LineError {
  std::string message;
};

// How far a given R may be from orthonormal before it is rejected rather than
// re-orthonormalised (values printed with 4 decimals are within this).
constexpr double kRotationInputTolerance = 1e-3;

std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// ---- typed readers: each throws LineError naming the key path ----

double read_number(const json& j, const std::string& path) {
  if (!j.is_number()) throw LineError{path + ": expected a number"};
  const double v = j.get<double>();
  if (!std::isfinite(v)) throw LineError{path + ": expected a finite number"};
  return v;
}

template <int N>
Eigen::Matrix<double, N, 1> read_vector(const json& j, const std::string& path) {
  if (!j.is_array() || j.size() != N) throw LineError{path + ": expected " + std::to_string(N) + " numbers"};
  Eigen::Matrix<double, N, 1> v;
  for (int i = 0; i < N; ++i) v[i] = read_number(j[i], path + "[" + std::to_string(i) + "]");
  return v;
}

long long read_integer(const json& j, const std::string& path, const char* what) {
  if (!j.is_number_integer()) throw LineError{path + ": expected " + std::string(what) + " (an integer)"};
  return j.get<long long>();
}

// R_B^W from 9 numbers row-major or 3 rows of 3, projected on SO(3) (nearest rotation)
Mat3 read_rotation(const json& j) {
  Mat3 R;
  if (j.is_array() && j.size() == 3 && j[0].is_array()) {
    for (int a = 0; a < 3; ++a) {
      const Vec3 row = read_vector<3>(j[a], "R[" + std::to_string(a) + "]");
      R.row(a) = row.transpose();
    }
  } else if (j.is_array() && j.size() == 9) {
    const auto v = read_vector<9>(j, "R");
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) R(a, b) = v[3 * a + b];
    }
  } else {
    throw LineError{"R: expected 9 numbers (row-major) or 3 rows of 3 numbers"};
  }
  const double orthogonality = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
  const double det = R.determinant();
  if (orthogonality > kRotationInputTolerance || std::abs(det - 1.0) > kRotationInputTolerance) {
    throw LineError{"R: not a rotation matrix (max |RᵀR - I| = " + fmt(orthogonality) + ", det = " + fmt(det) + ")"};
  }
  const Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  return svd.matrixU() * svd.matrixV().transpose();
}

ojson vec_json(const Vec3& v) { return ojson::array({v.x(), v.y(), v.z()}); }

// ---- one run: options and the ring configs loaded so far ----

struct Options {
  SplitSolver solver = SplitSolver::Fast;
  SplitFormulation formulation = SplitFormulation::Reduced;
  double w = 50.0;
  std::optional<double> F_sa;
};

class Splitter {
 public:
  explicit Splitter(Options options) : options_(options) {}

  // (line text) => output JSON line; `ok` false when the line had an error
  ojson process(const std::string& text, int line, bool& ok) {
    try {
      ojson out = split_line(text, line);
      ok = true;
      return out;
    } catch (const LineError& e) {
      ok = false;
      ojson out;
      out["line"] = line;
      out["error"] = "line " + std::to_string(line) + ": " + e.message;
      return out;
    }
  }

 private:
  const RingParams& ring_from(const json& obj) {
    if (!obj.contains("ring")) return paper_ring_;
    const json& j = obj["ring"];
    if (!j.is_string() || j.get<std::string>().empty()) throw LineError{"ring: expected a file path (string)"};
    const std::string path = j.get<std::string>();
    auto it = rings_.find(path);
    if (it == rings_.end()) {
      Result<VehicleParams> params = load_vehicle_params(path);
      RingOrError entry;
      if (params) {
        entry.ring = params.value().ring;
      } else {
        entry.error = params.error();
      }
      it = rings_.emplace(path, std::move(entry)).first;
    }
    if (!it->second.error.empty()) throw LineError{"ring: " + it->second.error};
    return it->second.ring;
  }

  ojson split_line(const std::string& text, int line) {
    json obj;
    try {
      obj = json::parse(text);
    } catch (const json::exception& e) {
      // parse_error: "[json.exception.parse_error.101] parse error at line 1, column 5: <what>";
      // out_of_range (e.g. 1e999): "[json.exception.out_of_range.406] number overflow …"
      std::string what = e.what();
      if (const size_t tag = what.find("] "); what.rfind("[json.exception.", 0) == 0 && tag != std::string::npos) {
        what = what.substr(tag + 2);
      }
      if (const size_t at = what.find("parse error at line 1, "); at == 0) what = what.substr(23);
      throw LineError{"not valid JSON (" + what + ")"};
    }
    if (!obj.is_object()) throw LineError{"expected a JSON object"};
    static const char* const kKeys[] = {"rpy", "R", "r", "active", "levels", "w", "F_sa", "ring"};
    for (const auto& item : obj.items()) {
      bool known = false;
      for (const char* k : kKeys) known = known || item.key() == k;
      if (!known) throw LineError{"unknown key '" + item.key() + "' (expected rpy or R, r, active, levels, w, F_sa, ring)"};
    }

    // attitude: R_B^H = R_z(ψ)ᵀ R_B^W
    Mat3 R_WB;
    if (obj.contains("rpy") && obj.contains("R")) throw LineError{"give either rpy or R, not both"};
    if (obj.contains("rpy")) {
      const Vec3 rpy = read_vector<3>(obj["rpy"], "rpy");
      R_WB = R_from_rpy(rpy[0], rpy[1], rpy[2]);
    } else if (obj.contains("R")) {
      R_WB = read_rotation(obj["R"]);
    } else {
      throw LineError{"missing key: rpy or R (the attitude R_B^W)"};
    }
    if (!obj.contains("r")) throw LineError{"missing key: r (6 numbers: F_ext in H, tau_ext in B)"};
    const Vec6 r = read_vector<6>(obj["r"], "r");

    SplitterParams params;
    params.solver = options_.solver;
    params.formulation = options_.formulation;
    params.w = options_.w;
    if (obj.contains("w")) {
      params.w = read_number(obj["w"], "w");
      if (!(params.w > 0.0)) throw LineError{"w: expected a number > 0"};
    }
    std::optional<double> F_sa = options_.F_sa;
    if (obj.contains("F_sa")) {
      F_sa = read_number(obj["F_sa"], "F_sa");
      if (*F_sa < 0.0) throw LineError{"F_sa: expected a number >= 0"};
    }

    RingParams ring = ring_from(obj);  // a copy: F_sa may change it
    const int n_ring = static_cast<int>(ring.sensors.size());
    if (F_sa) {
      for (SensorParams& s : ring.sensors) s.activation_N = *F_sa;
    }

    // active sensors (1-based) and their levels
    if (!obj.contains("active")) throw LineError{"missing key: active (sensor numbers, 1-based)"};
    const json& active = obj["active"];
    if (!active.is_array()) throw LineError{"active: expected an array of sensor numbers"};
    if (static_cast<int>(active.size()) > std::min(n_ring, kMaxSensors)) {
      throw LineError{"active: " + std::to_string(active.size()) + " sensors listed, the ring has " +
                      std::to_string(n_ring)};
    }
    const json* levels = obj.contains("levels") ? &obj["levels"] : nullptr;
    if (levels && (!levels->is_array() || levels->size() != active.size())) {
      throw LineError{"levels: expected " + std::to_string(active.size()) +
                      " integers (one per active sensor)"};
    }
    std::array<int, kMaxSensors> level_of{};  // by 0-based sensor index
    std::array<bool, kMaxSensors> listed{};
    for (size_t k = 0; k < active.size(); ++k) {
      const std::string path = "active[" + std::to_string(k) + "]";
      const long long s = read_integer(active[k], path, "a sensor number");
      if (s < 1 || s > n_ring) {
        throw LineError{path + ": sensor " + std::to_string(s) + " out of range 1.." + std::to_string(n_ring)};
      }
      const int idx = static_cast<int>(s - 1);
      if (listed[idx]) throw LineError{path + ": sensor " + std::to_string(s) + " listed twice"};
      listed[idx] = true;
      const SensorParams& sensor = ring.sensors[idx];
      if (sensor.kind == SensorKind::ForceSensor) {
        if (!levels) {
          throw LineError{"levels: required, sensor " + std::to_string(s) + " is a " + std::to_string(sensor.bits) +
                          "-bit force sensor"};
        }
        const std::string lpath = "levels[" + std::to_string(k) + "]";
        const long long q = read_integer((*levels)[k], lpath, "a level");
        const long long q_max = sensor.bits >= 1 && sensor.bits <= 30 ? (1LL << sensor.bits) - 1 : 0;
        if (q < 0 || q > q_max || q > 255) {
          throw LineError{lpath + ": level " + std::to_string(q) + " out of range 0.." + std::to_string(q_max) +
                          " of sensor " + std::to_string(s) + " (" + std::to_string(sensor.bits) + "-bit)"};
        }
        level_of[idx] = static_cast<int>(q);
      } else if (levels) {
        read_integer((*levels)[k], "levels[" + std::to_string(k) + "]", "a level");  // checked, unused
      }
    }

    SplitInput in;
    in.r = r;
    in.R_HB = R_HB_of(R_WB);
    for (int idx = 0; idx < n_ring; ++idx) {  // ascending, as split_wrench wants
      if (!listed[idx]) continue;
      in.active[in.n_active] = idx;
      in.level[in.n_active] = static_cast<uint8_t>(level_of[idx]);
      ++in.n_active;
    }

    const SplitResult res = split_wrench(ring, params, in);
    ojson out;
    out["line"] = line;
    out["status"] = to_string(res.status);
    if (res.status == SplitStatus::Degenerate) {
      SplitProblem problem;
      out["reason"] = build_split_problem(ring, params, in, problem).reason;
    }
    out["F_dis_B"] = vec_json(res.F_dis_B);
    out["tau_dis_B"] = vec_json(res.tau_dis_B);
    out["F_int_H"] = vec_json(res.F_int_H);
    out["tau_int_B"] = vec_json(res.tau_int_B);
    ojson interactions = ojson::array();
    for (int i = 0; i < res.n_active; ++i) {
      ojson e;
      e["sensor"] = res.sensor[i] + 1;
      e["F_B"] = vec_json(res.F_int_B[i]);
      e["tau_B"] = vec_json(Vec3(0.0, 0.0, res.tau_int_z_B[i]));
      interactions.push_back(std::move(e));
    }
    out["interactions"] = std::move(interactions);
    out["objective"] = res.objective;
    out["iterations"] = res.iterations;
    return out;
  }

  struct RingOrError {
    RingParams ring;
    std::string error;
  };

  Options options_;
  RingParams paper_ring_ = paper_ring();
  std::map<std::string, RingOrError> rings_;  // configs loaded so far, by path
};

int run(int argc, char** argv) {
  CLI::App app{"Split residual wrenches into disturbance and interaction (paper §5.2): JSON lines on stdin, "
               "one JSON line per input on stdout.",
               "phui split"};
  app.footer(
      "Input line keys: rpy [roll, pitch, yaw] rad or R (R_B^W, 9 numbers row-major or 3x3); r (6: F_ext in H,\n"
      "tau_ext in B); active (1-based sensor numbers); optional levels (one per active sensor, force sensors),\n"
      "w, F_sa, ring (vehicle config path). Output: line, status, F_dis_B, tau_dis_B, F_int_H, tau_int_B,\n"
      "interactions [{sensor, F_B, tau_B}], objective, iterations; or {line, error}. Exit 1 if any line failed.");
  std::string solver = "fast", formulation = "reduced";
  Options options;
  double F_sa = -1.0;
  app.add_option("--solver", solver, "fast (dedicated active-set solver) or cgal (CGAL exact QP)")
      ->check(CLI::IsMember({"fast", "cgal"}))
      ->capture_default_str();
  app.add_option("--formulation", formulation,
                 "reduced (2N variables, PAPER-NOTES §4) or paper (6(N+1) variables, eq. 36-37; cgal only)")
      ->check(CLI::IsMember({"reduced", "paper"}))
      ->capture_default_str();
  app.add_option("--w", options.w, "disturbance weight w of eq. 29 (a line's \"w\" overrides it)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  app.add_option("--F-sa", F_sa, "activation threshold of every push button, N (default: the ring's own)")
      ->check(CLI::NonNegativeNumber);
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;  // --help is not an error
  }
  if (!std::isfinite(options.w)) {
    std::fprintf(stderr, "phui split: --w: expected a finite number > 0\n");
    return 2;
  }
  options.solver = solver == "cgal" ? SplitSolver::Cgal : SplitSolver::Fast;
  options.formulation = formulation == "paper" ? SplitFormulation::Paper : SplitFormulation::Reduced;
  if (options.formulation == SplitFormulation::Paper && options.solver != SplitSolver::Cgal) {
    std::fprintf(stderr, "phui split: --formulation paper needs --solver cgal\n");
    return 2;
  }
  if (F_sa >= 0.0) {
    if (!std::isfinite(F_sa)) {
      std::fprintf(stderr, "phui split: --F-sa: expected a finite number >= 0\n");
      return 2;
    }
    options.F_sa = F_sa;
  }

  Splitter splitter(options);
  std::string text;
  int line = 0, failures = 0;
  while (std::getline(std::cin, text)) {
    ++line;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    if (text.find_first_not_of(" \t") == std::string::npos) continue;  // empty lines are skipped
    bool ok = false;
    const ojson out = splitter.process(text, line, ok);
    failures += !ok;
    std::cout << out.dump(-1, ' ', false, json::error_handler_t::replace) << '\n' << std::flush;
  }
  return failures ? 1 : 0;
}

const CliRegistration kRegistration{"split", "split residual wrenches into disturbance and interaction (§5.2)", run};

}  // namespace
}  // namespace phui::cli
