// Scenario <-> JSON (configs/scenarios/*.json; schema in docs/scenarios.md).
// (JSON, base folder) => (Scenario | "<source>: <key.path>: <expected ...>, got <x>")
//
// The reader walks the document with one Obj cursor per JSON object: each key the schema
// reads is registered, whatever is left over is an unknown key (with a "did you mean"
// suggestion). The value readers and their messages are the vehicle config loader's
// (vehicles/config_json.hpp: "expected a number, got ...", "unknown key (did you mean
// ...)"), so a user sees one style. Vehicle params
// (the `params` file, `stack` and `plant` overrides) go through vehicle_params_from_json
// itself, and its key path is appended to the scenario's.
//
// Errors travel as a config_json::Error exception inside this file only; the public functions
// catch it (and anything else) and return a Result failure.
#include "engine/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string_view>
#include <utility>

#include "engine/telemetry_signals.hpp"
#include "vehicles/config_json.hpp"
#include "vehicles/trajectory_generator.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui {

const ScenarioVehicle* Scenario::find_vehicle(const std::string& n) const {
  for (const ScenarioVehicle& v : vehicles)
    if (v.def.name == n) return &v;
  return nullptr;
}

namespace {

using json = nlohmann::json;
namespace fs = std::filesystem;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

// ---- the errors, value readers and messages shared with the vehicle loader --------------------

using namespace config_json;

Vec3 read_vec3(const json& j, const std::string& path, const Range& r) { return config_json::read_vector<3>(j, path, r); }

// "expected an integer in 1..8, got 9"
int64_t read_integer(const json& j, const std::string& path, int64_t lo, int64_t hi) {
  const std::string range = std::to_string(lo) + ".." + std::to_string(hi);
  if (!j.is_number()) fail(path, "expected an integer in " + range + got(j));
  const double x = j.get<double>();
  if (!std::isfinite(x) || x != std::floor(x) || x < static_cast<double>(lo) || x > static_cast<double>(hi))
    fail(path, "expected an integer in " + range + got(j));
  return j.is_number_unsigned() ? static_cast<int64_t>(j.get<uint64_t>()) : j.get<int64_t>();
}

std::string quoted_list(const std::vector<std::string>& names) {
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + ("\"" + names[i] + "\"");
  return s;
}

// "unknown metric \"x\" (did you mean \"y\"?)" / "(expected one of ...)" for long lists: a hint
std::string unknown_name_message(const char* what, const std::string& name, const std::vector<std::string>& known) {
  std::string msg = std::string("unknown ") + what + " \"" + name + "\"";
  if (const std::string* s = suggestion(name, known)) return msg + " (did you mean \"" + *s + "\"?)";
  return msg + " (see docs/scenarios.md for the list)";
}

// ---- enumerations --------------------------------------------------------------------------------

template <class E, size_t N>
std::string enum_name(E value, const EnumName<E> (&names)[N]) {
  const EnumName<E>* n = find_enum(value, names);
  return n ? std::string(n->name) : std::string("?");
}


constexpr EnumName<TrajectoryKind> kTrajectoryKinds[] = {{TrajectoryKind::Hover, "hover"},
                                                         {TrajectoryKind::Takeoff, "takeoff"},
                                                         {TrajectoryKind::Land, "land"},
                                                         {TrajectoryKind::Circle, "circle"},
                                                         {TrajectoryKind::Waypoints, "waypoints"}};
constexpr EnumName<SensorMode> kSensorModes[] = {{SensorMode::Truth, "truth"}, {SensorMode::Simulated, "simulated"}};
constexpr EnumName<ForceFrame> kForceFrames[] = {{ForceFrame::H, "H"}, {ForceFrame::W, "W"}};
constexpr EnumName<AvatarActionKind> kActionKinds[] = {
    {AvatarActionKind::PushSensor, "push_sensor"}, {AvatarActionKind::PushAngle, "push_angle"},
    {AvatarActionKind::PushPoint, "push_point"},   {AvatarActionKind::Impact, "impact"},
    {AvatarActionKind::Pull, "pull"},              {AvatarActionKind::Release, "release"},
    {AvatarActionKind::Retreat, "retreat"}};
enum class DisturbanceType { ConstantWrench, HangingWeight };
constexpr EnumName<DisturbanceType> kDisturbanceTypes[] = {{DisturbanceType::ConstantWrench, "constant_wrench"},
                                                           {DisturbanceType::HangingWeight, "hanging_weight"}};

// ---- the object cursor ---------------------------------------------------------------------------

class Obj {
 public:
  Obj(const json& j, std::string path) : j_(j), path_(std::move(path)) {
    if (!j.is_object()) fail(path_, "expected an object" + got(j));
  }

  const std::string& path() const { return path_; }
  std::string at(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  bool has(const char* key) const { return j_.contains(key); }

  // registers `key` as known; the value or nullptr
  const json* opt(const char* key) {
    known_.emplace_back(key);
    const auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  const json& req(const char* key) {
    if (const json* j = opt(key)) return *j;
    fail_missing(j_, path_, key);
  }
  // every key present must have been registered
  void done() const {
    for (const auto& item : j_.items())
      if (std::find(known_.begin(), known_.end(), item.key()) == known_.end())
        fail(at(item.key()), unknown_key_message(item.key(), known_));
  }

  void num(const char* key, double& out, const Range& r = kAnyNumber) {
    if (const json* j = opt(key)) out = read_number(*j, at(key), r);
  }
  void deg(const char* key, double& out_rad, const Range& r_deg = kAnyNumber) {
    if (const json* j = opt(key)) out_rad = read_number(*j, at(key), r_deg) * kDegToRad;
  }
  void integer(const char* key, int& out, int lo, int hi) {
    if (const json* j = opt(key)) out = static_cast<int>(read_integer(*j, at(key), lo, hi));
  }
  void boolean(const char* key, bool& out) {
    if (const json* j = opt(key)) out = read_bool(*j, at(key));
  }
  void str(const char* key, std::string& out) {
    if (const json* j = opt(key)) out = read_name(*j, at(key));
  }
  void vec3(const char* key, Vec3& out, const Range& r = kAnyNumber) {
    if (const json* j = opt(key)) out = read_vec3(*j, at(key), r);
  }
  // a number, or 3 numbers (per axis)
  void vec3_or_scalar(const char* key, Vec3& out, const Range& r) {
    if (const json* j = opt(key)) out = j->is_number() ? Vec3::Constant(read_number(*j, at(key), r)) : read_vec3(*j, at(key), r);
  }
  template <class E, size_t N>
  void enumeration(const char* key, E& out, const EnumName<E> (&names)[N]) {
    if (const json* j = opt(key)) out = read_enum(*j, at(key), names);
  }
  // a time that may be "inf" (or absent: keeps the default)
  void time_or_inf(const char* key, double& out, const Range& r) {
    const json* j = opt(key);
    if (!j) return;
    if (j->is_string() && j->get_ref<const std::string&>() == "inf") {
      out = kInf;
      return;
    }
    if (!j->is_number()) fail(at(key), "expected a number or \"inf\"" + got(*j));
    out = read_number(*j, at(key), r);
  }

 private:
  const json& j_;
  std::string path_;
  std::vector<std::string> known_;
};

const json& read_array(const json& j, const std::string& path) {
  if (!j.is_array()) fail(path, "expected an array" + got(j));
  return j;
}

// ---- vehicle params through the vehicle loader ---------------------------------------------------

// "mass_kg: expected > 0, got 0" from vehicle_params_from_json(..., source = "") becomes
// "<prefix>.mass_kg: expected > 0, got 0" (its first part is a key path when it has no blank)
[[noreturn]] void fail_nested(const std::string& prefix, const std::string& message) {
  const size_t colon = message.find(": ");
  const std::string first = message.substr(0, colon);
  if (colon != std::string::npos && first.find(' ') == std::string::npos && !first.empty())
    fail(prefix + (first.front() == '[' ? "" : ".") + first, message.substr(colon + 2));
  fail(prefix, message);
}

VehicleParams params_over(const json& j, const std::string& path, const VehicleParams& base) {
  if (!j.is_object()) fail(path, "expected an object" + got(j));
  Result<VehicleParams> r = vehicle_params_from_json(j, "", base);
  if (!r) fail_nested(path, r.error());
  return std::move(r).value();
}

// A relative params path: next to the scenario, then in every folder above it, then in the
// working directory. "" if nowhere.
std::string find_params_file(const std::string& written, const std::string& base_dir) {
  const fs::path p(written);
  std::error_code ec;
  if (p.is_absolute()) return fs::is_regular_file(p, ec) ? p.string() : "";
  if (!base_dir.empty()) {
    for (fs::path dir = fs::path(base_dir); ; dir = dir.parent_path()) {
      const fs::path candidate = dir / p;
      if (fs::is_regular_file(candidate, ec)) return candidate.lexically_normal().string();
      if (dir.empty() || dir == dir.parent_path()) break;
    }
    // relative base folders: also walk up from their absolute form
    const fs::path abs = fs::absolute(base_dir, ec);
    for (fs::path dir = abs; !ec; dir = dir.parent_path()) {
      if (fs::is_regular_file(dir / p, ec)) return (dir / p).lexically_normal().string();
      if (dir == dir.parent_path()) break;
    }
  }
  if (fs::is_regular_file(p, ec)) return p.lexically_normal().string();
  return "";
}

// ---- pieces ---------------------------------------------------------------------------------------

WindParams read_wind(Obj& o) {
  WindParams w;
  o.vec3("mean_W_mps", w.mean_W_mps, closed(-100.0, 100.0));
  o.num("wind_speed_at_6m_mps", w.wind_speed_at_6m_mps, closed(0.0, 100.0));
  o.num("altitude_m", w.altitude_m, closed(0.0, 304.8));
  o.num("min_altitude_m", w.min_altitude_m, left_open(0.0, 304.8));
  o.num("min_advection_speed_mps", w.min_advection_speed_mps, left_open(0.0, 100.0));
  if (const json* g = o.opt("gusts")) {
    const std::string gp = o.at("gusts");
    read_array(*g, gp);
    if (g->size() > static_cast<size_t>(kMaxGusts))
      fail(gp, "expected at most " + std::to_string(kMaxGusts) + " gusts, got " + std::to_string(g->size()));
    for (size_t i = 0; i < g->size(); ++i) {
      Obj go((*g)[i], index_path(gp, i));
      Gust gust;
      go.num("start_s", gust.start_s, kNonNegative);
      go.num("duration_s", gust.duration_s, kPositive);
      go.vec3("amplitude_W_mps", gust.amplitude_W_mps, closed(-100.0, 100.0));
      go.boolean("hold", gust.hold);
      go.done();
      w.gusts.push_back(gust);
    }
  }
  o.done();
  if (std::string e = validate_wind_params(w); !e.empty()) fail(o.path(), e);
  return w;
}

json wind_to_json(const WindParams& w) {
  json gusts = json::array();
  for (const Gust& g : w.gusts)
    gusts.push_back({{"start_s", g.start_s},
                     {"duration_s", g.duration_s},
                     {"amplitude_W_mps", {g.amplitude_W_mps.x(), g.amplitude_W_mps.y(), g.amplitude_W_mps.z()}},
                     {"hold", g.hold}});
  return {{"mean_W_mps", {w.mean_W_mps.x(), w.mean_W_mps.y(), w.mean_W_mps.z()}},
          {"wind_speed_at_6m_mps", w.wind_speed_at_6m_mps},
          {"altitude_m", w.altitude_m},
          {"min_altitude_m", w.min_altitude_m},
          {"min_advection_speed_mps", w.min_advection_speed_mps},
          {"gusts", gusts}};
}

json vec_json(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

// a time written as a number, or "inf"
json time_json(double t) { return std::isinf(t) ? json("inf") : json(t); }

WorldDef read_world(Obj& o) {
  WorldDef w;
  o.num("physics_dt_s", w.physics_dt_s, left_open(0.0, 0.05));
  double g = -w.gravity_W_mps2.z();
  o.num("gravity_mps2", g, closed(0.0, 100.0));
  w.gravity_W_mps2 = Vec3(0.0, 0.0, -g);
  o.boolean("ground", w.ground);
  o.num("ground_friction", w.ground_friction, closed(0.0, 10.0));
  if (const json* s = o.opt("seed")) {
    if (!s->is_number_unsigned() && !(s->is_number_integer() && s->get<int64_t>() >= 0))
      fail(o.at("seed"), "expected an integer >= 0" + got(*s));
    w.seed = s->get<uint64_t>();
  }
  o.integer("solver_iterations", w.solver_iterations, 1, 1000);
  if (const json* j = o.opt("wind")) {
    Obj wo(*j, o.at("wind"));
    w.wind = read_wind(wo);
  }
  o.done();
  return w;
}

MetricsParams read_metrics(Obj& o) {
  MetricsParams m;
  o.num("recovery_threshold_m", m.recovery_threshold_m, kPositive);
  o.num("contact_merge_gap_s", m.contact_merge_gap_s, kNonNegative);
  o.num("detection_timeout_s", m.detection_timeout_s, kNonNegative);
  o.num("displacement_window_s", m.displacement_window_s, kNonNegative);
  o.num("final_offset_window_s", m.final_offset_window_s, kPositive);
  o.num("rmse_from_s", m.rmse_from_s, kNonNegative);
  o.num("push_min_duration_s", m.push_min_duration_s, kNonNegative);
  o.done();
  return m;
}

json metrics_to_json(const MetricsParams& m) {
  return {{"recovery_threshold_m", m.recovery_threshold_m}, {"contact_merge_gap_s", m.contact_merge_gap_s},
          {"detection_timeout_s", m.detection_timeout_s},   {"displacement_window_s", m.displacement_window_s},
          {"final_offset_window_s", m.final_offset_window_s}, {"rmse_from_s", m.rmse_from_s},
          {"push_min_duration_s", m.push_min_duration_s}};
}

void read_trajectory(Obj& o, TrajectorySpec& t) {
  o.enumeration("kind", t.kind, kTrajectoryKinds);
  const bool needs_position = t.kind == TrajectoryKind::Circle || t.kind == TrajectoryKind::Takeoff;
  if (needs_position && !o.has("position_W_m"))
    fail(o.path(), std::string("missing required key \"position_W_m\" (the ") +
                       (t.kind == TrajectoryKind::Circle ? "centre of the circle" : "take-off target") + ")");
  o.vec3("position_W_m", t.position_W_m, closed(-1e4, 1e4));
  o.deg("yaw_deg", t.yaw_rad, closed(-360.0, 360.0));
  o.num("duration_s", t.duration_s, kPositive);
  o.num("diameter_m", t.diameter_m, left_open(0.0, 1e4));
  o.num("speed_mps", t.speed_mps, left_open(0.0, 100.0));
  o.boolean("clockwise", t.clockwise);
  if (const json* w = o.opt("waypoints_W_m")) {
    const std::string wp = o.at("waypoints_W_m");
    read_array(*w, wp);
    if (w->empty() || w->size() > static_cast<size_t>(kMaxWaypoints))
      fail(wp, "expected 1 to " + std::to_string(kMaxWaypoints) + " waypoints, got " + std::to_string(w->size()));
    t.waypoints_W_m.clear();
    for (size_t i = 0; i < w->size(); ++i) t.waypoints_W_m.push_back(read_vec3((*w)[i], index_path(wp, i), closed(-1e4, 1e4)));
  } else if (t.kind == TrajectoryKind::Waypoints) {
    fail(o.path(), "missing required key \"waypoints_W_m\"");
  }
  o.done();
  if (std::string e = validate_trajectory_spec(t); !e.empty()) fail(o.path(), e);
}

json trajectory_to_json(const TrajectorySpec& t) {
  json w = json::array();
  for (const Vec3& p : t.waypoints_W_m) w.push_back(vec_json(p));
  json j = {{"kind", enum_name(t.kind, kTrajectoryKinds)}, {"position_W_m", vec_json(t.position_W_m)},
            {"yaw_deg", t.yaw_rad * kRadToDeg},            {"duration_s", t.duration_s},
            {"diameter_m", t.diameter_m},                  {"speed_mps", t.speed_mps},
            {"clockwise", t.clockwise}};
  if (!t.waypoints_W_m.empty()) j["waypoints_W_m"] = w;
  return j;
}

void read_sensors(Obj& o, SensorsDef& s) {
  o.enumeration("mode", s.mode, kSensorModes);
  o.boolean("noise", s.noise);
  if (const json* j = o.opt("mocap")) {
    Obj m(*j, o.at("mocap"));
    MocapParams& p = s.mocap;
    m.num("rate_Hz", p.rate_Hz, left_open(0.0, 10000.0));
    m.num("latency_s", p.latency_s, closed(0.0, 1.0));
    m.num("position_noise_m", p.position_noise_m, closed(0.0, 1.0));
    m.deg("attitude_noise_deg", p.attitude_noise_rad, closed(0.0, 90.0));
    m.num("dropout_rate_per_s", p.dropout_rate_per_s, closed(0.0, 1000.0));
    m.num("dropout_mean_duration_s", p.dropout_mean_duration_s, kPositive);
    if (const json* w = m.opt("dropout_windows")) {
      const std::string wp = m.at("dropout_windows");
      read_array(*w, wp);
      if (w->size() > static_cast<size_t>(kMaxDropoutWindows))
        fail(wp, "expected at most " + std::to_string(kMaxDropoutWindows) + " windows, got " + std::to_string(w->size()));
      p.dropout_windows.clear();
      for (size_t i = 0; i < w->size(); ++i) {
        const std::string ip = index_path(wp, i);
        const json& win = (*w)[i];
        if (!win.is_array() || win.size() != 2) fail(ip, "expected [start_s, end_s]" + got(win));
        TimeWindow tw;
        tw.start_s = read_number(win[0], index_path(ip, 0), kNonNegative);
        tw.end_s = read_number(win[1], index_path(ip, 1), kNonNegative);
        if (!(tw.end_s > tw.start_s)) fail(index_path(ip, 1), "expected > start_s (" + fmt_number(tw.start_s) + ")" + got(win[1]));
        p.dropout_windows.push_back(tw);
      }
    }
    m.done();
    if (std::string e = validate_mocap_params(p); !e.empty()) fail(m.path(), e);
  }
  if (const json* j = o.opt("imu")) {
    Obj m(*j, o.at("imu"));
    ImuParams& p = s.imu;
    m.num("rate_Hz", p.rate_Hz, left_open(0.0, 100000.0));
    m.boolean("average_physics_steps", p.average_physics_steps);
    m.num("gyro_noise_density_radps_per_sqrtHz", p.gyro_noise_density_radps_per_sqrtHz, closed(0.0, 1.0));
    m.num("gyro_bias_random_walk_radps2_per_sqrtHz", p.gyro_bias_random_walk_radps2_per_sqrtHz, closed(0.0, 1.0));
    m.num("gyro_initial_bias_sigma_radps", p.gyro_initial_bias_sigma_radps, closed(0.0, 1.0));
    m.num("accel_noise_density_mps2_per_sqrtHz", p.accel_noise_density_mps2_per_sqrtHz, closed(0.0, 10.0));
    m.num("accel_bias_random_walk_mps3_per_sqrtHz", p.accel_bias_random_walk_mps3_per_sqrtHz, closed(0.0, 10.0));
    m.num("accel_initial_bias_sigma_mps2", p.accel_initial_bias_sigma_mps2, closed(0.0, 10.0));
    m.integer("bias_update_every_samples", p.bias_update_every_samples, 1, 1000000);
    m.done();
    if (std::string e = validate_imu_params(p); !e.empty()) fail(m.path(), e);
  }
  if (const json* j = o.opt("estimator")) {
    Obj m(*j, o.at("estimator"));
    StateEstimatorParams& p = s.estimator;
    m.boolean("compensate_latency", p.compensate_latency);
    m.num("max_pose_delay_s", p.max_pose_delay_s, kPositive);
    m.num("pose_timeout_s", p.pose_timeout_s, kPositive);
    m.num("imu_timeout_s", p.imu_timeout_s, kPositive);
    m.num("omega_lowpass_Hz", p.omega_lowpass_Hz, kNonNegative);
    m.num("accel_lowpass_Hz", p.accel_lowpass_Hz, kNonNegative);
    m.done();
  }
  o.done();
  // the estimator is told the noise of the sensors it fuses (its model, not a choice)
  StateEstimatorParams& e = s.estimator;
  e.accel_noise_density_mps2_per_sqrtHz = s.imu.accel_noise_density_mps2_per_sqrtHz;
  e.accel_bias_random_walk_mps3_per_sqrtHz = s.imu.accel_bias_random_walk_mps3_per_sqrtHz;
  e.gyro_noise_density_radps_per_sqrtHz = s.imu.gyro_noise_density_radps_per_sqrtHz;
  e.gyro_bias_random_walk_radps2_per_sqrtHz = s.imu.gyro_bias_random_walk_radps2_per_sqrtHz;
  // a noise-free sensor still needs a positive measurement variance in the filter
  e.pose_position_sigma_m = std::max(s.mocap.position_noise_m, 1e-5);
  e.pose_attitude_sigma_rad = std::max(s.mocap.attitude_noise_rad, 1e-5);
  if (std::string err = validate_state_estimator_params(e); !err.empty()) fail(o.at("estimator"), err);
}

json sensors_to_json(const SensorsDef& s) {
  json windows = json::array();
  for (const TimeWindow& w : s.mocap.dropout_windows) windows.push_back({w.start_s, w.end_s});
  const MocapParams& m = s.mocap;
  const ImuParams& i = s.imu;
  const StateEstimatorParams& e = s.estimator;
  return {{"mode", enum_name(s.mode, kSensorModes)},
          {"noise", s.noise},
          {"mocap",
           {{"rate_Hz", m.rate_Hz},
            {"latency_s", m.latency_s},
            {"position_noise_m", m.position_noise_m},
            {"attitude_noise_deg", m.attitude_noise_rad * kRadToDeg},
            {"dropout_rate_per_s", m.dropout_rate_per_s},
            {"dropout_mean_duration_s", m.dropout_mean_duration_s},
            {"dropout_windows", windows}}},
          {"imu",
           {{"rate_Hz", i.rate_Hz},
            {"average_physics_steps", i.average_physics_steps},
            {"gyro_noise_density_radps_per_sqrtHz", i.gyro_noise_density_radps_per_sqrtHz},
            {"gyro_bias_random_walk_radps2_per_sqrtHz", i.gyro_bias_random_walk_radps2_per_sqrtHz},
            {"gyro_initial_bias_sigma_radps", i.gyro_initial_bias_sigma_radps},
            {"accel_noise_density_mps2_per_sqrtHz", i.accel_noise_density_mps2_per_sqrtHz},
            {"accel_bias_random_walk_mps3_per_sqrtHz", i.accel_bias_random_walk_mps3_per_sqrtHz},
            {"accel_initial_bias_sigma_mps2", i.accel_initial_bias_sigma_mps2},
            {"bias_update_every_samples", i.bias_update_every_samples}}},
          {"estimator",
           {{"compensate_latency", e.compensate_latency},
            {"max_pose_delay_s", e.max_pose_delay_s},
            {"pose_timeout_s", e.pose_timeout_s},
            {"imu_timeout_s", e.imu_timeout_s},
            {"omega_lowpass_Hz", e.omega_lowpass_Hz},
            {"accel_lowpass_Hz", e.accel_lowpass_Hz}}}};
}

void read_plant_options(Obj& o, PlantDef& p) {
  o.vec3("body_half_extents_m", p.body_half_extents_m, left_open(0.0, 10.0));
  o.num("arm_half_width_m", p.arm_half_width_m, left_open(0.0, 1.0));
  o.integer("ring_segments", p.ring_segments, 3, 1024);
  o.num("friction", p.friction, closed(0.0, 10.0));
  o.num("restitution", p.restitution, closed(0.0, 1.0));
  o.boolean("start_rotors_at_hover", p.start_rotors_at_hover);
  o.boolean("rotor_drag", p.rotor_drag);
  o.num("rotor_drag_Ns_per_m_radps", p.rotor_drag_Ns_per_m_radps, kNonNegative);
  o.boolean("ground_effect", p.ground_effect);
  o.num("prop_radius_m", p.prop_radius_m, left_open(0.0, 10.0));
  o.num("ground_effect_max_gain", p.ground_effect_max_gain, closed(1.0, 100.0));
  o.done();
}

json plant_options_to_json(const PlantDef& p) {
  return {{"body_half_extents_m", vec_json(p.body_half_extents_m)},
          {"arm_half_width_m", p.arm_half_width_m},
          {"ring_segments", p.ring_segments},
          {"friction", p.friction},
          {"restitution", p.restitution},
          {"start_rotors_at_hover", p.start_rotors_at_hover},
          {"rotor_drag", p.rotor_drag},
          {"rotor_drag_Ns_per_m_radps", p.rotor_drag_Ns_per_m_radps},
          {"ground_effect", p.ground_effect},
          {"prop_radius_m", p.prop_radius_m},
          {"ground_effect_max_gain", p.ground_effect_max_gain}};
}

void read_aero(Obj& o, VehicleDef& v) {
  o.boolean("airframe_drag", v.airframe_drag);
  DragParams& d = v.drag;
  o.num("air_density_kgpm3", d.air_density_kgpm3, kNonNegative);
  o.num("drag_coefficient", d.drag_coefficient, kNonNegative);
  o.num("area_horizontal_m2", d.area_horizontal_m2, kNonNegative);
  o.num("area_vertical_m2", d.area_vertical_m2, kNonNegative);
  o.vec3("center_of_pressure_B_m", d.center_of_pressure_B_m, closed(-10.0, 10.0));
  o.vec3("rotational_damping_Nms", d.rotational_damping_Nms, kNonNegative);
  o.done();
  if (std::string e = validate_drag_params(d); !e.empty()) fail(o.path(), e);
}

json aero_to_json(const VehicleDef& v) {
  const DragParams& d = v.drag;
  return {{"airframe_drag", v.airframe_drag},
          {"air_density_kgpm3", d.air_density_kgpm3},
          {"drag_coefficient", d.drag_coefficient},
          {"area_horizontal_m2", d.area_horizontal_m2},
          {"area_vertical_m2", d.area_vertical_m2},
          {"center_of_pressure_B_m", vec_json(d.center_of_pressure_B_m)},
          {"rotational_damping_Nms", vec_json(d.rotational_damping_Nms)}};
}

Disturbance read_disturbance(Obj& o, double gravity_mps2) {
  const DisturbanceType type = read_enum(o.req("type"), o.at("type"), kDisturbanceTypes);
  if (type == DisturbanceType::ConstantWrench) {
    ConstantWrench c;
    o.vec3("F_N", c.F_N, closed(-1e4, 1e4));
    o.enumeration("frame", c.frame, kForceFrames);
    o.vec3("tau_B_Nm", c.tau_B_Nm, closed(-1e4, 1e4));
    o.num("start_s", c.start_s, kNonNegative);
    o.time_or_inf("end_s", c.end_s, kNonNegative);
    if (!(c.end_s > c.start_s)) fail(o.at("end_s"), "expected > start_s (" + fmt_number(c.start_s) + "), got " + fmt_number(c.end_s));
    o.done();
    return c;
  }
  HangingWeight w;
  w.gravity_mps2 = gravity_mps2;
  const bool has_mass = o.has("mass_kg"), has_force = o.has("force_N");
  if (has_mass == has_force)
    fail(o.path(), has_mass ? "expected either \"mass_kg\" or \"force_N\", not both"
                            : "missing required key \"mass_kg\" (or \"force_N\": the weight's force)");
  o.num("mass_kg", w.mass_kg, closed(0.0, 100.0));
  if (has_force) {
    double F = 0.0;
    o.num("force_N", F, closed(0.0, 1000.0));
    w.mass_kg = mass_for_force(F, gravity_mps2);
  } else {
    o.opt("force_N");
  }
  o.vec3("attachment_B_m", w.attachment_B_m, closed(-10.0, 10.0));
  if (o.has("direction_W") && o.has("azimuth_deg"))
    fail(o.at("azimuth_deg"), "expected either \"direction_W\" or \"azimuth_deg\", not both");
  if (const json* d = o.opt("direction_W")) w.pull_direction_W = read_direction(*d, o.at("direction_W"));
  if (const json* a = o.opt("azimuth_deg")) {
    const double az = read_number(*a, o.at("azimuth_deg"), closed(-360.0, 360.0)) * kDegToRad;
    w.pull_direction_W = Vec3(std::cos(az), std::sin(az), 0.0);
  }
  o.num("add_s", w.add_s, kNonNegative);
  o.time_or_inf("remove_s", w.remove_s, kNonNegative);
  if (!(w.remove_s > w.add_s)) fail(o.at("remove_s"), "expected > add_s (" + fmt_number(w.add_s) + "), got " + fmt_number(w.remove_s));
  o.done();
  return w;
}

json disturbance_to_json(const Disturbance& d) {
  if (const auto* c = std::get_if<ConstantWrench>(&d)) {
    json j = {{"type", "constant_wrench"},
              {"F_N", vec_json(c->F_N)},
              {"frame", enum_name(c->frame, kForceFrames)},
              {"tau_B_Nm", vec_json(c->tau_B_Nm)},
              {"start_s", c->start_s}};
    if (std::isfinite(c->end_s)) j["end_s"] = c->end_s;
    return j;
  }
  const auto& w = std::get<HangingWeight>(d);
  json j = {{"type", "hanging_weight"},
            {"mass_kg", w.mass_kg},
            {"attachment_B_m", vec_json(w.attachment_B_m)},
            {"direction_W", vec_json(w.pull_direction_W)},
            {"add_s", w.add_s}};
  if (std::isfinite(w.remove_s)) j["remove_s"] = w.remove_s;
  return j;
}

// sensor numbers (1-based) of a vehicle with n sensors => bit mask
uint32_t read_sensor_mask(const json& j, const std::string& path, int n_sensors) {
  if (!j.is_array() || j.empty()) fail(path, "expected an array of sensor numbers" + got(j));
  uint32_t mask = 0;
  for (size_t i = 0; i < j.size(); ++i) mask |= 1u << (read_integer(j[i], index_path(path, i), 1, n_sensors) - 1);
  return mask;
}

json mask_to_json(uint32_t mask) {
  json a = json::array();
  for (int i = 0; i < 32; ++i)
    if (mask >> i & 1u) a.push_back(i + 1);
  return a;
}

ScenarioVehicle read_vehicle(Obj& o, size_t index, const std::string& base_dir, double duration_s, double gravity_mps2) {
  ScenarioVehicle sv;
  VehicleDef& d = sv.def;
  d.name = "uav" + std::to_string(index + 1);
  o.str("name", d.name);

  // params: a vehicle config file (or an inline object), then stack and plant overrides
  VehicleParams base = default_vehicle_params();
  if (const json* p = o.opt("params")) {
    const std::string pp = o.at("params");
    if (p->is_string()) {
      const std::string written = read_name(*p, pp);
      const std::string file = find_params_file(written, base_dir);
      if (file.empty())
        fail(pp, "cannot find \"" + written + "\" (looked next to the scenario, in the folders above it and in the "
                 "working directory)");
      Result<VehicleParams> r = load_vehicle_params(file);
      if (!r) fail(pp, r.error());
      base = std::move(r).value();
      sv.params_file = written;
    } else if (p->is_object()) {
      base = params_over(*p, pp, default_vehicle_params());
    } else {
      fail(pp, "expected a vehicle config path or an object" + got(*p));
    }
  }
  d.nominal = base;
  if (const json* s = o.opt("stack")) d.nominal = params_over(*s, o.at("stack"), base);
  if (const json* p = o.opt("plant")) d.plant = params_over(*p, o.at("plant"), d.nominal);
  const int n_sensors = static_cast<int>(d.nominal.ring.sensors.size());

  if (const json* j = o.opt("initial")) {
    Obj io(*j, o.at("initial"));
    io.vec3("p_W_m", d.p_W_m, closed(-1e4, 1e4));
    Vec3 rpy_deg = Vec3::Zero();
    io.vec3("rpy_deg", rpy_deg, closed(-360.0, 360.0));
    d.R_WB = R_from_rpy(rpy_deg.x() * kDegToRad, rpy_deg.y() * kDegToRad, rpy_deg.z() * kDegToRad);
    io.vec3("v_W_mps", d.v_W_mps, closed(-100.0, 100.0));
    io.vec3("omega_B_radps", d.omega_B_radps, closed(-100.0, 100.0));
    io.done();
  }
  // hover defaults to the initial position
  d.trajectory.position_W_m = d.p_W_m;
  if (const json* j = o.opt("trajectory")) {
    Obj to(*j, o.at("trajectory"));
    read_trajectory(to, d.trajectory);
  }
  o.boolean("armed", d.armed);
  if (const json* j = o.opt("sensors")) {
    Obj so(*j, o.at("sensors"));
    read_sensors(so, d.sensors);
  } else {
    static const json kEmpty = json::object();
    Obj so(kEmpty, o.at("sensors"));
    read_sensors(so, d.sensors);  // derives the estimator's noise model from the defaults
  }
  if (const json* j = o.opt("plant_options")) {
    Obj po(*j, o.at("plant_options"));
    read_plant_options(po, d.plant_def);
  }
  if (const json* j = o.opt("aero")) {
    Obj ao(*j, o.at("aero"));
    read_aero(ao, d);
  }
  if (const json* j = o.opt("disturbances")) {
    const std::string dp = o.at("disturbances");
    read_array(*j, dp);
    for (size_t i = 0; i < j->size(); ++i) {
      Obj dobj((*j)[i], index_path(dp, i));
      d.disturbances.push_back(read_disturbance(dobj, gravity_mps2));
      if (std::string e = validate_disturbance(d.disturbances.back()); !e.empty()) fail(dobj.path(), e);
    }
  }
  if (const json* j = o.opt("hil_buttons")) {
    const std::string hp = o.at("hil_buttons");
    read_array(*j, hp);
    for (size_t i = 0; i < j->size(); ++i) {
      Obj h((*j)[i], index_path(hp, i));
      HilButtonWindow w;
      w.mask = read_sensor_mask(h.req("sensors"), h.at("sensors"), n_sensors);
      w.from_s = read_number(h.req("from_s"), h.at("from_s"), closed(0.0, duration_s));
      w.to_s = read_number(h.req("to_s"), h.at("to_s"), kNonNegative);
      if (!(w.to_s > w.from_s)) fail(h.at("to_s"), "expected > from_s (" + fmt_number(w.from_s) + "), got " + fmt_number(w.to_s));
      int level = 1;
      h.integer("level", level, 1, 255);
      w.level = static_cast<uint8_t>(level);
      h.done();
      sv.hil_buttons.push_back(w);
    }
  }
  o.done();
  return sv;
}

json vehicle_to_json(const ScenarioVehicle& sv) {
  const VehicleDef& d = sv.def;
  json j = json::object();
  j["name"] = d.name;
  j["params"] = vehicle_params_to_json(d.nominal);
  if (d.plant) j["plant"] = vehicle_params_to_json(*d.plant);
  // R_WB back to roll/pitch/yaw (Z-Y-X, eq. 2)
  const Mat3& R = d.R_WB;
  const Vec3 rpy(std::atan2(R(2, 1), R(2, 2)), -std::asin(std::clamp(R(2, 0), -1.0, 1.0)), std::atan2(R(1, 0), R(0, 0)));
  j["initial"] = {{"p_W_m", vec_json(d.p_W_m)},
                  {"rpy_deg", vec_json(rpy * kRadToDeg)},
                  {"v_W_mps", vec_json(d.v_W_mps)},
                  {"omega_B_radps", vec_json(d.omega_B_radps)}};
  j["trajectory"] = trajectory_to_json(d.trajectory);
  j["armed"] = d.armed;
  j["sensors"] = sensors_to_json(d.sensors);
  j["plant_options"] = plant_options_to_json(d.plant_def);
  j["aero"] = aero_to_json(d);
  json dist = json::array();
  for (const Disturbance& x : d.disturbances) dist.push_back(disturbance_to_json(x));
  j["disturbances"] = dist;
  json hil = json::array();
  for (const HilButtonWindow& w : sv.hil_buttons)
    hil.push_back({{"sensors", mask_to_json(w.mask)}, {"from_s", w.from_s}, {"to_s", w.to_s}, {"level", w.level}});
  j["hil_buttons"] = hil;
  return j;
}

// ---- avatars ----------------------------------------------------------------------------------------

// the keys each action uses besides "t" and "action"
struct ActionKeys {
  AvatarActionKind kind;
  std::vector<std::string> required;
  std::vector<std::string> optional;
};
const std::vector<ActionKeys>& action_keys() {
  static const std::vector<ActionKeys> k = {
      {AvatarActionKind::PushSensor, {"vehicle", "sensor"}, {"force_N", "duration_s", "follow"}},
      {AvatarActionKind::PushAngle, {"vehicle", "angle_deg"}, {"force_N", "duration_s", "follow"}},
      {AvatarActionKind::PushPoint, {"point_W_m", "direction_W"}, {"vehicle", "force_N", "duration_s", "follow"}},
      {AvatarActionKind::Impact, {"vehicle", "angle_deg"}, {"speed_mps"}},
      {AvatarActionKind::Pull, {"vehicle", "angle_deg"}, {"force_N", "duration_s", "follow"}},
      {AvatarActionKind::Release, {}, {}},
      {AvatarActionKind::Retreat, {}, {}}};
  return k;
}
const std::vector<std::string> kAllActionKeys = {"t",         "action",   "vehicle",     "sensor",    "angle_deg",
                                                 "point_W_m", "direction_W", "force_N", "duration_s", "speed_mps",
                                                 "follow",    "note"};

ScriptedAction read_action(const json& j, const std::string& path, const Scenario& sc, double t_prev) {
  Obj o(j, path);
  ScriptedAction sa;
  AvatarAction& a = sa.action;
  a.start_s = read_number(o.req("t"), o.at("t"), closed(0.0, sc.duration_s));
  if (a.start_s < t_prev) fail(o.at("t"), "expected >= " + fmt_number(t_prev) + " (the previous action's t; a script is in time order), got " + fmt_number(a.start_s));
  a.kind = read_enum(o.req("action"), o.at("action"), kActionKinds);
  const ActionKeys* keys = nullptr;
  for (const ActionKeys& k : action_keys())
    if (k.kind == a.kind) keys = &k;
  // keys of other actions are errors here (before the unknown-key check, for a clearer message)
  for (const auto& item : j.items()) {
    const std::string& key = item.key();
    if (key == "t" || key == "action" || key == "note") continue;
    const bool allowed = std::count(keys->required.begin(), keys->required.end(), key) ||
                         std::count(keys->optional.begin(), keys->optional.end(), key);
    if (!allowed && std::count(kAllActionKeys.begin(), kAllActionKeys.end(), key)) {
      std::vector<std::string> uses = keys->required;
      uses.insert(uses.end(), keys->optional.begin(), keys->optional.end());
      fail(o.at(key), std::string("not used by action \"") + enum_name(a.kind, kActionKinds) + "\"" +
                          (uses.empty() ? " (it takes no parameters)" : " (it uses: " + [&] {
                            std::string s;
                            for (const auto& u : uses) s += (s.empty() ? "" : ", ") + u;
                            return s;
                          }() + ")"));
    }
  }
  for (const std::string& r : keys->required)
    if (!o.has(r.c_str())) fail_missing(j, path, r, " (action \"" + enum_name(a.kind, kActionKinds) + "\")");

  const ScenarioVehicle* target = nullptr;
  if (const json* v = o.opt("vehicle")) {
    sa.vehicle = read_name(*v, o.at("vehicle"));
    target = sc.find_vehicle(sa.vehicle);
    if (!target) {
      std::vector<std::string> names;
      for (const ScenarioVehicle& x : sc.vehicles) names.push_back(x.def.name);
      fail(o.at("vehicle"), "unknown vehicle \"" + sa.vehicle + "\" (vehicles: " + quoted_list(names) + ")");
    }
  }
  if (const json* s = o.opt("sensor")) {
    const int n = static_cast<int>(target->def.nominal.ring.sensors.size());
    a.sensor = static_cast<int>(read_integer(*s, o.at("sensor"), 1, n));
  }
  o.deg("angle_deg", a.angle_rad, closed(-360.0, 360.0));
  o.vec3("point_W_m", a.point_W_m, closed(-1e4, 1e4));
  if (const json* d = o.opt("direction_W")) a.direction_W = read_direction(*d, o.at("direction_W"));
  o.num("force_N", a.force_N, left_open(0.0, 200.0));
  o.time_or_inf("duration_s", a.duration_s, kPositive);
  o.num("speed_mps", a.speed_mps, left_open(0.0, 20.0));
  o.boolean("follow", a.follow);
  std::string note;
  o.str("note", note);
  o.done();
  return sa;
}

json action_to_json(const ScriptedAction& sa) {
  const AvatarAction& a = sa.action;
  json j = {{"t", a.start_s}, {"action", enum_name(a.kind, kActionKinds)}};
  if (!sa.vehicle.empty()) j["vehicle"] = sa.vehicle;
  switch (a.kind) {
    case AvatarActionKind::PushSensor: j["sensor"] = a.sensor; break;
    case AvatarActionKind::PushAngle:
    case AvatarActionKind::Impact:
    case AvatarActionKind::Pull: j["angle_deg"] = a.angle_rad * kRadToDeg; break;
    case AvatarActionKind::PushPoint:
      j["point_W_m"] = vec_json(a.point_W_m);
      j["direction_W"] = vec_json(a.direction_W);
      break;
    default: break;
  }
  switch (a.kind) {
    case AvatarActionKind::PushSensor:
    case AvatarActionKind::PushAngle:
    case AvatarActionKind::PushPoint:
    case AvatarActionKind::Pull:
      j["force_N"] = a.force_N;
      j["duration_s"] = time_json(a.duration_s);
      j["follow"] = a.follow;
      break;
    case AvatarActionKind::Impact: j["speed_mps"] = a.speed_mps; break;
    default: break;
  }
  return j;
}

ScenarioAvatar read_avatar(Obj& o, size_t index, const Scenario& sc) {
  ScenarioAvatar av;
  AvatarDef& d = av.def;
  d.name = "human" + std::to_string(index + 1);
  o.str("name", d.name);
  o.num("hand_radius_m", d.hand_radius_m, left_open(0.0, 0.5));
  o.num("hand_mass_kg", d.hand_mass_kg, left_open(0.0, 100.0));
  o.num("hand_friction", d.hand_friction, closed(0.0, 10.0));
  o.num("contact_stiffness_Npm", d.contact_stiffness_Npm, kPositive);
  o.num("contact_damping_Nspm", d.contact_damping_Nspm, kNonNegative);
  o.num("stiffness_Npm", d.stiffness_Npm, kPositive);
  if (o.has("damping_Nspm") && o.has("damping_ratio"))
    fail(o.at("damping_ratio"), "expected either \"damping_Nspm\" or \"damping_ratio\", not both");
  o.num("damping_Nspm", d.damping_Nspm, kNonNegative);
  o.num("damping_ratio", d.damping_ratio, closed(0.0, 10.0));
  o.num("max_force_N", d.max_force_N, left_open(0.0, 1000.0));
  o.num("max_hand_speed_mps", d.max_hand_speed_mps, left_open(0.0, 20.0));
  o.num("standoff_m", d.standoff_m, kNonNegative);
  o.num("approach_timeout_s", d.approach_timeout_s, kPositive);
  o.num("grip_stiffness_Npm", d.grip_stiffness_Npm, kPositive);
  o.num("grip_damping_ratio", d.grip_damping_ratio, closed(0.0, 10.0));
  o.vec3("home_W_m", d.home_W_m, closed(-1e4, 1e4));
  o.vec3("body_W_m", d.body_W_m, closed(-1e4, 1e4));
  o.num("body_height_m", d.body_height_m, left_open(0.0, 3.0));
  o.num("body_radius_m", d.body_radius_m, left_open(0.0, 1.0));
  if (const json* s = o.opt("script")) {
    const std::string sp = o.at("script");
    read_array(*s, sp);
    double t_prev = 0.0;
    for (size_t i = 0; i < s->size(); ++i) {
      av.script.push_back(read_action((*s)[i], index_path(sp, i), sc, t_prev));
      t_prev = av.script.back().action.start_s;
    }
  }
  o.done();
  return av;
}

json avatar_to_json(const ScenarioAvatar& av) {
  const AvatarDef& d = av.def;
  json script = json::array();
  for (const ScriptedAction& a : av.script) script.push_back(action_to_json(a));
  json j = {{"name", d.name},
            {"hand_radius_m", d.hand_radius_m},
            {"hand_mass_kg", d.hand_mass_kg},
            {"hand_friction", d.hand_friction},
            {"contact_stiffness_Npm", d.contact_stiffness_Npm},
            {"contact_damping_Nspm", d.contact_damping_Nspm},
            {"stiffness_Npm", d.stiffness_Npm},
            {"max_force_N", d.max_force_N},
            {"max_hand_speed_mps", d.max_hand_speed_mps},
            {"standoff_m", d.standoff_m},
            {"approach_timeout_s", d.approach_timeout_s},
            {"grip_stiffness_Npm", d.grip_stiffness_Npm},
            {"grip_damping_ratio", d.grip_damping_ratio},
            {"home_W_m", vec_json(d.home_W_m)},
            {"body_W_m", vec_json(d.body_W_m)},
            {"body_height_m", d.body_height_m},
            {"body_radius_m", d.body_radius_m},
            {"script", script}};
  if (d.damping_Nspm >= 0.0) j["damping_Nspm"] = d.damping_Nspm;
  else j["damping_ratio"] = d.damping_ratio;
  return j;
}

// ---- expectations -----------------------------------------------------------------------------------

constexpr EnumName<WindowStat> kWindowStats[] = {{WindowStat::Mean, "window_mean"},
                                                 {WindowStat::Min, "window_min"},
                                                 {WindowStat::Max, "window_max"},
                                                 {WindowStat::Rms, "window_rms"},
                                                 {WindowStat::MaxAbs, "window_max_abs"}};

Expectation read_expectation(const json& j, const std::string& path, const Scenario& sc) {
  Obj o(j, path);
  Expectation e;
  e.key_path = path;
  if (const json* v = o.opt("vehicle")) {
    e.vehicle = read_name(*v, o.at("vehicle"));
    if (!sc.find_vehicle(e.vehicle)) {
      std::vector<std::string> names;
      for (const ScenarioVehicle& x : sc.vehicles) names.push_back(x.def.name);
      fail(o.at("vehicle"), "unknown vehicle \"" + e.vehicle + "\" (vehicles: " + quoted_list(names) + ")");
    }
  }
  e.metric = read_name(o.req("metric"), o.at("metric"));
  e.windowed = e.metric.rfind("window_", 0) == 0;
  if (e.windowed) {
    e.stat = read_enum(o.req("metric"), o.at("metric"), kWindowStats);
    e.signal = read_name(o.req("signal"), o.at("signal"));
    // the signal must exist for every vehicle it applies to
    for (const ScenarioVehicle& v : sc.vehicles) {
      if (!e.vehicle.empty() && v.def.name != e.vehicle) continue;
      const std::vector<std::string> names = telemetry_signal_names(static_cast<int>(v.def.nominal.ring.sensors.size()));
      if (std::find(names.begin(), names.end(), e.signal) == names.end())
        fail(o.at("signal"), unknown_name_message("signal", e.signal, names));
      for (const TelemetrySignal& s : telemetry_signals(static_cast<int>(v.def.nominal.ring.sensors.size())))
        if (s.name == e.signal && s.wall_clock)
          fail(o.at("signal"), "\"" + e.signal + "\" is wall-clock time (not deterministic): it cannot be expected");
    }
    o.num("from_s", e.from_s, closed(0.0, sc.duration_s));
    o.time_or_inf("to_s", e.to_s, closed(0.0, sc.duration_s));
    if (!(e.to_s > e.from_s)) fail(o.at("to_s"), "expected > from_s (" + fmt_number(e.from_s) + "), got " + fmt_number(e.to_s));
  } else {
    const auto& names = RunMetrics::summary_metric_names();
    if (std::find(names.begin(), names.end(), e.metric) == names.end()) {
      std::vector<std::string> all = names;
      for (const auto& w : kWindowStats) all.emplace_back(w.name);
      fail(o.at("metric"), unknown_name_message("metric", e.metric, all));
    }
    for (const char* k : {"signal", "from_s", "to_s"})
      if (o.has(k)) fail(o.at(k), "only for window_* metrics (\"" + e.metric + "\" is a summary metric)");
  }
  const bool has_within = o.has("within");
  if (has_within && (o.has("min") || o.has("max")))
    fail(o.at("within"), "expected either \"within\" or \"min\"/\"max\", not both");
  if (!has_within && !o.has("min") && !o.has("max")) fail(path, "missing a bound: \"min\", \"max\" or \"within\"");
  o.num("min", e.min, closed(-1e9, 1e9));
  o.num("max", e.max, closed(-1e9, 1e9));
  if (const json* w = o.opt("within")) {
    const std::string wp = o.at("within");
    if (!w->is_array() || w->size() != 2) fail(wp, "expected [min, max]" + got(*w));
    e.min = read_number((*w)[0], index_path(wp, 0), closed(-1e9, 1e9));
    e.max = read_number((*w)[1], index_path(wp, 1), closed(-1e9, 1e9));
  }
  if (e.min > e.max) fail(has_within ? o.at("within") : o.at("max"), "expected max >= min (" + fmt_number(e.min) + "), got " + fmt_number(e.max));
  o.str("note", e.note);
  o.done();
  return e;
}

json expectation_to_json(const Expectation& e) {
  json j = json::object();
  if (!e.vehicle.empty()) j["vehicle"] = e.vehicle;
  j["metric"] = e.windowed ? std::string(to_string(e.stat)) : e.metric;
  if (e.windowed) {
    j["signal"] = e.signal;
    j["from_s"] = e.from_s;
    j["to_s"] = time_json(e.to_s);
  }
  if (std::isfinite(e.min)) j["min"] = e.min;
  if (std::isfinite(e.max)) j["max"] = e.max;
  if (!e.note.empty()) j["note"] = e.note;
  return j;
}

// ---- the document -----------------------------------------------------------------------------------

Scenario read_scenario(const json& j, const std::string& source, const std::string& base_dir) {
  Obj o(j, "");
  Scenario sc;
  sc.source = source;
  sc.name = fs::path(source).stem().string();
  o.str("name", sc.name);
  if (const json* d = o.opt("description")) {
    if (d->is_array()) {  // lines
      for (size_t i = 0; i < d->size(); ++i) {
        if (!(*d)[i].is_string()) fail(index_path(o.at("description"), i), "expected a string" + got((*d)[i]));
        sc.description += (i ? "\n" : "") + (*d)[i].get<std::string>();
      }
    } else if (d->is_string()) {
      sc.description = d->get<std::string>();
    } else {
      fail(o.at("description"), "expected a string or an array of strings" + got(*d));
    }
  }
  sc.duration_s = read_number(o.req("duration_s"), o.at("duration_s"), left_open(0.0, 1e5));
  o.num("telemetry_rate_Hz", sc.telemetry_rate_Hz, left_open(0.0, 10000.0));
  if (const json* w = o.opt("world")) {
    Obj wo(*w, o.at("world"));
    sc.world = read_world(wo);
  }
  if (const json* m = o.opt("metrics")) {
    Obj mo(*m, o.at("metrics"));
    sc.metrics = read_metrics(mo);
  }
  const double g = -sc.world.gravity_W_mps2.z();

  const json& vehicles = o.req("vehicles");
  read_array(vehicles, o.at("vehicles"));
  if (vehicles.empty()) fail(o.at("vehicles"), "expected at least one vehicle, got an array of 0");
  for (size_t i = 0; i < vehicles.size(); ++i) {
    const std::string vp = index_path("vehicles", i);
    Obj vo(vehicles[i], vp);
    ScenarioVehicle v = read_vehicle(vo, i, base_dir, sc.duration_s, g);
    for (size_t k = 0; k < sc.vehicles.size(); ++k)
      if (sc.vehicles[k].def.name == v.def.name)
        fail(vp + ".name", "expected a unique name, got \"" + v.def.name + "\" (also " + index_path("vehicles", k) + ")");
    sc.vehicles.push_back(std::move(v));
  }
  if (const json* a = o.opt("avatars")) {
    read_array(*a, "avatars");
    for (size_t i = 0; i < a->size(); ++i) {
      const std::string ap = index_path("avatars", i);
      Obj ao((*a)[i], ap);
      ScenarioAvatar av = read_avatar(ao, i, sc);
      for (size_t k = 0; k < sc.avatars.size(); ++k)
        if (sc.avatars[k].def.name == av.def.name)
          fail(ap + ".name", "expected a unique name, got \"" + av.def.name + "\" (also " + index_path("avatars", k) + ")");
      sc.avatars.push_back(std::move(av));
    }
  }
  if (const json* e = o.opt("expect")) {
    read_array(*e, "expect");
    for (size_t i = 0; i < e->size(); ++i) sc.expect.push_back(read_expectation((*e)[i], index_path("expect", i), sc));
  }
  o.done();
  return sc;
}

}  // namespace

// ---- public API -----------------------------------------------------------------------------------

Result<Scenario> scenario_from_json(const nlohmann::json& j, const std::string& source, const std::string& base_dir) {
  return read_or_fail(source, [&] { return read_scenario(j, source, base_dir); });
}

Result<Scenario> load_scenario(const std::string& path) {
  Result<json> j = read_json_file(path);
  if (!j) return Result<Scenario>::failure(j.error());
  const std::string dir = fs::path(path).parent_path().string();
  return scenario_from_json(j.value(), path, dir.empty() ? "." : dir);
}

nlohmann::json scenario_to_json(const Scenario& s) {
  json j = json::object();
  j["name"] = s.name;
  j["description"] = s.description;
  j["duration_s"] = s.duration_s;
  j["telemetry_rate_Hz"] = s.telemetry_rate_Hz;
  j["world"] = {{"physics_dt_s", s.world.physics_dt_s},
                {"gravity_mps2", -s.world.gravity_W_mps2.z()},
                {"ground", s.world.ground},
                {"ground_friction", s.world.ground_friction},
                {"seed", s.world.seed},
                {"solver_iterations", s.world.solver_iterations},
                {"wind", wind_to_json(s.world.wind)}};
  j["metrics"] = metrics_to_json(s.metrics);
  json vehicles = json::array();
  for (const ScenarioVehicle& v : s.vehicles) vehicles.push_back(vehicle_to_json(v));
  j["vehicles"] = vehicles;
  json avatars = json::array();
  for (const ScenarioAvatar& a : s.avatars) avatars.push_back(avatar_to_json(a));
  j["avatars"] = avatars;
  json expect = json::array();
  for (const Expectation& e : s.expect) expect.push_back(expectation_to_json(e));
  j["expect"] = expect;
  return j;
}

}  // namespace phui
