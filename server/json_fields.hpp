#pragma once
// JsonFields: typed, range-checked access to the fields of one JSON object of a request,
// with errors that name the key path and what was expected, e.g.
//   push.force_N: expected a finite number in (0, 20], got "strong"
// Every accessor throws ProtocolError (MissingField / InvalidField / UnknownField); the
// request parsers build a complete typed command before anything is submitted, so a bad
// field never leaves a command half-applied.
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "server/protocol_error.hpp"
#include "vehicles/linalg.hpp"

namespace phui::server {

// A closed or half-open interval of allowed values.
struct Range {
  double lo = 0.0, hi = 0.0;
  bool lo_open = false, hi_open = false;
  static Range closed(double lo, double hi) { return {lo, hi, false, false}; }
  static Range left_open(double lo, double hi) { return {lo, hi, true, false}; }
  bool contains(double x) const;
  std::string describe() const;  // "[0, 20]", "(0, 10]"
};

// A short rendering of a JSON value for error messages (type and value, truncated).
std::string describe_json_value(const nlohmann::json& v);

class JsonFields {
 public:
  // `path` names the object in messages ("push", "set_params.params.admittance").
  // A top-level request object also allows the keys "op" and "id".
  // Throws InvalidField when `obj` is not an object.
  JsonFields(const nlohmann::json& obj, std::string path, bool top_level = false);

  const std::string& path() const { return path_; }
  std::string path_of(std::string_view key) const;
  bool has(std::string_view key) const;
  const nlohmann::json& raw(std::string_view key) const;  // MissingField if absent

  double number(std::string_view key, Range r) const;
  std::optional<double> opt_number(std::string_view key, Range r) const;
  long long integer(std::string_view key, long long lo, long long hi) const;
  std::optional<long long> opt_integer(std::string_view key, long long lo, long long hi) const;
  bool boolean(std::string_view key) const;
  std::optional<bool> opt_boolean(std::string_view key) const;
  // A non-empty string of at most max_len bytes.
  std::string string(std::string_view key, std::size_t max_len = 256) const;
  std::optional<std::string> opt_string(std::string_view key, std::size_t max_len = 256) const;
  // A name: 1..64 characters of [A-Za-z0-9_.-] (vehicles, avatars, run names).
  std::string name(std::string_view key) const;
  std::optional<std::string> opt_name(std::string_view key) const;
  // One of `choices`.
  std::string choice(std::string_view key, std::initializer_list<std::string_view> choices) const;
  // Three finite numbers, each with |x| <= max_abs.
  Vec3 vec3(std::string_view key, double max_abs) const;
  std::optional<Vec3> opt_vec3(std::string_view key, double max_abs) const;
  // A nested object.
  JsonFields object(std::string_view key) const;

  // UnknownField for any key not in `allowed` (plus "op" and "id" at top level).
  void reject_unknown(std::initializer_list<std::string_view> allowed) const;

  // Exactly one of `keys` present (InvalidField / MissingField otherwise); returns it.
  std::string_view exactly_one_of(std::initializer_list<std::string_view> keys) const;

  [[noreturn]] void fail(ErrorCode code, std::string_view key, const std::string& what) const;

 private:
  const nlohmann::json& obj_;
  std::string path_;
  bool top_level_ = false;
};

// Validates a name (see JsonFields::name); "" when valid, else what is wrong.
std::string check_name(std::string_view s);

}  // namespace phui::server
