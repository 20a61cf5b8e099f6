#include "server/json_fields.hpp"

#include <cmath>
#include <cstdio>

namespace phui::server {

namespace {

std::string fmt_num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

// A JSON number as a double; nullopt for non-numbers (booleans are not numbers).
std::optional<double> as_double(const nlohmann::json& v) {
  if (!v.is_number()) return std::nullopt;
  return v.get<double>();
}

}  // namespace

bool Range::contains(double x) const {
  if (!std::isfinite(x)) return false;
  if (lo_open ? !(x > lo) : !(x >= lo)) return false;
  if (hi_open ? !(x < hi) : !(x <= hi)) return false;
  return true;
}

std::string Range::describe() const {
  return std::string(lo_open ? "(" : "[") + fmt_num(lo) + ", " + fmt_num(hi) + (hi_open ? ")" : "]");
}

std::string describe_json_value(const nlohmann::json& v) {
  switch (v.type()) {
    case nlohmann::json::value_t::null: return "null";
    case nlohmann::json::value_t::boolean: return v.get<bool>() ? "true" : "false";
    case nlohmann::json::value_t::string: {
      const auto& s = v.get_ref<const std::string&>();
      std::string shown = s.size() > 40 ? s.substr(0, 40) + "..." : s;
      return nlohmann::json(shown).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    }
    case nlohmann::json::value_t::array: return "an array of " + std::to_string(v.size());
    case nlohmann::json::value_t::object: return "an object";
    default: return v.dump();
  }
}

std::string check_name(std::string_view s) {
  if (s.empty()) return "expected a non-empty name";
  if (s.size() > 64) return "expected a name of at most 64 characters";
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-' || c == '.';
    if (!ok) return "expected a name of letters, digits, '_', '-' or '.'";
  }
  if (s == "." || s == "..") return "expected a name other than '.' or '..'";
  return "";
}

JsonFields::JsonFields(const nlohmann::json& obj, std::string path, bool top_level)
    : obj_(obj), path_(std::move(path)), top_level_(top_level) {
  if (!obj_.is_object())
    throw ProtocolError(ErrorCode::InvalidField,
                        path_ + ": expected an object, got " + describe_json_value(obj_));
}

std::string JsonFields::path_of(std::string_view key) const {
  return path_.empty() ? std::string(key) : path_ + "." + std::string(key);
}

bool JsonFields::has(std::string_view key) const { return obj_.contains(key); }

void JsonFields::fail(ErrorCode code, std::string_view key, const std::string& what) const {
  throw ProtocolError(code, path_of(key) + ": " + what);
}

const nlohmann::json& JsonFields::raw(std::string_view key) const {
  auto it = obj_.find(key);
  if (it == obj_.end()) fail(ErrorCode::MissingField, key, "missing (required)");
  return *it;
}

double JsonFields::number(std::string_view key, Range r) const {
  const auto& v = raw(key);
  const auto x = as_double(v);
  if (!x || !r.contains(*x))
    fail(ErrorCode::InvalidField, key,
         "expected a finite number in " + r.describe() + ", got " + describe_json_value(v));
  return *x;
}

std::optional<double> JsonFields::opt_number(std::string_view key, Range r) const {
  if (!has(key)) return std::nullopt;
  return number(key, r);
}

long long JsonFields::integer(std::string_view key, long long lo, long long hi) const {
  const auto& v = raw(key);
  const std::string expected =
      "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got ";
  if (v.is_number_unsigned()) {
    const auto u = v.get<unsigned long long>();
    if (hi >= 0 && u <= static_cast<unsigned long long>(hi) && static_cast<long long>(u) >= lo)
      return static_cast<long long>(u);
  } else if (v.is_number_integer()) {
    const auto i = v.get<long long>();
    if (i >= lo && i <= hi) return i;
  }
  fail(ErrorCode::InvalidField, key, expected + describe_json_value(v));
}

std::optional<long long> JsonFields::opt_integer(std::string_view key, long long lo,
                                                 long long hi) const {
  if (!has(key)) return std::nullopt;
  return integer(key, lo, hi);
}

bool JsonFields::boolean(std::string_view key) const {
  const auto& v = raw(key);
  if (!v.is_boolean())
    fail(ErrorCode::InvalidField, key, "expected true or false, got " + describe_json_value(v));
  return v.get<bool>();
}

std::optional<bool> JsonFields::opt_boolean(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  return boolean(key);
}

std::string JsonFields::string(std::string_view key, std::size_t max_len) const {
  const auto& v = raw(key);
  if (!v.is_string() || v.get_ref<const std::string&>().empty() ||
      v.get_ref<const std::string&>().size() > max_len)
    fail(ErrorCode::InvalidField, key,
         "expected a non-empty string of at most " + std::to_string(max_len) + " bytes, got " +
             describe_json_value(v));
  return v.get<std::string>();
}

std::optional<std::string> JsonFields::opt_string(std::string_view key, std::size_t max_len) const {
  if (!has(key)) return std::nullopt;
  return string(key, max_len);
}

std::string JsonFields::name(std::string_view key) const {
  const auto& v = raw(key);
  if (!v.is_string()) fail(ErrorCode::InvalidField, key, "expected a name (string), got " + describe_json_value(v));
  const auto& s = v.get_ref<const std::string&>();
  const std::string why = check_name(s);
  if (!why.empty()) fail(ErrorCode::InvalidField, key, why + ", got " + describe_json_value(v));
  return s;
}

std::optional<std::string> JsonFields::opt_name(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  return name(key);
}

std::string JsonFields::choice(std::string_view key,
                               std::initializer_list<std::string_view> choices) const {
  const auto& v = raw(key);
  if (v.is_string()) {
    for (auto c : choices)
      if (v.get_ref<const std::string&>() == c) return std::string(c);
  }
  std::string list;
  for (auto c : choices) {
    if (!list.empty()) list.append(", ");
    list.append("\"").append(c).append("\"");
  }
  fail(ErrorCode::InvalidField, key, "expected one of " + list + ", got " + describe_json_value(v));
}

Vec3 JsonFields::vec3(std::string_view key, double max_abs) const {
  const auto& v = raw(key);
  bool ok = v.is_array() && v.size() == 3;
  Vec3 out = Vec3::Zero();
  for (std::size_t i = 0; ok && i < 3; ++i) {
    const auto x = as_double(v[i]);
    ok = x && std::isfinite(*x) && std::abs(*x) <= max_abs;
    if (ok) out[static_cast<Eigen::Index>(i)] = *x;
  }
  if (!ok)
    fail(ErrorCode::InvalidField, key,
         "expected 3 finite numbers with |x| <= " + fmt_num(max_abs) + ", got " +
             (v.is_array() ? v.dump().substr(0, 60) : describe_json_value(v)));
  return out;
}

std::optional<Vec3> JsonFields::opt_vec3(std::string_view key, double max_abs) const {
  if (!has(key)) return std::nullopt;
  return vec3(key, max_abs);
}

JsonFields JsonFields::object(std::string_view key) const {
  return JsonFields(raw(key), path_of(key));
}

void JsonFields::reject_unknown(std::initializer_list<std::string_view> allowed) const {
  for (auto it = obj_.begin(); it != obj_.end(); ++it) {
    const std::string& k = it.key();
    if (top_level_ && (k == "op" || k == "id")) continue;
    bool known = false;
    for (auto a : allowed) known = known || (k == a);
    if (!known) {
      std::string list;
      for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
      const std::string shown = nlohmann::json(k.size() > 40 ? k.substr(0, 40) + "..." : k)
                                    .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      throw ProtocolError(ErrorCode::UnknownField,
                          path_ + ": unknown field " + shown + " (allowed: " + list + ")");
    }
  }
}

std::string_view JsonFields::exactly_one_of(std::initializer_list<std::string_view> keys) const {
  std::string_view found;
  int n = 0;
  std::string list;
  for (auto k : keys) {
    list += (list.empty() ? "" : " | ") + std::string(k);
    if (has(k)) {
      found = k;
      ++n;
    }
  }
  if (n == 0) throw ProtocolError(ErrorCode::MissingField, path_ + ": expected one of " + list);
  if (n > 1)
    throw ProtocolError(ErrorCode::InvalidField, path_ + ": expected exactly one of " + list);
  return found;
}

}  // namespace phui::server
