#pragma once
// ProtocolError: why a request was refused — a stable machine-readable code plus a
// message naming what was wrong and where ("push.force_N: expected a finite number in
// (0, 20]"). Codes are listed in docs/protocol.md and server/schema/error.json.
#include <stdexcept>
#include <string>

namespace phui::server {

enum class ErrorCode {
  ParseError,          // the frame is not JSON
  NumberOutOfRange,    // a JSON number that is not a finite double (1e400)
  BinaryNotSupported,  // binary frame where text is expected
  InvalidRequest,      // not an object, `op` missing / not a string, bad `id`, too deep
  UnknownOp,
  MissingField,
  UnknownField,        // typos must not pass silently
  InvalidField,        // wrong type, out of range, non-finite, bad enum value
  UnknownChannel,
  UnknownVehicle,
  UnknownSensor,
  UnknownAvatar,
  AlreadyExists,
  NotSubscribed,
  Unauthorized,        // control op without the token, or a wrong token
  RateLimited,
  Busy,                // the command queue is full
  NotAvailable,        // this server/world cannot do that (e.g. no scenario loader)
  Failed,              // the operation was valid but failed (file not readable, ...)
  InternalError
};

// "parse_error", "invalid_field", ...
const char* to_string(ErrorCode code);

// Thrown by the request parsers, caught at the dispatch boundary and turned into an
// error reply; never escapes the server.
class ProtocolError : public std::runtime_error {
 public:
  ProtocolError(ErrorCode code, std::string message)
      : std::runtime_error(std::move(message)), code_(code) {}
  ErrorCode code() const { return code_; }

 private:
  ErrorCode code_;
};

}  // namespace phui::server
