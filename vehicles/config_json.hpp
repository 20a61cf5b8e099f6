#pragma once
// config_json: reading one value of a JSON configuration file at a key path, with an error
// that names the path, what was expected and what was there.
// (JSON value, key path, expectation) => (the value | throws config_json::Error{path, what})
//
// Shared by the two configuration loaders, so that a user sees one style of message:
//   vehicles/vehicle_params_json.cpp  (configs/vehicles/*.json, overrides, live set_params)
//   engine/scenario.cpp               (configs/scenarios/*.json)
// Messages read "<source>: <key.path>: expected <what>, got <value as written>", e.g.
//   configs/vehicles/x.json: ring.sensors[3].normal_B: expected 3 numbers, got an array of 2
//
// Errors travel as an Error exception inside a loader only: each loader's public functions
// catch it (read_or_fail) and return a Result failure or an error string (join_message).
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstddef>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

#include "vehicles/linalg.hpp"
#include "vehicles/result.hpp"

namespace phui::config_json {

using json = nlohmann::json;

// ---- errors ----------------------------------------------------------------------------

struct Error {
  std::string path;  // key path such as "ring.sensors[3].normal_B"; "" for the document
  std::string what;  // "expected ..., got ..."
};

// throws Error{path, what}
[[noreturn]] void fail(std::string path, std::string what);

// "<source>: <path>: <what>", leaving out empty parts
std::string join_message(const std::string& source, const Error& e);

// read() with its errors caught: an Error becomes the failure "<source>: <path>: <what>",
// any other exception "<source>: internal error: <what>". Never throws.
template <class F>
auto read_or_fail(const std::string& source, F&& read) -> Result<decltype(read())> {
  using R = Result<decltype(read())>;
  try {
    return read();
  } catch (const Error& e) {
    return R::failure(join_message(source, e));
  } catch (const std::exception& e) {
    return R::failure(join_message(source, {"", std::string("internal error: ") + e.what()}));
  }
}

// "path[i]"
std::string index_path(const std::string& path, std::size_t i);

// ---- describing values in messages -------------------------------------------------------

// Shortest text that reads back to the same double; integral values without ".0" (5, not
// 5.0: a JSON integer read as a double prints as written); non-finite values spelled out.
std::string fmt_number(double x);

// Bounds in messages: short ("1.5708", "1e+06").
std::string fmt_bound(double x);

// "[1, 0.5, 0]"
template <class Derived>
std::string fmt_vector(const Eigen::MatrixBase<Derived>& v) {
  std::string s = "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s += (i ? ", " : "") + fmt_number(v[i]);
  return s + "]";
}

// What a JSON value is, for "got ...": numbers and short strings verbatim (ASCII-escaped,
// never throws), containers by size.
std::string describe(const json& j);

// ", got <describe(j)>"
std::string got(const json& j);

// ---- numbers and ranges ------------------------------------------------------------------

// No quantity of a small vehicle or of a scenario is larger than this in SI units; larger
// numbers are typos (or attacks) and would overflow downstream (k_f·ω², squared distances).
inline constexpr double kMaxMagnitude = 1e6;

struct Range {
  double lo = -kMaxMagnitude;
  double hi = kMaxMagnitude;
  bool lo_open = false;  // lo itself excluded
  bool hi_open = false;  // hi itself excluded
};
inline constexpr Range kAnyNumber{};
inline constexpr Range kPositive{0.0, kMaxMagnitude, true, false};
inline constexpr Range kNonNegative{0.0, kMaxMagnitude, false, false};
constexpr Range closed(double lo, double hi) { return {lo, hi, false, false}; }
constexpr Range left_open(double lo, double hi) { return {lo, hi, true, false}; }

// x finite and inside r, else fails at path; NaN fails every comparison, so it never
// passes. `as_written` is how the value appeared in the JSON ("0" rather than "0.0"),
// when it came from there.
void check_number(double x, const std::string& path, const Range& r, const json* as_written = nullptr);

// a JSON number inside r
double read_number(const json& j, const std::string& path, const Range& r);

// true or false
bool read_bool(const json& j, const std::string& path);

// a non-empty string
std::string read_name(const json& j, const std::string& path);

// N numbers inside r; with scalar_ok, also one number x meaning (x, …, x)
template <int N>
Eigen::Matrix<double, N, 1> read_vector(const json& j, const std::string& path, const Range& r,
                                        bool scalar_ok = false) {
  using VecN = Eigen::Matrix<double, N, 1>;
  if (scalar_ok && j.is_number()) return VecN::Constant(read_number(j, path, r));
  if (!j.is_array() || j.size() != static_cast<std::size_t>(N))
    fail(path, std::string(scalar_ok ? "expected a number or " : "expected ") + std::to_string(N) + " numbers" +
                   got(j));
  VecN v;
  for (int i = 0; i < N; ++i) v[i] = read_number(j[static_cast<std::size_t>(i)], index_path(path, i), r);
  return v;
}

// 3 numbers, normalised; a zero vector has no direction. A vector that is unit already
// stays bit-exact (so that writing and reading it back is exact).
Vec3 read_direction(const json& j, const std::string& path);

// ---- names of enumerations -----------------------------------------------------------------

template <class E>
struct EnumName {
  E value;
  std::string_view name;
};

// "expected "x"", "expected "x" or "plus"", "expected one of "a", "b", "c""
template <class Names>
std::string expected_one_of(const Names& names) {
  const std::size_t n = std::size(names);
  std::string s = n > 2 ? "expected one of " : "expected ";
  std::size_t i = 0;
  for (const auto& e : names) {
    if (i++) s.append(n == 2 ? " or " : ", ");
    s.push_back('"');
    s.append(e.name);
    s.push_back('"');
  }
  return s;
}

// the value whose name the JSON string is, else fails with expected_one_of
template <class Names>
auto read_enum(const json& j, const std::string& path, const Names& names) -> decltype(std::begin(names)->value) {
  if (j.is_string())
    for (const auto& e : names)
      if (j.get_ref<const std::string&>() == e.name) return e.value;
  fail(path, expected_one_of(names) + got(j));
}

// the entry of `value`, or nullptr
template <class Names, class E>
auto find_enum(E value, const Names& names) -> decltype(&*std::begin(names)) {
  for (const auto& e : names)
    if (e.value == value) return &e;
  return nullptr;
}

// ---- unknown keys: "did you mean" ----------------------------------------------------------

// Levenshtein distance, ignoring ASCII case
std::size_t edit_distance(std::string_view a, std::string_view b);

// the known name closest to `key` if it is close enough to be a typo, else nullptr
const std::string* suggestion(const std::string& key, const std::vector<std::string>& known);

// "unknown key (did you mean "x"?)" or "unknown key (expected one of: a, b, c)"
std::string unknown_key_message(const std::string& key, const std::vector<std::string>& known);

// Fails for the required `key` missing from `object` (at `object_path`): "missing required
// key "vehicles"", with a hint when a key that is there looks like a typo of it
// ("missing required key "vehicles" ("vehicls" is there: a typo?)"). `context` follows the
// key ("missing required key "vehicle" (action "push_sensor")").
[[noreturn]] void fail_missing(const json& object, const std::string& object_path, const std::string& key,
                               const std::string& context = "");

}  // namespace phui::config_json
