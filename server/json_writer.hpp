#pragma once
// JsonWriter: appends compact JSON to a string without building a DOM — the telemetry
// encoders run for every published snapshot, so they avoid nlohmann's per-key
// allocations. Numbers use the shortest round-trip form (std::to_chars); non-finite
// numbers become null (JSON has no NaN). Keys are trusted literals (not escaped);
// string values are escaped.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "vehicles/linalg.hpp"

namespace phui::server {

class JsonWriter {
 public:
  explicit JsonWriter(std::string& out) : out_(out) {}

  JsonWriter& begin_object() { sep(); out_ += '{'; first_ = true; return *this; }
  JsonWriter& end_object() { out_ += '}'; first_ = false; return *this; }
  JsonWriter& begin_array() { sep(); out_ += '['; first_ = true; return *this; }
  JsonWriter& end_array() { out_ += ']'; first_ = false; return *this; }

  // "key": (the next value follows without a separator)
  JsonWriter& key(std::string_view k) {
    sep();
    out_ += '"';
    out_ += k;
    out_ += "\":";
    first_ = true;
    return *this;
  }

  JsonWriter& value(double x) {
    sep();
    if (!std::isfinite(x)) {
      out_ += "null";
      return *this;
    }
    char buf[32];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    out_.append(buf, r.ptr);
    return *this;
  }
  JsonWriter& value(int x) { return integer(x); }
  JsonWriter& value(unsigned x) { return integer(x); }
  JsonWriter& value(long long x) { return integer(x); }
  JsonWriter& value(unsigned long long x) { return integer(x); }
  JsonWriter& value(unsigned long x) { return integer(x); }
  JsonWriter& value(long x) { return integer(x); }
  JsonWriter& value(bool b) { sep(); out_ += b ? "true" : "false"; return *this; }
  JsonWriter& value(const char* s) { return value(std::string_view(s)); }
  JsonWriter& value(const std::string& s) { return value(std::string_view(s)); }
  JsonWriter& value(std::string_view s) {
    sep();
    out_ += '"';
    for (char c : s) {
      switch (c) {
        case '"': out_ += "\\\""; break;
        case '\\': out_ += "\\\\"; break;
        case '\n': out_ += "\\n"; break;
        case '\r': out_ += "\\r"; break;
        case '\t': out_ += "\\t"; break;
        default:
          if (static_cast<unsigned char>(c) < 0x20) {
            static const char* hex = "0123456789abcdef";
            out_ += "\\u00";
            out_ += hex[(c >> 4) & 0xf];
            out_ += hex[c & 0xf];
          } else {
            out_ += c;
          }
      }
    }
    out_ += '"';
    return *this;
  }
  JsonWriter& value(const Vec3& v) {
    begin_array();
    value(v.x()).value(v.y()).value(v.z());
    return end_array();
  }
  JsonWriter& null() { sep(); out_ += "null"; return *this; }
  // Pre-encoded JSON (trusted).
  JsonWriter& raw(std::string_view json) { sep(); out_ += json; return *this; }

  template <class T>
  JsonWriter& field(std::string_view k, const T& v) {
    key(k);
    return value(v);
  }

 private:
  template <class I>
  JsonWriter& integer(I x) {
    sep();
    char buf[24];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    out_.append(buf, r.ptr);
    return *this;
  }
  void sep() {
    if (!first_) out_ += ',';
    first_ = false;
  }

  std::string& out_;
  bool first_ = true;
};

}  // namespace phui::server
