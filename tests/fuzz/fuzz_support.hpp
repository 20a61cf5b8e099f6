#pragma once
// Helpers shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp).
// A broken promise is a finding: print what broke (and the input's error text, if any) to
// stderr and abort, so that libFuzzer saves the input as a crash-<sha1> reproducer.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace phui::fuzz {

[[noreturn]] inline void fail(const char* what, const std::string& detail = "") {
  std::fprintf(stderr, "fuzz finding: %s%s%s\n", what, detail.empty() ? "" : ": ", detail.c_str());
  std::abort();
}

inline void check(bool ok, const char* what, const std::string& detail = "") {
  if (!ok) fail(what, detail);
}

// True when every number in `j` is finite (nlohmann keeps NaN/inf in memory and writes
// them as null, so a NaN that got into a loaded value would vanish silently on output).
// Iterative: fuzzed documents can be deep.
inline bool all_finite(const nlohmann::json& j) {
  std::vector<const nlohmann::json*> todo{&j};
  while (!todo.empty()) {
    const nlohmann::json* x = todo.back();
    todo.pop_back();
    if (x->is_number_float() && !std::isfinite(x->get<double>())) return false;
    if (x->is_structured())
      for (const auto& c : *x) todo.push_back(&c);
  }
  return true;
}

// Errors must say what was wrong: never empty, never an exception that slipped past the
// validation ("internal error: [json.exception.type_error.302] ..."). Messages quote the
// input, and libFuzzer learns the words this check compares with, so the check is off
// for an input that itself contains them.
inline void check_error_message(const std::string& e, const char* where, std::string_view input) {
  check(!e.empty(), where, "empty error message");
  if (input.find("internal error") == std::string_view::npos)
    check(e.find("internal error") == std::string::npos, where, e);
}

}  // namespace phui::fuzz
