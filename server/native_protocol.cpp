// The native protocol `phui.v1` (docs/protocol.md, server/schema/*.json):
// JSON text frames {op, id?, ...}; every request gets {ok: true, op, id?, ...} or
// {ok: false, op?, id?, error: {code, message}}; the server pushes `telemetry`, `events`
// and `world_changed` messages.
#include <algorithm>

#include "server/client_hub.hpp"
#include "server/command_parser.hpp"
#include "server/json_fields.hpp"
#include "server/json_writer.hpp"
#include "server/world_description.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::server {

namespace {

using json = nlohmann::json;

constexpr int kMaxDepth = 32;
constexpr std::size_t kMaxIdBytes = 128;
constexpr const char* kProtocolName = "phui.v1";
constexpr const char* kServerVersion = "0.1.0";
constexpr int kFloodDisconnect = 2000;  // rate-limited requests in a row before disconnecting

// Nesting depth of a JSON text (brackets outside strings); stops counting past `limit`.
int nesting_depth(std::string_view text, int limit) {
  int depth = 0, max_depth = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      max_depth = std::max(max_depth, ++depth);
      if (max_depth > limit) return max_depth;
    } else if (c == ']' || c == '}') --depth;
  }
  return max_depth;
}

// nlohmann's message without its "[json.exception.parse_error.101] " prefix
std::string json_error_detail(const char* what) {
  std::string_view w(what);
  if (w.rfind("[json.exception.", 0) == 0) {
    const std::size_t end = w.find("] ");
    if (end != std::string_view::npos) w.remove_prefix(end + 2);
  }
  return std::string(w.substr(0, 200));
}

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

}  // namespace

void ClientHub::native_binary(Session& s) {
  ++s.requests;
  ++stats_.requests;
  send_error(s, nullptr, "", ErrorCode::BinaryNotSupported,
             "binary frames are not part of the phui.v1 protocol: send JSON text frames");
}

void ClientHub::native_text(Session& s, std::string_view text, double now_s) {
  ++s.requests;
  ++stats_.requests;

  // every frame takes a token, malformed ones too; a client that keeps flooding long
  // after being told is disconnected
  const bool limited = !s.bucket.take(now_s);
  if (limited) {
    ++stats_.rate_limited;
    if (++s.limited_in_a_row > kFloodDisconnect) {
      s.closing = true;
      s.link->close(1008, "request flood");
      return;
    }
  } else {
    s.limited_in_a_row = 0;
  }
  const auto refuse_limited = [&](const json* id, const std::string& op) {
    send_error(s, id, op, ErrorCode::RateLimited,
               "request: more than " + std::to_string(static_cast<int>(opt_.requests_per_s)) +
                   " requests per second (burst " + std::to_string(static_cast<int>(opt_.request_burst)) +
                   "): slow down");
  };

  // 1. JSON at all? (no id can be echoed for these)
  if (limited && text.size() > 4096) {  // do not even parse big frames of a flood
    refuse_limited(nullptr, "");
    return;
  }
  if (limited) {
    // reply to a flood with rate_limited, echoing the id when the frame has one
    json probe = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
    const json* pid = nullptr;
    if (probe.is_object() && probe.contains("id") &&
        (probe["id"].is_number() || (probe["id"].is_string() && probe["id"].get_ref<const std::string&>().size() <= kMaxIdBytes)))
      pid = &probe["id"];
    refuse_limited(pid, probe.is_object() && probe.contains("op") && probe["op"].is_string() &&
                                probe["op"].get_ref<const std::string&>().size() <= 64
                            ? probe["op"].get<std::string>()
                            : "");
    return;
  }
  if (nesting_depth(text, kMaxDepth) > kMaxDepth) {
    send_error(s, nullptr, "", ErrorCode::InvalidRequest,
               "request: nested deeper than " + std::to_string(kMaxDepth) + " levels");
    return;
  }
  json req;
  try {
    req = json::parse(text.begin(), text.end());
  } catch (const json::parse_error& e) {
    send_error(s, nullptr, "", ErrorCode::ParseError, "request: not JSON: " + json_error_detail(e.what()));
    return;
  } catch (const json::out_of_range& e) {
    send_error(s, nullptr, "", ErrorCode::NumberOutOfRange,
               "request: " + json_error_detail(e.what()) + " (numbers must be finite doubles)");
    return;
  } catch (const json::exception& e) {
    send_error(s, nullptr, "", ErrorCode::ParseError, "request: not JSON: " + json_error_detail(e.what()));
    return;
  }

  // 2. the envelope: an object with a string op and an optional id
  if (!req.is_object()) {
    send_error(s, nullptr, "", ErrorCode::InvalidRequest,
               "request: expected a JSON object {\"op\": ...}, got " + describe_json_value(req));
    return;
  }
  json id;  // null: none
  if (auto it = req.find("id"); it != req.end()) {
    const bool ok_id = (it->is_string() && it->get_ref<const std::string&>().size() <= kMaxIdBytes) ||
                       it->is_number();
    if (!ok_id) {
      send_error(s, nullptr, "", ErrorCode::InvalidRequest,
                 "id: expected a string of at most " + std::to_string(kMaxIdBytes) +
                     " bytes or a number, got " + describe_json_value(*it));
      return;
    }
    id = *it;
  }
  auto op_it = req.find("op");
  if (op_it == req.end() || !op_it->is_string()) {
    send_error(s, &id, "", ErrorCode::InvalidRequest,
               op_it == req.end() ? "op: missing (required)"
                                  : "op: expected a string, got " + describe_json_value(*op_it));
    return;
  }
  const std::string op = op_it->get<std::string>();
  if (!is_control_op(op) && !is_observation_op(op)) {
    send_error(s, &id, "", ErrorCode::UnknownOp,
               "op: unknown op " + describe_json_value(*op_it) +
                   " (ops: hello, auth, subscribe, unsubscribe, get_params, describe, ping, push, impact, "
                   "avatar, set_params, trajectory, disturbance, world, record, backend, arm, disarm, land, kill)");
    return;
  }

  // 4. the op
  json reply;
  try {
    if (is_control_op(op)) {
      SubmitResult r = submit_control(s, op, req, id);
      if (!r.ok) {
        send_error(s, &id, op, r.code, r.message);
        return;
      }
      reply = r.result.is_object() ? std::move(r.result) : json::object();
    } else {
      reply = native_request(s, op, req, id);
    }
  } catch (const ProtocolError& e) {
    send_error(s, &id, op, e.code(), e.what());
    return;
  } catch (const std::exception& e) {
    send_error(s, &id, op, ErrorCode::InternalError, op + ": internal error: " + e.what());
    return;
  }
  json out = {{"ok", true}, {"op", op}};
  if (!id.is_null()) out["id"] = id;
  for (auto it = reply.begin(); it != reply.end(); ++it) out[it.key()] = std::move(it.value());
  send_control(s, dump(out));
}

json ClientHub::native_request(Session& s, const std::string& op, const json& req, const json& /*id*/) {
  const JsonFields f(req, op, /*top_level=*/true);
  const auto d = service_.describe();
  if (op == "hello") {
    f.reject_unknown({"token", "client", "protocol"});
    f.opt_string("client", 128);
    if (auto p = f.opt_string("protocol", 64); p && *p != kProtocolName)
      f.fail(ErrorCode::InvalidField, "protocol", "this server speaks \"phui.v1\", got \"" + *p + "\"");
    if (f.has("token")) {
      const std::string token = f.string("token", 1024);
      if (!check_token(token)) throw ProtocolError(ErrorCode::Unauthorized, "hello.token: wrong token");
      s.control = true;
    }
    const auto snap = service_.latest();
    json ops_observe = json::array({"hello", "auth", "subscribe", "unsubscribe", "get_params", "describe", "ping"});
    json ops_control =
        json::array({"push", "impact", "avatar", "set_params", "trajectory", "disturbance", "world", "record",
                     "backend", "arm", "disarm", "land", "kill"});
    return {{"server", {{"name", opt_.server_name}, {"version", kServerVersion}, {"protocol", kProtocolName}}},
            {"session", s.id},
            {"control", s.control},
            {"capabilities", {{"observe", ops_observe}, {"control", ops_control}}},
            {"channels", channels_of(*d)},
            {"limits",
             {{"max_message_bytes", opt_.max_message_bytes},
              {"requests_per_s", opt_.requests_per_s},
              {"request_burst", opt_.request_burst},
              {"max_clients", opt_.max_clients},
              {"min_rate_Hz", opt_.min_rate_Hz},
              {"max_rate_Hz", d->telemetry_rate_Hz}}},
            {"world", to_json(*d)},
            {"status",
             {{"t_s", snap->t_s},
              {"seq", snap->seq},
              {"paused", snap->world.paused},
              {"speed", snap->world.speed},
              {"recording", snap->world.recording}}}};
  }
  if (op == "auth") {
    f.reject_unknown({"token"});
    if (!check_token(f.string("token", 1024))) throw ProtocolError(ErrorCode::Unauthorized, "auth.token: wrong token");
    s.control = true;
    return {{"control", true}};
  }
  if (op == "subscribe") {
    f.reject_unknown({"channel", "rate_Hz"});
    const std::string channel = f.string("channel", 200);
    const double max_rate = channel == "events" ? 1000.0 : d->telemetry_rate_Hz;
    const double rate = f.opt_number("rate_Hz", Range::closed(opt_.min_rate_Hz, max_rate))
                            .value_or(channel == "events" ? 1000.0 : std::min(opt_.default_rate_Hz, max_rate));
    add_subscription(s, channel, rate);
    return {{"channel", channel}, {"rate_Hz", rate}};
  }
  if (op == "unsubscribe") {
    f.reject_unknown({"channel"});
    const std::string channel = f.string("channel", 200);
    if (s.subs.erase(channel) == 0)
      f.fail(ErrorCode::NotSubscribed, "channel", "not subscribed to \"" + channel + "\"");
    return {{"channel", channel}};
  }
  if (op == "get_params") {
    f.reject_unknown({"vehicle"});
    const std::string name = f.name("vehicle");
    const VehicleDescription* v = d->find_vehicle(name);
    if (!v) f.fail(ErrorCode::UnknownVehicle, "vehicle", "no vehicle \"" + name + "\"");
    return {{"vehicle", name}, {"params", vehicle_params_to_json(v->params)}};
  }
  if (op == "describe") {
    f.reject_unknown({});
    return {{"world", to_json(*d)}};
  }
  if (op == "ping") {
    f.reject_unknown({});
    const auto snap = service_.latest();
    return {{"t_s", snap->t_s}, {"seq", snap->seq}};
  }
  throw ProtocolError(ErrorCode::UnknownOp, "op: unknown op \"" + op + "\"");
}

void ClientHub::native_events(Session& s, const std::vector<std::shared_ptr<const Event>>& events,
                              uint64_t dropped) {
  std::string out;
  JsonWriter w(out);
  w.begin_object().field("op", "events");
  w.key("events").begin_array();
  for (const auto& e : events) w.raw(e->json);
  w.end_array();
  w.field("dropped", static_cast<unsigned long long>(dropped));
  w.end_object();
  send_control(s, out);
}

void ClientHub::native_description_changed(Session& s, const WorldDescription& d) {
  // subscriptions to vehicles that no longer exist end here
  const auto channels = channels_of(d);
  json gone = json::array();
  for (auto it = s.subs.begin(); it != s.subs.end();) {
    if (std::find(channels.begin(), channels.end(), it->first) == channels.end()) {
      gone.push_back(it->first);
      it = s.subs.erase(it);
    } else {
      ++it;
    }
  }
  send_control(s, dump({{"op", "world_changed"}, {"world", to_json(d)}, {"unsubscribed", gone}}));
}

}  // namespace phui::server
