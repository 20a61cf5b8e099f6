#include "vehicles/config_json.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <set>
#include <utility>

namespace phui::config_json {

void fail(std::string path, std::string what) { throw Error{std::move(path), std::move(what)}; }

std::string join_message(const std::string& source, const Error& e) {
  std::string msg = source;
  for (const std::string* part : {&e.path, &e.what}) {
    if (part->empty()) continue;
    if (!msg.empty()) msg += ": ";
    msg += *part;
  }
  return msg;
}

std::string index_path(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }

std::string fmt_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  if (x == std::floor(x) && std::abs(x) < 1e15) return std::to_string(static_cast<long long>(x));
  return json(x).dump();
}

std::string fmt_bound(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

std::string describe(const json& j) {
  switch (j.type()) {
    case json::value_t::null: return "null";
    case json::value_t::boolean: return j.get<bool>() ? "true" : "false";
    case json::value_t::number_float: return fmt_number(j.get<double>());
    case json::value_t::number_integer:
    case json::value_t::number_unsigned: return j.dump();
    case json::value_t::string: {
      // ASCII-escaped, invalid UTF-8 replaced: always printable, never throws
      std::string s = j.dump(-1, ' ', true, json::error_handler_t::replace);
      if (s.size() > 42) s = s.substr(0, 40) + "...\"";
      return s;
    }
    case json::value_t::array: return "an array of " + std::to_string(j.size());
    case json::value_t::object: return "an object";
    default: return "a binary value";
  }
}

std::string got(const json& j) { return ", got " + describe(j); }

void check_number(double x, const std::string& path, const Range& r, const json* as_written) {
  const auto got_x = [&] { return ", got " + (as_written ? describe(*as_written) : fmt_number(x)); };
  if (!std::isfinite(x)) fail(path, "expected a finite number" + got_x());
  if (r.lo_open ? !(x > r.lo) : !(x >= r.lo))
    fail(path, std::string("expected ") + (r.lo_open ? "> " : ">= ") + fmt_bound(r.lo) + got_x());
  if (r.hi_open ? !(x < r.hi) : !(x <= r.hi))
    fail(path, std::string("expected ") + (r.hi_open ? "< " : "<= ") + fmt_bound(r.hi) + got_x());
}

double read_number(const json& j, const std::string& path, const Range& r) {
  if (!j.is_number()) fail(path, "expected a number" + got(j));
  const double x = j.get<double>();
  check_number(x, path, r, &j);
  return x;
}

bool read_bool(const json& j, const std::string& path) {
  if (!j.is_boolean()) fail(path, "expected true or false" + got(j));
  return j.get<bool>();
}

std::string read_name(const json& j, const std::string& path) {
  if (!j.is_string() || j.get_ref<const std::string&>().empty()) fail(path, "expected a non-empty string" + got(j));
  return j.get<std::string>();
}

Vec3 read_direction(const json& j, const std::string& path) {
  Vec3 v = read_vector<3>(j, path, kAnyNumber);
  const double norm = v.norm();
  if (!(norm > 1e-9)) fail(path, "expected a non-zero vector, got " + fmt_vector(v));
  if (std::abs(norm - 1.0) > 1e-12) v /= norm;
  return v;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t k = 0; k <= b.size(); ++k) row[k] = k;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t k = 1; k <= b.size(); ++k) {
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) ==
                        std::tolower(static_cast<unsigned char>(b[k - 1]));
      const std::size_t next = std::min({row[k] + 1, row[k - 1] + 1, diag + (same ? 0 : 1)});
      diag = row[k];
      row[k] = next;
    }
  }
  return row[b.size()];
}

const std::string* suggestion(const std::string& key, const std::vector<std::string>& known) {
  const std::string* best = nullptr;
  std::size_t best_distance = 0;
  for (const std::string& k : known) {
    const std::size_t d = edit_distance(key, k);
    if (!best || d < best_distance) best = &k, best_distance = d;
  }
  const std::size_t limit = std::min<std::size_t>(3, 1 + key.size() / 4);
  return best && best_distance <= limit ? best : nullptr;
}

std::string unknown_key_message(const std::string& key, const std::vector<std::string>& known) {
  if (const std::string* s = suggestion(key, known)) return "unknown key (did you mean \"" + *s + "\"?)";
  std::string list;
  std::set<std::string_view> listed;
  for (const std::string& k : known)
    if (listed.insert(k).second) list += (list.empty() ? "" : ", ") + k;
  return "unknown key (expected one of: " + list + ")";
}

void fail_missing(const json& object, const std::string& object_path, const std::string& key,
                  const std::string& context) {
  std::string what = "missing required key \"" + key + "\"" + context;
  if (object.is_object()) {
    const std::vector<std::string> wanted{key};
    for (const auto& item : object.items()) {
      if (item.key() != key && suggestion(item.key(), wanted)) {
        what += " (\"" + item.key() + "\" is there: a typo?)";
        break;
      }
    }
  }
  fail(object_path, what);
}

}  // namespace phui::config_json
