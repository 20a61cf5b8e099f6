#include "server/protocol_error.hpp"

namespace phui::server {

const char* to_string(ErrorCode code) {
  switch (code) {
    case ErrorCode::ParseError: return "parse_error";
    case ErrorCode::NumberOutOfRange: return "number_out_of_range";
    case ErrorCode::BinaryNotSupported: return "binary_not_supported";
    case ErrorCode::InvalidRequest: return "invalid_request";
    case ErrorCode::UnknownOp: return "unknown_op";
    case ErrorCode::MissingField: return "missing_field";
    case ErrorCode::UnknownField: return "unknown_field";
    case ErrorCode::InvalidField: return "invalid_field";
    case ErrorCode::UnknownChannel: return "unknown_channel";
    case ErrorCode::UnknownVehicle: return "unknown_vehicle";
    case ErrorCode::UnknownSensor: return "unknown_sensor";
    case ErrorCode::UnknownAvatar: return "unknown_avatar";
    case ErrorCode::AlreadyExists: return "already_exists";
    case ErrorCode::NotSubscribed: return "not_subscribed";
    case ErrorCode::Unauthorized: return "unauthorized";
    case ErrorCode::RateLimited: return "rate_limited";
    case ErrorCode::Busy: return "busy";
    case ErrorCode::NotAvailable: return "not_available";
    case ErrorCode::Failed: return "failed";
    case ErrorCode::InternalError: return "internal_error";
  }
  return "internal_error";
}

}  // namespace phui::server
