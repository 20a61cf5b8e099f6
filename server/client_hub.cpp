// ClientHub: sessions, send budgets, subscriptions and the pump. The two protocols'
// request handlers are in native_protocol.cpp and foxglove_protocol.cpp.
#include "server/client_hub.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "server/command_parser.hpp"

namespace phui::server {

namespace {
constexpr double kDueEpsilon_s = 1e-9;  // snapshot times are sums of physics steps
}

ClientHub::ClientHub(SimulationService& service, HubOptions options)
    : service_(service), opt_(std::move(options)), description_(service_.describe()) {}

ClientHub::~ClientHub() = default;

std::vector<std::string> ClientHub::channels_of(const WorldDescription& d) {
  std::vector<std::string> out = {"world", "events"};
  for (const auto& v : d.vehicles) out.push_back("vehicle/" + v.name);
  return out;
}

const Session* ClientHub::find(uint64_t session) const {
  auto it = sessions_.find(session);
  return it == sessions_.end() ? nullptr : &it->second;
}

HubStats ClientHub::stats() const {
  HubStats s = stats_;
  s.sessions = sessions_.size();
  return s;
}

bool ClientHub::check_token(std::string_view token) const {
  // constant time in the token's content
  if (opt_.token.empty() || token.size() != opt_.token.size()) return false;
  unsigned diff = 0;
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(token[i]) ^ static_cast<unsigned char>(opt_.token[i]);
  return diff == 0;
}

// ---- lifecycle ---------------------------------------------------------------------------

uint64_t ClientHub::open(std::unique_ptr<ClientLink> link, Protocol protocol, std::string_view token,
                         double now_s) {
  const uint64_t id = next_session_++;
  Session& s = sessions_[id];
  s.id = id;
  s.protocol = protocol;
  s.link = std::move(link);
  s.control = !token.empty() && check_token(token);
  s.bucket = TokenBucket(opt_.requests_per_s, opt_.request_burst);  // starts full
  s.last_events_flush_s = now_s - 1e9;
  s.event_cursor = service_.events().next_seq();
  s.description_version = description_->version;
  if (protocol == Protocol::Foxglove) foxglove_open(s);
  return id;
}

void ClientHub::close(uint64_t session) { sessions_.erase(session); }

void ClientHub::close_all(uint16_t code, const std::string& reason) {
  for (auto& [id, s] : sessions_) {
    if (s.closing) continue;
    s.closing = true;
    s.link->close(code, reason);
  }
}

void ClientHub::on_text(uint64_t session, std::string_view text, double now_s) {
  auto it = sessions_.find(session);
  if (it == sessions_.end() || it->second.closing) return;
  Session& s = it->second;
  if (s.protocol == Protocol::Native) native_text(s, text, now_s);
  else foxglove_text(s, text, now_s);
}

void ClientHub::on_binary(uint64_t session, std::string_view bytes, double now_s) {
  auto it = sessions_.find(session);
  if (it == sessions_.end() || it->second.closing) return;
  Session& s = it->second;
  if (s.protocol == Protocol::Native) native_binary(s);
  else foxglove_binary(s, bytes, now_s);
}

// ---- sending -------------------------------------------------------------------------------

bool ClientHub::control_room(Session& s) {
  if (s.closing) return false;
  if (s.link->buffered_bytes() > opt_.control_budget_bytes) {
    // not reading even its replies: a stuck client; drop it rather than queue
    s.closing = true;
    ++stats_.disconnected_slow;
    s.link->close(1008, "client is not reading (send budget exceeded)");
    return false;
  }
  return true;
}

bool ClientHub::send_control(Session& s, const std::string& text) {
  if (!control_room(s)) return false;
  s.link->send_text(text);
  stats_.bytes_sent += text.size();
  note_buffered(s);
  return true;
}

bool ClientHub::send_control_binary(Session& s, const std::string& bytes) {
  if (!control_room(s)) return false;
  s.link->send_binary(bytes);
  stats_.bytes_sent += bytes.size();
  note_buffered(s);
  return true;
}

void ClientHub::note_buffered(const Session& s) {
  stats_.max_buffered_bytes = std::max(stats_.max_buffered_bytes, s.link->buffered_bytes());
}

bool ClientHub::telemetry_room(const Session& s) const {
  return !s.closing && s.link->buffered_bytes() <= opt_.telemetry_budget_bytes;
}

void ClientHub::send_telemetry(Session& s, const std::string& frame, bool binary) {
  if (binary) s.link->send_binary(frame);
  else s.link->send_shared_text(frame);
  stats_.bytes_sent += frame.size();
  note_buffered(s);
}

void ClientHub::send_error(Session& s, const nlohmann::json* id, const std::string& op, ErrorCode code,
                           const std::string& message) {
  ++s.errors;
  ++stats_.errors;
  if (s.protocol == Protocol::Foxglove) {
    foxglove_status(s, 2, std::string(to_string(code)) + ": " + message);
    return;
  }
  nlohmann::json r = {{"ok", false}};
  if (id && !id->is_null()) r["id"] = *id;
  if (!op.empty()) r["op"] = op;
  r["error"] = {{"code", to_string(code)}, {"message", message}};
  send_control(s, r.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

// ---- shared request handling -----------------------------------------------------------------

Subscription& ClientHub::add_subscription(Session& s, const std::string& channel, double rate_Hz) {
  const auto d = service_.describe();
  const auto channels = channels_of(*d);
  if (std::find(channels.begin(), channels.end(), channel) == channels.end()) {
    if (channel.rfind("vehicle/", 0) == 0)
      throw ProtocolError(ErrorCode::UnknownVehicle,
                          "subscribe.channel: no vehicle \"" + channel.substr(8) + "\"");
    throw ProtocolError(ErrorCode::UnknownChannel,
                        "subscribe.channel: unknown channel \"" + channel.substr(0, 80) +
                            "\" (channels: world, events, vehicle/<name>)");
  }
  auto it = s.subs.find(channel);
  if (it == s.subs.end()) {
    if (s.subs.size() >= opt_.max_subscriptions)
      throw ProtocolError(ErrorCode::InvalidField, "subscribe: at most " +
                                                       std::to_string(opt_.max_subscriptions) +
                                                       " subscriptions per client");
    it = s.subs.emplace(channel, Subscription{}).first;
    it->second.channel = channel;
  }
  Subscription& sub = it->second;
  sub.rate_Hz = rate_Hz;
  sub.epoch = ~0ull;  // (re)start decimation at the next snapshot
  return sub;
}

SubmitResult ClientHub::submit_control(Session& s, const std::string& op, const nlohmann::json& request,
                                       const nlohmann::json& id) {
  if (!s.control)
    return SubmitResult::refused(ErrorCode::Unauthorized,
                                 op + ": control operations need the server's token (hello/auth)");
  const auto d = service_.describe();
  try {
    CommandEnvelope env{parse_command(op, request, *d), op, s.id, id};
    return service_.submit(std::move(env));
  } catch (const ProtocolError& e) {
    return SubmitResult::refused(e.code(), e.what());
  }
}

// ---- pump ---------------------------------------------------------------------------------------

void ClientHub::pump(double now_s) {
  const auto d = service_.describe();
  if (d->version != description_->version) {
    auto old = description_;
    description_ = d;
    for (auto& [id, s] : sessions_) {
      if (s.closing) continue;
      if (s.protocol == Protocol::Native) native_description_changed(s, *d);
      else foxglove_description_changed(s, *old, *d);
      s.description_version = d->version;
    }
  }
  const auto snap = service_.latest();
  const uint64_t log_next = service_.events().next_seq();
  for (auto& [id, s] : sessions_) {
    if (s.closing) continue;
    deliver_events(s, log_next, now_s);
    if (s.closing) continue;
    deliver_telemetry(s, *snap);
  }
}

double ClientHub::phase_offset_s(uint64_t session, const std::string& channel, double rate_Hz) const {
  // Subscriptions made at the same moment would all fall due on the same snapshots and
  // be sent in one burst; spreading their phases over the snapshots of one period keeps
  // every pump short (lower latency for all). Deterministic per (session, channel);
  // at most 0.1 s, so the first frame is never long in coming.
  const double snap_period = 1.0 / description_->telemetry_rate_Hz;
  const auto slots = static_cast<uint64_t>(
      std::clamp(std::floor(1.0 / (rate_Hz * snap_period) + 1e-9), 1.0, std::floor(0.1 / snap_period) + 1.0));
  const uint64_t h = std::hash<std::string>{}(channel) ^ (session * 0x9E3779B97F4A7C15ull);
  return static_cast<double>(h % slots) * snap_period;
}

void ClientHub::deliver_telemetry(Session& s, const Snapshot& snap) {
  bool any = false;
  for (auto& [channel, sub] : s.subs) {
    if (channel == "events") continue;
    if (sub.epoch != snap.epoch) {  // new subscription, reset or scenario load: time restarts
      sub.epoch = snap.epoch;
      sub.next_due_s = snap.t_s + phase_offset_s(s.id, channel, sub.rate_Hz);
      sub.last_seq = 0;
    }
    if (snap.seq == sub.last_seq || snap.t_s + kDueEpsilon_s < sub.next_due_s) continue;
    if (!telemetry_room(s)) {  // latest-value semantics: skip, retry with the next snapshot
      ++sub.dropped;
      ++s.telemetry_dropped;
      ++stats_.telemetry_dropped;
      continue;
    }
    int vehicle = -1;
    if (channel != "world") {
      vehicle = snap.find_vehicle(channel.substr(8));
      if (vehicle < 0) continue;  // not in this snapshot (being added/removed)
    }
    const auto i = static_cast<std::size_t>(vehicle);
    if (s.protocol == Protocol::Native) {
      send_telemetry(s, vehicle < 0 ? snap.world_message() : snap.vehicle_message(i), false);
    } else {
      const std::string& payload = vehicle < 0 ? snap.world_json() : snap.vehicle_json(i);
      send_telemetry(s, foxglove_message(sub.foxglove_id, snap.t_s, payload), true);
    }
    any = true;
    ++sub.sent;
    ++s.telemetry_sent;
    ++stats_.telemetry_sent;
    sub.last_seq = snap.seq;
    // decimation on the sim-time grid: keeps the average rate exact even when snapshots
    // are not multiples of the period; resynchronise after a gap (drops, pause)
    const double period = 1.0 / sub.rate_Hz;
    sub.next_due_s += period;
    if (sub.next_due_s <= snap.t_s + kDueEpsilon_s) sub.next_due_s = snap.t_s + period;
  }
  if (any && s.protocol == Protocol::Foxglove) foxglove_time(s, snap.t_s);
}

void ClientHub::deliver_events(Session& s, uint64_t log_next, double now_s) {
  if (s.event_cursor >= log_next) return;
  auto sub = s.subs.find("events");
  const bool subscribed = sub != s.subs.end();
  if (subscribed && now_s - s.last_events_flush_s < 1.0 / sub->second.rate_Hz) return;  // capped
  std::vector<std::shared_ptr<const Event>> batch;
  const auto r = service_.events().read(s.event_cursor, opt_.max_events_per_batch, batch);
  s.event_cursor = r.next;
  std::vector<std::shared_ptr<const Event>> mine;
  for (auto& e : batch)
    if (e->session == s.id || (e->session == 0 && subscribed)) mine.push_back(std::move(e));
  const uint64_t dropped = subscribed ? r.dropped : 0;
  if (mine.empty() && dropped == 0) return;
  s.last_events_flush_s = now_s;
  stats_.events_sent += mine.size();
  if (s.protocol == Protocol::Native) native_events(s, mine, dropped);
  else foxglove_events(s, mine);
}

}  // namespace phui::server
