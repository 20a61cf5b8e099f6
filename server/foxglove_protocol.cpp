// The Foxglove WebSocket protocol (subprotocols foxglove.websocket.v1 / foxglove.sdk.v1),
// so that Foxglove and its open-source forks can connect, plot, tune and push:
//   serverInfo + advertise on connect (the native channels as JSON with JSON Schema),
//   subscribe/unsubscribe, binary message data (0x01 u32 subscription, u64 ns, payload),
//   time (0x02), parameters (vehicle parameters as "<vehicle>.<section>.<key>"),
//   clientPublish (client channels "/push", "/impact", ... carry native control requests
//   as JSON), status messages for errors.
// Control (setParameters, clientPublish) needs the token, given as ?token=... in the URL
// (Foxglove has no login step).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <set>

#include "server/client_hub.hpp"
#include "server/command_parser.hpp"
#include "server/json_fields.hpp"
#include "server/schema_bundle.hpp"
#include "vehicles/vehicle_params_json.hpp"

namespace phui::server {

namespace {

using json = nlohmann::json;

constexpr const char* kSectionList = "observer, splitter, admittance, tracker";

std::string dump(const json& j) { return j.dump(-1, ' ', false, json::error_handler_t::replace); }

uint64_t to_ns(double t_s) { return t_s <= 0.0 ? 0 : static_cast<uint64_t>(std::llround(t_s * 1e9)); }

void put_u32(std::string& out, uint32_t v) {
  for (int i = 0; i < 4; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
}
void put_u64(std::string& out, uint64_t v) {
  for (int i = 0; i < 8; ++i) out += static_cast<char>((v >> (8 * i)) & 0xff);
}
uint32_t get_u32(std::string_view b, std::size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}

std::string topic_of(const std::string& channel) { return "/" + channel; }

// schema name and embedded schema of a channel
std::pair<std::string, std::string_view> schema_of(const std::string& channel) {
  if (channel == "world") return {"phui.WorldFrame", find_schema("world_frame")};
  if (channel == "events") return {"phui.Event", find_schema("event")};
  return {"phui.VehicleFrame", find_schema("vehicle_frame")};
}

// Leaves of a JSON object as dotted names.
void flatten(const json& j, const std::string& prefix, std::vector<std::pair<std::string, json>>& out) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end(); ++it) flatten(*it, prefix + "." + it.key(), out);
  } else {
    out.emplace_back(prefix, j);
  }
}

json parameter(const std::string& name, const json& value) {
  json p = {{"name", name}, {"value", value}};
  if (value.is_number()) p["type"] = "float64";
  else if (value.is_array() && std::all_of(value.begin(), value.end(), [](const json& x) { return x.is_number(); }))
    p["type"] = "float64_array";
  return p;
}

// All tunable parameters of a world, by name.
std::map<std::string, json> all_parameters(const WorldDescription& d) {
  std::map<std::string, json> out;
  for (const auto& v : d.vehicles) {
    const json j = vehicle_params_to_json(v.params);
    std::vector<std::pair<std::string, json>> leaves;
    for (auto it = j.begin(); it != j.end(); ++it)
      if (is_tunable_section(it.key())) flatten(*it, v.name + "." + it.key(), leaves);
    for (auto& [n, val] : leaves) out[n] = std::move(val);
  }
  return out;
}

// "<vehicle>.<section>.<key...>" => (vehicle, ["section", "key", ...]); the longest vehicle
// name that matches wins (names may contain dots).
std::optional<std::pair<std::string, std::vector<std::string>>> split_parameter_name(
    const WorldDescription& d, const std::string& name) {
  const VehicleDescription* best = nullptr;
  for (const auto& v : d.vehicles)
    if (name.size() > v.name.size() + 1 && name.compare(0, v.name.size(), v.name) == 0 &&
        name[v.name.size()] == '.' && (!best || v.name.size() > best->name.size()))
      best = &v;
  if (!best) return std::nullopt;
  std::vector<std::string> keys;
  std::size_t pos = best->name.size() + 1;
  while (pos <= name.size()) {
    const std::size_t dot = name.find('.', pos);
    keys.push_back(name.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos));
    pos = dot == std::string::npos ? name.size() + 1 : dot + 1;
  }
  if (std::any_of(keys.begin(), keys.end(), [](const std::string& k) { return k.empty(); })) return std::nullopt;
  return std::make_pair(best->name, keys);
}

}  // namespace

uint32_t ClientHub::channel_id(const std::string& channel) {
  auto it = channel_ids_.find(channel);
  if (it != channel_ids_.end()) return it->second;
  const uint32_t id = next_channel_id_++;
  channel_ids_.emplace(channel, id);
  return id;
}

json ClientHub::foxglove_advertisement(const std::vector<std::string>& channels) {
  json list = json::array();
  for (const auto& c : channels) {
    const auto [schema_name, schema] = schema_of(c);
    list.push_back({{"id", channel_id(c)},
                    {"topic", topic_of(c)},
                    {"encoding", "json"},
                    {"schemaName", schema_name},
                    {"schema", std::string(schema)},
                    {"schemaEncoding", "jsonschema"}});
  }
  return {{"op", "advertise"}, {"channels", list}};
}

void ClientHub::foxglove_open(Session& s) {
  const json info = {
      {"op", "serverInfo"},
      {"name", opt_.server_name},
      {"capabilities", {"clientPublish", "parameters", "parametersSubscribe", "time"}},
      {"supportedEncodings", {"json"}},
      {"metadata",
       {{"version", "0.1.0"},
        {"control", s.control ? "true" : "false"},
        {"native_protocol", "phui.v1"},
        {"client_publish_topics", "/push /impact /avatar /set_params /trajectory /disturbance /world /record /backend /arm /disarm /land /kill"}}},
      {"sessionId", "phui-" + std::to_string(s.id)}};
  send_control(s, dump(info));
  send_control(s, dump(foxglove_advertisement(channels_of(*description_))));
}

void ClientHub::foxglove_status(Session& s, int level, const std::string& message, const std::string& id) {
  json st = {{"op", "status"}, {"level", level}, {"message", message}};
  if (!id.empty()) st["id"] = id;
  send_control(s, dump(st));
}

std::string ClientHub::foxglove_message(uint32_t subscription_id, double t_s, const std::string& payload) const {
  std::string out;
  out.reserve(13 + payload.size());
  out += static_cast<char>(0x01);
  put_u32(out, subscription_id);
  put_u64(out, to_ns(t_s));
  out += payload;
  return out;
}

void ClientHub::foxglove_time(Session& s, double t_s) {
  if (s.last_time_sent_s >= 0.0 && std::abs(t_s - s.last_time_sent_s) < 0.05) return;  // ≤ 20 Hz
  s.last_time_sent_s = t_s;
  std::string out;
  out += static_cast<char>(0x02);
  put_u64(out, to_ns(t_s));
  send_telemetry(s, out, true);
}

void ClientHub::foxglove_events(Session& s, const std::vector<std::shared_ptr<const Event>>& events) {
  auto sub = s.subs.find("events");
  for (const auto& e : events) {
    if (e->session == s.id) {  // a command of this client failed when applied
      foxglove_status(s, 2, e->json);
    } else if (sub != s.subs.end()) {
      send_control_binary(s, foxglove_message(sub->second.foxglove_id, e->t_s, e->json));
    }
    if (s.closing) return;
  }
}

json ClientHub::foxglove_parameters(const WorldDescription& d, const std::vector<std::string>& names) const {
  const auto all = all_parameters(d);
  json list = json::array();
  if (names.empty()) {
    for (const auto& [n, v] : all) list.push_back(parameter(n, v));
  } else {
    for (const auto& n : names) {
      auto it = all.find(n);
      if (it != all.end()) list.push_back(parameter(n, it->second));
    }
  }
  return list;
}

void ClientHub::foxglove_description_changed(Session& s, const WorldDescription& old_d, const WorldDescription& d) {
  const auto before = channels_of(old_d), after = channels_of(d);
  json removed = json::array();
  std::vector<std::string> added;
  for (const auto& c : before)
    if (std::find(after.begin(), after.end(), c) == after.end()) {
      removed.push_back(channel_id(c));
      s.subs.erase(c);
    }
  for (const auto& c : after)
    if (std::find(before.begin(), before.end(), c) == before.end()) added.push_back(c);
  if (!removed.empty()) send_control(s, dump({{"op", "unadvertise"}, {"channelIds", removed}}));
  if (!added.empty()) send_control(s, dump(foxglove_advertisement(added)));

  if (s.parameter_updates) {  // changed values of the subscribed parameters
    const auto old_p = all_parameters(old_d), new_p = all_parameters(d);
    json changed = json::array();
    for (const auto& [n, v] : new_p) {
      if (!s.parameter_names.empty() &&
          std::find(s.parameter_names.begin(), s.parameter_names.end(), n) == s.parameter_names.end())
        continue;
      auto it = old_p.find(n);
      if (it == old_p.end() || it->second != v) changed.push_back(parameter(n, v));
    }
    if (!changed.empty()) send_control(s, dump({{"op", "parameterValues"}, {"parameters", changed}}));
  }
}

void ClientHub::foxglove_text(Session& s, std::string_view text, double now_s) {
  ++s.requests;
  ++stats_.requests;
  if (!s.bucket.take(now_s)) {
    ++stats_.rate_limited;
    send_error(s, nullptr, "", ErrorCode::RateLimited, "more than " +
                                                          std::to_string(static_cast<int>(opt_.requests_per_s)) +
                                                          " requests per second: slow down");
    return;
  }
  json m = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (m.is_discarded() || !m.is_object() || !m.contains("op") || !m["op"].is_string()) {
    send_error(s, nullptr, "", ErrorCode::ParseError, "expected a JSON object with a string \"op\"");
    return;
  }
  const std::string op = m["op"].get<std::string>();
  try {
    const JsonFields f(m, op, /*top_level=*/true);
    auto uint_array = [&](const char* key) {
      const json& a = f.raw(key);
      if (!a.is_array()) f.fail(ErrorCode::InvalidField, key, "expected an array");
      std::vector<uint32_t> out;
      for (const auto& x : a) {
        if (!x.is_number_unsigned() || x.get<uint64_t>() > 0xffffffffull)
          f.fail(ErrorCode::InvalidField, key, "expected unsigned 32-bit integers");
        out.push_back(x.get<uint32_t>());
      }
      return out;
    };
    auto string_array = [&](const char* key) {
      const json& a = f.raw(key);
      if (!a.is_array()) f.fail(ErrorCode::InvalidField, key, "expected an array of strings");
      std::vector<std::string> out;
      for (const auto& x : a) {
        if (!x.is_string()) f.fail(ErrorCode::InvalidField, key, "expected an array of strings");
        out.push_back(x.get<std::string>());
      }
      return out;
    };
    auto request_id = [&]() -> std::string {
      if (!m.contains("id")) return "";
      if (!m["id"].is_string()) f.fail(ErrorCode::InvalidField, "id", "expected a string");
      return m["id"].get<std::string>().substr(0, 128);
    };

    if (op == "subscribe") {
      const json& subs = f.raw("subscriptions");
      if (!subs.is_array()) f.fail(ErrorCode::InvalidField, "subscriptions", "expected an array");
      // validate all first: all-or-nothing
      std::vector<std::pair<uint32_t, std::string>> todo;
      for (const auto& x : subs) {
        const JsonFields sf(x, "subscribe.subscriptions[]");
        const auto sid = static_cast<uint32_t>(sf.integer("id", 0, 0xffffffffll));
        const auto cid = static_cast<uint32_t>(sf.integer("channelId", 0, 0xffffffffll));
        std::string channel;
        for (const auto& c : channels_of(*description_))
          if (channel_id(c) == cid) channel = c;
        if (channel.empty())
          throw ProtocolError(ErrorCode::UnknownChannel, "subscribe: no channel " + std::to_string(cid));
        for (const auto& [ch, sub] : s.subs)
          if (sub.foxglove_id == sid)
            throw ProtocolError(ErrorCode::InvalidField,
                                "subscribe: subscription id " + std::to_string(sid) + " is in use");
        if (s.subs.count(channel))
          throw ProtocolError(ErrorCode::InvalidField, "subscribe: already subscribed to " + topic_of(channel));
        todo.emplace_back(sid, channel);
      }
      for (const auto& [sid, channel] : todo) {
        const double rate = channel == "events" ? 1000.0 : std::min(opt_.foxglove_rate_Hz, description_->telemetry_rate_Hz);
        add_subscription(s, channel, rate).foxglove_id = sid;
      }
    } else if (op == "unsubscribe") {
      for (uint32_t sid : uint_array("subscriptionIds"))
        for (auto it = s.subs.begin(); it != s.subs.end(); ++it)
          if (it->second.foxglove_id == sid) {
            s.subs.erase(it);
            break;
          }
    } else if (op == "advertise") {
      const json& chans = f.raw("channels");
      if (!chans.is_array()) f.fail(ErrorCode::InvalidField, "channels", "expected an array");
      std::vector<ClientChannel> todo;
      for (const auto& x : chans) {
        if (!x.is_object()) f.fail(ErrorCode::InvalidField, "channels", "expected objects");
        const JsonFields cf(x, "advertise.channels[]");
        ClientChannel c;
        c.id = static_cast<uint32_t>(cf.integer("id", 0, 0xffffffffll));
        c.topic = cf.string("topic", 64);
        const std::string encoding = cf.string("encoding", 64);
        if (encoding != "json")
          cf.fail(ErrorCode::InvalidField, "encoding", "only \"json\" is supported, got \"" + encoding + "\"");
        c.op = c.topic.size() > 1 ? c.topic.substr(1) : "";
        if (c.topic.front() != '/' || !is_control_op(c.op))
          cf.fail(ErrorCode::InvalidField, "topic",
                  "unsupported topic \"" + c.topic +
                      "\" (supported: /push, /impact, /avatar, /set_params, /trajectory, /disturbance, /world, /record, "
                      "/backend, /arm, /disarm, /land, /kill)");
        todo.push_back(c);
      }
      if (s.client_channels.size() + todo.size() > 64)
        throw ProtocolError(ErrorCode::InvalidField, "advertise: at most 64 client channels");
      for (auto& c : todo) s.client_channels[c.id] = c;
    } else if (op == "unadvertise") {
      for (uint32_t cid : uint_array("channelIds")) s.client_channels.erase(cid);
    } else if (op == "getParameters") {
      const auto names = string_array("parameterNames");
      json reply = {{"op", "parameterValues"}, {"parameters", foxglove_parameters(*service_.describe(), names)}};
      if (const std::string id = request_id(); !id.empty()) reply["id"] = id;
      send_control(s, dump(reply));
    } else if (op == "setParameters") {
      const std::string id = request_id();
      const auto d = service_.describe();
      if (!s.control)
        throw ProtocolError(ErrorCode::Unauthorized,
                            "setParameters: needs the server's token (connect with ?token=...)");
      const json& params = f.raw("parameters");
      if (!params.is_array() || params.empty())
        f.fail(ErrorCode::InvalidField, "parameters", "expected a non-empty array");
      // one patch per vehicle; every parameter validated before anything is submitted
      std::map<std::string, json> patches;
      std::vector<std::string> names;
      for (const auto& p : params) {
        const JsonFields pf(p, "setParameters.parameters[]");
        const std::string name = pf.string("name", 256);
        if (!p.contains("value") || p["value"].is_null())
          throw ProtocolError(ErrorCode::InvalidField, "setParameters: " + name + ": a value is required");
        auto split = split_parameter_name(*d, name);
        if (!split || !is_tunable_section(split->second.front()))
          throw ProtocolError(ErrorCode::UnknownField, "setParameters: unknown parameter \"" + name +
                                                           "\" (expected <vehicle>.<section>.<key> with section " +
                                                           kSectionList + ")");
        json* node = &patches[split->first];
        for (const auto& k : split->second) node = &(*node)[k];
        *node = p["value"];
        names.push_back(name);
      }
      std::vector<SetParamsCommand> cmds;
      for (auto& [vehicle, patch] : patches) {
        const VehicleDescription* v = d->find_vehicle(vehicle);
        SetParamsCommand c{vehicle, patch, apply_params_patch(patch, v->params, vehicle)};
        cmds.push_back(std::move(c));
      }
      for (auto& c : cmds) {
        SubmitResult r = service_.submit(CommandEnvelope{c, "set_params", s.id, id.empty() ? json() : json(id)});
        if (!r.ok) throw ProtocolError(r.code, "setParameters: " + r.message);
      }
      if (!id.empty()) {  // the values as they will be applied
        WorldDescription next = *d;
        for (const auto& c : cmds)
          for (auto& v : next.vehicles)
            if (v.name == c.vehicle) v.params = c.params;
        send_control(s, dump({{"op", "parameterValues"}, {"parameters", foxglove_parameters(next, names)}, {"id", id}}));
      }
    } else if (op == "subscribeParameterUpdates") {
      const auto names = string_array("parameterNames");
      s.parameter_updates = true;
      if (names.empty()) s.parameter_names.clear();
      for (const auto& n : names)
        if (std::find(s.parameter_names.begin(), s.parameter_names.end(), n) == s.parameter_names.end())
          s.parameter_names.push_back(n);
    } else if (op == "unsubscribeParameterUpdates") {
      const auto names = string_array("parameterNames");
      if (names.empty()) {
        s.parameter_updates = false;
        s.parameter_names.clear();
      }
      for (const auto& n : names)
        s.parameter_names.erase(std::remove(s.parameter_names.begin(), s.parameter_names.end(), n),
                                s.parameter_names.end());
      if (s.parameter_names.empty() && !names.empty()) s.parameter_updates = false;
    } else {
      throw ProtocolError(ErrorCode::UnknownOp, "unsupported op \"" + op.substr(0, 64) + "\"");
    }
  } catch (const ProtocolError& e) {
    send_error(s, nullptr, op, e.code(), e.what());
  } catch (const std::exception& e) {
    send_error(s, nullptr, op, ErrorCode::InternalError, std::string("internal error: ") + e.what());
  }
}

void ClientHub::foxglove_binary(Session& s, std::string_view bytes, double now_s) {
  ++s.requests;
  ++stats_.requests;
  if (!s.bucket.take(now_s)) {
    ++stats_.rate_limited;
    send_error(s, nullptr, "", ErrorCode::RateLimited, "clientPublish: rate limit exceeded");
    return;
  }
  if (bytes.empty() || static_cast<unsigned char>(bytes[0]) != 0x01) {
    send_error(s, nullptr, "", ErrorCode::InvalidRequest,
               "binary op " + std::to_string(bytes.empty() ? -1 : static_cast<unsigned char>(bytes[0])) +
                   " not supported (only client message data, 0x01)");
    return;
  }
  if (bytes.size() < 5) {
    send_error(s, nullptr, "", ErrorCode::InvalidRequest, "clientPublish: message shorter than 5 bytes");
    return;
  }
  const uint32_t cid = get_u32(bytes, 1);
  auto it = s.client_channels.find(cid);
  if (it == s.client_channels.end()) {
    send_error(s, nullptr, "", ErrorCode::UnknownChannel,
               "clientPublish: channel " + std::to_string(cid) + " was not advertised");
    return;
  }
  const std::string op = it->second.op;
  const std::string_view payload = bytes.substr(5);
  json req;
  try {
    req = json::parse(payload.begin(), payload.end());
  } catch (const json::out_of_range& e) {
    send_error(s, nullptr, op, ErrorCode::NumberOutOfRange, it->second.topic + ": " + e.what());
    return;
  } catch (const json::exception&) {
    send_error(s, nullptr, op, ErrorCode::ParseError, it->second.topic + ": payload is not JSON");
    return;
  }
  if (!req.is_object()) {
    send_error(s, nullptr, op, ErrorCode::InvalidRequest, it->second.topic + ": expected a JSON object");
    return;
  }
  if (req.contains("op") && req["op"] != op) {
    send_error(s, nullptr, op, ErrorCode::InvalidField, it->second.topic + ": op must be \"" + op + "\" or absent");
    return;
  }
  req.erase("op");
  req.erase("id");
  SubmitResult r = submit_control(s, op, req, json());
  if (!r.ok) send_error(s, nullptr, op, r.code, r.message);
}

}  // namespace phui::server
