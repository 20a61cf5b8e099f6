#pragma once
// Result<T>: a value or a human-readable error (C++20 has no std::expected).
// Errors name what was wrong and where (file, key path, line), e.g.
// "configs/vehicles/x.json: ring.sensors[3].normal: expected 3 numbers".
#include <optional>
#include <string>
#include <utility>

namespace phui {

template <class T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}  // NOLINT: implicit by design
  static Result failure(std::string message) {
    Result r;
    r.error_ = std::move(message);
    return r;
  }
  bool ok() const { return value_.has_value(); }
  explicit operator bool() const { return ok(); }
  const T& value() const& { return *value_; }
  T& value() & { return *value_; }
  T&& value() && { return std::move(*value_); }
  const T* operator->() const { return &*value_; }
  const std::string& error() const { return error_; }

 private:
  Result() = default;
  std::optional<T> value_;
  std::string error_;
};

}  // namespace phui
