// VehicleParams <-> JSON (configs/vehicles/*.json), with validation in one place.
// (JSON text or object, base params) => (VehicleParams | "<source>: <key.path>: <expected>, got <x>")
//
// The schema is written once, in visit_vehicle() and its helpers below, as a list of
// `v.field("key", p.member, range)` calls. Three visitors walk it:
//   Reader  — JSON over a base struct: types, ranges, unknown keys (with a suggestion);
//   Writer  — struct to JSON, the full set;
//   Checker — the same ranges on a complete struct (validate_vehicle_params).
// So no key is read under one name and written under another, and a range is stated
// once for files, scenario overrides and the server's live set_params alike. Checks that
// span several keys (ω_min < ω_max, the rotors can lift the vehicle, geofence min < max...)
// live in check_consistency().
//
// Errors travel as a config_json::Error exception (vehicles/config_json.hpp, whose readers
// and messages the scenario loader shares) inside this file only; every public function
// catches it (and anything else) and returns a Result failure or an error string.
#include "vehicles/vehicle_params_json.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <set>
#include <string_view>
#include <utility>
#include <vector>

#include "vehicles/config_json.hpp"

namespace phui {
namespace {

using json = nlohmann::json;

// The errors, value readers and messages shared with the scenario loader.
using namespace config_json;

// ---- integers ------------------------------------------------------------------------------

struct IntRange {
  int lo;
  int hi;
};

void check_integer(double x, const std::string& path, const IntRange& r, const json* as_written = nullptr) {
  const std::string got_x = ", got " + (as_written ? describe(*as_written) : fmt_number(x));
  if (x < r.lo) fail(path, "expected >= " + std::to_string(r.lo) + got_x);
  if (x > r.hi) fail(path, "expected <= " + std::to_string(r.hi) + got_x);
}

int read_integer(const json& j, const std::string& path, const IntRange& r) {
  const double x = j.is_number() ? j.get<double>() : 0.5;  // 0.5: not an integer
  if (!std::isfinite(x) || x != std::floor(x)) fail(path, "expected an integer" + got(j));
  check_integer(x, path, r, &j);
  return static_cast<int>(x);
}

// ---- enums -------------------------------------------------------------------------------

template <class E, std::size_t N>
using EnumNames = std::array<EnumName<E>, N>;

constexpr EnumNames<RotorLayout, 2> kLayoutNames{{{RotorLayout::X, "x"}, {RotorLayout::Plus, "plus"}}};
constexpr EnumNames<SensorKind, 2> kSensorKindNames{
    {{SensorKind::PushButton, "push_button"}, {SensorKind::ForceSensor, "force_sensor"}}};
constexpr EnumNames<SplitSolver, 2> kSolverNames{{{SplitSolver::Fast, "fast"}, {SplitSolver::Cgal, "cgal"}}};
constexpr EnumNames<SplitFormulation, 2> kFormulationNames{
    {{SplitFormulation::Reduced, "reduced"}, {SplitFormulation::Paper, "paper"}}};
enum class RingPreset : uint8_t { Paper };  // read-only key ring.preset
constexpr EnumNames<RingPreset, 1> kRingPresetNames{{{RingPreset::Paper, "paper"}}};

// ---- vectors -------------------------------------------------------------------------------

enum class Shape { Vector, ScalarOrVector };  // ScalarOrVector: 5 means (5, 5, 5)
enum class Need { Optional, Required };

template <int N>
Eigen::Matrix<double, N, 1> read_vector(const json& j, const std::string& path, const Range& r, Shape shape) {
  return config_json::read_vector<N>(j, path, r, shape == Shape::ScalarOrVector);
}

// ---- the three visitors ------------------------------------------------------------------

class Reader;
template <class V, class S>
void visit_sensor(V& v, S& s);

// JSON over a base struct. Keys are looked up as the schema asks for them; whatever is
// left in an object afterwards is an unknown key.
class Reader {
 public:
  // Reads the object `j` at `path` with `body`, then rejects the keys body did not ask for.
  template <class F>
  void in_object(const json& j, std::string path, F&& body) {
    if (!j.is_object()) fail(path, "expected an object" + got(j));
    const json* saved_node = node_;
    std::string saved_path = std::exchange(path_, std::move(path));
    std::vector<std::string> saved_known = std::exchange(known_, {});
    node_ = &j;
    body();
    for (const auto& item : j.items())
      if (std::find(known_.begin(), known_.end(), item.key()) == known_.end())
        fail(at(item.key()), unknown_key_message(item.key(), known_));
    node_ = saved_node;
    path_ = std::move(saved_path);
    known_ = std::move(saved_known);
  }

  template <class F>
  void object(const char* key, F&& body) {
    if (const json* j = find(key)) in_object(*j, at(key), body);
  }
  void field(const char* key, double& out, const Range& r) {
    if (const json* j = find(key)) out = read_number(*j, at(key), r);
  }
  void field(const char* key, int& out, const IntRange& r) {
    if (const json* j = find(key)) out = read_integer(*j, at(key), r);
  }
  void field(const char* key, bool& out) {
    if (const json* j = find(key)) out = read_bool(*j, at(key));
  }
  void field(const char* key, std::string& out) {
    if (const json* j = find(key)) out = read_name(*j, at(key));
  }
  template <int N>
  void field(const char* key, Eigen::Matrix<double, N, 1>& out, const Range& r, Shape shape,
             Need need = Need::Optional) {
    if (const json* j = find(key, need)) out = read_vector<N>(*j, at(key), r, shape);
  }
  template <class E, std::size_t N>
  void field(const char* key, E& out, const EnumNames<E, N>& names) {
    if (const json* j = find(key)) out = read_enum(*j, at(key), names);
  }
  void direction(const char* key, Vec3& out, Need need) {
    if (const json* j = find(key, need)) out = read_direction(*j, at(key));
  }
  void sensors(RingParams& ring);

 private:
  const json* find(const char* key, Need need = Need::Optional) {
    known_.emplace_back(key);
    const auto it = node_->find(key);
    if (it != node_->end()) return &*it;
    if (need == Need::Required) fail_missing(*node_, path_, key);
    return nullptr;
  }
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const json* node_ = nullptr;
  std::string path_;
  std::vector<std::string> known_;  // keys the schema asked for in the current object
};

// Struct to JSON (always the full set: vectors as arrays, sensors listed explicitly).
class Writer {
 public:
  explicit Writer(json& out) : node_(&out) {}

  template <class F>
  void object(const char* key, F&& body) {
    (*node_)[key] = write_object(body);
  }
  void field(const char* key, double x, const Range&) { (*node_)[key] = x; }
  void field(const char* key, int x, const IntRange&) { (*node_)[key] = x; }
  void field(const char* key, bool x) { (*node_)[key] = x; }
  void field(const char* key, const std::string& s) { (*node_)[key] = s; }
  template <int N>
  void field(const char* key, const Eigen::Matrix<double, N, 1>& v, const Range&, Shape,
             Need = Need::Optional) {
    json a = json::array();
    for (int i = 0; i < N; ++i) a.push_back(v[i]);
    (*node_)[key] = std::move(a);
  }
  template <class E, std::size_t N>
  void field(const char* key, E e, const EnumNames<E, N>& names) {
    const EnumName<E>* n = find_enum(e, names);
    (*node_)[key] = n ? std::string(n->name) : std::string("?");
  }
  void direction(const char* key, const Vec3& v, Need need) { field(key, v, kAnyNumber, Shape::Vector, need); }
  void sensors(const RingParams& ring) {
    json list = json::array();
    for (const SensorParams& s : ring.sensors) list.push_back(write_object([&] { visit_sensor(*this, s); }));
    (*node_)["sensors"] = std::move(list);
  }

 private:
  template <class F>
  json write_object(F&& body) {
    json sub = json::object();
    json* saved = std::exchange(node_, &sub);
    body();
    node_ = saved;
    return sub;
  }
  json* node_;
};

// The schema's ranges on a complete struct.
class Checker {
 public:
  template <class F>
  void object(const char* key, F&& body) {
    std::string saved = std::exchange(path_, at(key));
    body();
    path_ = std::move(saved);
  }
  void field(const char* key, double x, const Range& r) { check_number(x, at(key), r); }
  void field(const char* key, int x, const IntRange& r) { check_integer(x, at(key), r); }
  void field(const char*, bool) {}
  void field(const char* key, const std::string& s) {
    if (s.empty()) fail(at(key), "expected a non-empty string, got \"\"");
  }
  template <int N>
  void field(const char* key, const Eigen::Matrix<double, N, 1>& v, const Range& r, Shape,
             Need = Need::Optional) {
    for (int i = 0; i < N; ++i) check_number(v[i], index_path(at(key), i), r);
  }
  template <class E, std::size_t N>
  void field(const char* key, E e, const EnumNames<E, N>& names) {
    if (!find_enum(e, names))
      fail(at(key), expected_one_of(names) + ", got value " + std::to_string(static_cast<int>(e)));
  }
  void direction(const char* key, const Vec3& v, Need need) {
    field(key, v, kAnyNumber, Shape::Vector, need);
    if (std::abs(v.norm() - 1.0) > 1e-9) fail(at(key), "expected a unit vector, got " + fmt_vector(v));
  }
  void sensors(const RingParams& ring) {
    const std::string list_path = at("sensors");
    check_sensor_count(ring.sensors.size(), list_path);
    for (std::size_t i = 0; i < ring.sensors.size(); ++i) {
      std::string saved = std::exchange(path_, index_path(list_path, i));
      visit_sensor(*this, ring.sensors[i]);
      path_ = std::move(saved);
    }
  }
  static void check_sensor_count(std::size_t n, const std::string& path) {
    if (n < 1 || n > static_cast<std::size_t>(kMaxSensors))
      fail(path, "expected 1 to " + std::to_string(kMaxSensors) + " sensors, got " + std::to_string(n));
  }

 private:
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  std::string path_;
};

// ---- the schema (once) ---------------------------------------------------------------------
// V is Reader, Writer or Checker; S/R/P the struct, const for Writer and Checker.
// Paper references: docs/vehicle-params.md.

constexpr IntRange kBitsRange{1, 16};

template <class V, class S>
void visit_sensor(V& v, S& s) {
  v.field("position_B_m", s.position_B_m, kAnyNumber, Shape::Vector, Need::Required);  // p_si, §4
  v.direction("normal_B", s.normal_B, Need::Required);                                 // N_i, eq. 14
  v.field("activation_N", s.activation_N, kPositive);                                  // F_sa_i, eq. 33
  v.field("kind", s.kind, kSensorKindNames);
  v.field("bits", s.bits, kBitsRange);
  v.field("quantum_N", s.quantum_N, kPositive);
  v.field("hysteresis_N", s.hysteresis_N, kNonNegative);
  v.field("debounce_s", s.debounce_s, kNonNegative);
}

template <class V, class R>
void visit_ring(V& v, R& ring) {
  v.sensors(ring);  // first: the Reader places preset sensors on the ring's (new) radius
  v.field("radius_m", ring.radius_m, kPositive);  // L, §4
  v.field("tube_radius_m", ring.tube_radius_m, kPositive);
  v.field("mass_kg", ring.mass_kg, kNonNegative);
  v.field("readout_rate_Hz", ring.readout_rate_Hz, kPositive);
}

template <class V, class P>
void visit_vehicle(V& v, P& p) {
  v.field("name", p.name);
  v.field("mass_kg", p.mass_kg, kPositive);                                       // m, eq. 5
  v.field("inertia_diag_kgm2", p.inertia_diag_kgm2, kPositive, Shape::Vector);  // I_B, eq. 8
  v.field("gravity_mps2", p.gravity_mps2, kNonNegative);                          // g, eq. 5
  v.object("rotors", [&] {
    v.field("layout", p.layout, kLayoutNames);
    v.field("arm_length_m", p.arm_length_m, kPositive);
    v.field("k_f_N_per_radps2", p.k_f_N_per_radps2, kPositive);
    v.field("k_m_Nm_per_radps2", p.k_m_Nm_per_radps2, kPositive);
    v.field("motor_tau_s", p.motor_tau_s, kPositive);
    v.field("omega_min_radps", p.omega_min_radps, kPositive);
    v.field("omega_max_radps", p.omega_max_radps, kPositive);
  });
  v.object("ring", [&] { visit_ring(v, p.ring); });
  v.object("observer", [&] {  // §5.1
    v.field("K_I", p.observer.K_I, kPositive, Shape::ScalarOrVector);  // eq. 20, Remark 1
    v.field("use_measured_wrench", p.observer.use_measured_wrench);
  });
  v.object("splitter", [&] {  // §5.2
    v.field("w", p.splitter.w, kPositive);  // eq. 29
    v.field("solver", p.splitter.solver, kSolverNames);
    v.field("formulation", p.splitter.formulation, kFormulationNames);
    v.field("max_abs_residual", p.splitter.max_abs_residual, kPositive);
  });
  v.object("admittance", [&] {  // §6.1
    auto& a = p.admittance;
    v.field("mu_kg", a.mu_kg, kPositive, Shape::ScalarOrVector);             // μ, eq. 39
    v.field("delta_Nspm", a.delta_Nspm, kNonNegative, Shape::ScalarOrVector);  // δ, eq. 40
    v.field("sigma_Npm", a.sigma_Npm, kNonNegative, Shape::ScalarOrVector);    // σ, eq. 40
    v.field("t_f_s", a.t_f_s, kPositive);                                     // eq. 38
    v.field("max_speed_mps", a.max_speed_mps, kPositive);
    v.field("max_accel_mps2", a.max_accel_mps2, kPositive);
    v.field("max_offset_m", a.max_offset_m, kPositive);
    v.object("geofence", [&] {
      v.field("min_W_m", a.geofence.min_W_m, kAnyNumber, Shape::Vector);
      v.field("max_W_m", a.geofence.max_W_m, kAnyNumber, Shape::Vector);
    });
  });
  v.object("tracker", [&] {  // §6.2, gains of §9
    auto& t = p.tracker;
    v.field("K_p", t.K_p, kPositive, Shape::ScalarOrVector);  // eq. 41
    v.field("K_d", t.K_d, kPositive, Shape::ScalarOrVector);
    v.field("K_i", t.K_i, kNonNegative, Shape::ScalarOrVector);
    v.field("K_r", t.K_r, kPositive, Shape::ScalarOrVector);  // eq. 46
    v.field("K_w", t.K_w, kPositive, Shape::ScalarOrVector);
    v.field("K_ir", t.K_ir, kNonNegative, Shape::ScalarOrVector);
    v.field("max_position_error_m", t.max_position_error_m, kPositive);
    v.field("max_integral_m_s", t.max_integral_m_s, kPositive);
    v.field("max_integral_R_s", t.max_integral_R_s, kPositive);
    v.field("max_tilt_rad", t.max_tilt_rad, Range{0.0, kPi / 2.0, true, true});
    v.field("feedforward_force", t.feedforward_force);
    v.field("feedforward_torque", t.feedforward_torque);
  });
  v.field("control_rate_Hz", p.control_rate_Hz, closed(10.0, 10000.0));
}

// ring.sensors comes from one of three places:
//   "sensors": [...]   an explicit list (position_B_m and normal_B required in each);
//   "preset": "paper"  the paper's 8 buttons on radius_m (paper_ring());
//   neither            the base's sensors, unchanged.
// ring.activation_N sets activation_N of every sensor that does not give its own.
void Reader::sensors(RingParams& ring) {
  const json* preset = find("preset");
  const json* list = find("sensors");
  std::optional<double> activation_N;
  if (const json* j = find("activation_N")) activation_N = read_number(*j, at("activation_N"), kPositive);
  const json* radius = find("radius_m");  // read again by visit_ring; needed here first
  const double radius_m = radius ? read_number(*radius, at("radius_m"), kPositive) : ring.radius_m;

  if (preset && list) fail(at("preset"), "expected either \"preset\" or \"sensors\", not both");
  if (preset) {
    read_enum(*preset, at("preset"), kRingPresetNames);  // "paper" is the only preset
    ring.sensors = paper_ring(radius_m, activation_N.value_or(SensorParams{}.activation_N)).sensors;
  } else if (list) {
    const std::string list_path = at("sensors");
    if (!list->is_array()) fail(list_path, "expected an array of sensors" + got(*list));
    Checker::check_sensor_count(list->size(), list_path);
    std::vector<SensorParams> sensors(list->size());
    for (std::size_t i = 0; i < sensors.size(); ++i) {
      if (activation_N) sensors[i].activation_N = *activation_N;
      in_object((*list)[i], index_path(list_path, i), [&] { visit_sensor(*this, sensors[i]); });
    }
    ring.sensors = std::move(sensors);
  } else {
    if (radius_m != ring.radius_m)
      fail(at("radius_m"),
           "expected together with \"preset\" or \"sensors\" (a new radius moves the sensors), got " +
               fmt_number(radius_m));
    if (activation_N)
      for (SensorParams& s : ring.sensors) s.activation_N = *activation_N;
  }
}

// ---- checks across keys ------------------------------------------------------------------

void check_consistency(const VehicleParams& p) {
  const Vec3& I = p.inertia_diag_kgm2;
  if (I.x() + I.y() < I.z() || I.y() + I.z() < I.x() || I.z() + I.x() < I.y())
    fail("inertia_diag_kgm2",
         "expected principal moments of a rigid body (each <= the sum of the other two), got " + fmt_vector(I));

  // motors: 0 < ω_min < ω_max, full thrust lifts the vehicle, idle thrust lets it descend
  if (!(p.omega_min_radps < p.omega_max_radps))
    fail("rotors.omega_max_radps", "expected > omega_min_radps (" + fmt_number(p.omega_min_radps) +
                                       "), got " + fmt_number(p.omega_max_radps));
  const double weight_N = p.mass_kg * p.gravity_mps2;
  const double thrust_max_N = kNumRotors * p.k_f_N_per_radps2 * p.omega_max_radps * p.omega_max_radps;
  const double thrust_min_N = kNumRotors * p.k_f_N_per_radps2 * p.omega_min_radps * p.omega_min_radps;
  if (!(thrust_max_N > weight_N))
    fail("rotors.omega_max_radps", "expected a full thrust 4*k_f*omega_max^2 above the weight m*g = " +
                                       fmt_bound(weight_N) + " N, got " + fmt_bound(thrust_max_N) + " N");
  if (!(thrust_min_N < weight_N))
    fail("rotors.omega_min_radps", "expected an idle thrust 4*k_f*omega_min^2 below the weight m*g = " +
                                       fmt_bound(weight_N) + " N, got " + fmt_bound(thrust_min_N) + " N");
  const auto derived = rotor_layout(p.layout, p.arm_length_m);
  for (int i = 0; i < kNumRotors; ++i)
    if (p.rotors[i].position_B_m != derived[i].position_B_m || p.rotors[i].spin != derived[i].spin)
      fail("rotors", "expected the rotors of rotors.layout and rotors.arm_length_m (rotor_layout()), got rotor " +
                         std::to_string(i) + " at " + fmt_vector(p.rotors[i].position_B_m));

  const RingParams& ring = p.ring;
  if (!(ring.tube_radius_m < ring.radius_m))
    fail("ring.tube_radius_m", "expected < radius_m (" + fmt_number(ring.radius_m) + "), got " +
                                   fmt_number(ring.tube_radius_m));
  if (!(ring.mass_kg < p.mass_kg))
    fail("ring.mass_kg", "expected < mass_kg (" + fmt_number(p.mass_kg) + ", which includes the ring), got " +
                             fmt_number(ring.mass_kg));
  for (std::size_t i = 0; i < ring.sensors.size(); ++i) {
    const SensorParams& s = ring.sensors[i];
    if (s.kind != SensorKind::PushButton) continue;
    const std::string path = index_path("ring.sensors", i);
    if (s.bits != 1) fail(path + ".bits", "expected 1 for a push_button, got " + std::to_string(s.bits));
    if (!(s.hysteresis_N < s.activation_N))
      fail(path + ".hysteresis_N", "expected < activation_N (" + fmt_number(s.activation_N) +
                                       ", the release threshold is their difference), got " +
                                       fmt_number(s.hysteresis_N));
  }

  if (p.splitter.formulation == SplitFormulation::Paper && p.splitter.solver != SplitSolver::Cgal)
    fail("splitter.formulation", "expected \"reduced\" with solver \"fast\" (only \"cgal\" solves the "
                                 "paper's form), got \"paper\"");

  const Box3& box = p.admittance.geofence;
  for (int k = 0; k < 3; ++k)
    if (!(box.min_W_m[k] < box.max_W_m[k]))
      fail(index_path("admittance.geofence.max_W_m", k),
           "expected > min_W_m[" + std::to_string(k) + "] (" + fmt_number(box.min_W_m[k]) + "), got " +
               fmt_number(box.max_W_m[k]));
}

void check_vehicle(const VehicleParams& p) {
  Checker checker;
  visit_vehicle(checker, p);
  check_consistency(p);
}

// ---- JSON text ---------------------------------------------------------------------------

// 1-based line and column of the character at 0-based `index` (clamped to the text).
std::pair<std::size_t, std::size_t> line_column(const std::string& text, std::size_t index) {
  index = std::min(index, text.size());
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(text.begin(), text.begin() + index, '\n'));
  const std::size_t last_newline = index == 0 ? std::string::npos : text.rfind('\n', index - 1);
  const std::size_t column = last_newline == std::string::npos ? index + 1 : index - last_newline;
  return {line, column};
}

// nlohmann's message without its "[json.exception.parse_error.101] parse error at line 3,
// column 0: " prefix (its column count is unreliable), with unprintable bytes escaped.
std::string parse_error_detail(std::string_view what) {
  if (what.starts_with("[json.exception.")) {
    const std::size_t end = what.find("] ");
    if (end != std::string_view::npos) what.remove_prefix(end + 2);
  }
  if (what.starts_with("parse error")) {
    const std::size_t colon = what.find(": ");
    if (colon != std::string_view::npos) what.remove_prefix(colon + 2);
  }
  std::string out;
  for (const char c : what) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u < 0x7f) {
      out += c;
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02X", u);
      out += buf;
    }
  }
  return out;
}

// Tracks the key path while nlohmann parses, to reject duplicate keys (nlohmann silently
// keeps the last one: a copy-pasted key would override the first without a word).
class DuplicateKeyFinder {
 public:
  void on_event(json::parse_event_t event, const json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: begin_container(false); break;
      case json::parse_event_t::array_start: begin_container(true); break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end: frames_.pop_back(); break;
      case json::parse_event_t::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        if (!f.keys.insert(f.key).second) fail(path(), "duplicate key");
        break;
      }
      case json::parse_event_t::value: begin_value(); break;
    }
  }

 private:
  struct Frame {
    bool is_array = false;
    std::size_t index = 0;  // elements begun so far (arrays)
    std::string key;        // current key (objects)
    std::set<std::string> keys;
  };
  void begin_value() {
    if (!frames_.empty() && frames_.back().is_array) ++frames_.back().index;
  }
  void begin_container(bool is_array) {
    begin_value();
    frames_.emplace_back().is_array = is_array;
  }
  std::string path() const {
    std::string s;
    for (const Frame& f : frames_)
      s += f.is_array ? "[" + std::to_string(f.index - 1) + "]" : (s.empty() ? "" : ".") + f.key;
    return s;
  }
  std::vector<Frame> frames_;
};

constexpr std::uintmax_t kMaxConfigBytes = 16u << 20;  // a config is a few kB

}  // namespace

// ---- public API --------------------------------------------------------------------------

Result<nlohmann::json> parse_json_text(const std::string& text, const std::string& source) {
  using R = Result<json>;
  try {
    DuplicateKeyFinder duplicates;
    return json::parse(text, [&](int, json::parse_event_t event, json& parsed) {
      duplicates.on_event(event, parsed);
      return true;
    });
  } catch (const Error& e) {
    return R::failure(join_message(source, e));
  } catch (const json::parse_error& e) {
    // e.byte: 1-based index of the last character read (the offending one)
    const auto [line, column] = line_column(text, e.byte == 0 ? 0 : e.byte - 1);
    return R::failure(source + ":" + std::to_string(line) + ":" + std::to_string(column) +
                      ": invalid JSON: " + parse_error_detail(e.what()));
  } catch (const json::exception& e) {
    // e.g. out_of_range.406 "number overflow parsing '1e999'": locate the quoted token
    std::string where = source;
    const std::string_view what = e.what();
    const std::size_t open = what.find('\'');
    const std::size_t close = open == std::string_view::npos ? open : what.find('\'', open + 1);
    if (close != std::string_view::npos) {
      const std::size_t at = text.find(std::string(what.substr(open + 1, close - open - 1)));
      if (at != std::string::npos) {
        const auto [line, column] = line_column(text, at);
        where += ":" + std::to_string(line) + ":" + std::to_string(column);
      }
    }
    return R::failure(where + ": invalid JSON: " + parse_error_detail(what));
  } catch (const std::exception& e) {
    return R::failure(source + ": cannot parse: " + e.what());
  }
}

Result<nlohmann::json> read_json_file(const std::string& path) {
  using R = Result<json>;
  try {
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) return R::failure(path + ": cannot read: is a directory");
    errno = 0;
    std::ifstream in(path, std::ios::binary);
    if (!in) return R::failure(path + ": cannot open: " + (errno ? std::strerror(errno) : "unknown error"));
    const std::uintmax_t size = std::filesystem::file_size(path, ec);
    if (!ec && size > kMaxConfigBytes)
      return R::failure(path + ": cannot read: file too large (" + std::to_string(size) + " bytes)");
    std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
    if (in.bad()) return R::failure(path + ": cannot read: " + (errno ? std::strerror(errno) : "I/O error"));
    return parse_json_text(text, path);
  } catch (const std::exception& e) {
    return R::failure(path + ": cannot read: " + e.what());
  }
}

Result<VehicleParams> vehicle_params_from_json(const nlohmann::json& j, const std::string& source,
                                               const VehicleParams& base) {
  return read_or_fail(source, [&] {
    VehicleParams p = base;
    Reader reader;
    reader.in_object(j, "", [&] { visit_vehicle(reader, p); });
    p.rotors = rotor_layout(p.layout, p.arm_length_m);
    check_vehicle(p);
    return p;
  });
}

Result<VehicleParams> load_vehicle_params(const std::string& path) {
  Result<json> j = read_json_file(path);
  if (!j) return Result<VehicleParams>::failure(j.error());
  return vehicle_params_from_json(j.value(), path);
}

nlohmann::json vehicle_params_to_json(const VehicleParams& p) {
  json out = json::object();
  Writer writer(out);
  visit_vehicle(writer, p);
  return out;
}

std::string validate_vehicle_params(const VehicleParams& p) {
  try {
    check_vehicle(p);
    return "";
  } catch (const Error& e) {
    return join_message("", e);
  } catch (const std::exception& e) {
    return std::string("internal error: ") + e.what();
  }
}

}  // namespace phui
