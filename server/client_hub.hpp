#pragma once
// ClientHub: every connected client's session and the two protocols spoken to them
// (native `phui.v1`: native_protocol.cpp; Foxglove WebSocket: foxglove_protocol.cpp),
// over any transport (ClientLink). ws_server.cpp feeds it websocketpp's events; tests
// can feed it directly.
//   (client frames, service) => replies, queued commands
//   (latest snapshot, new events, time) => telemetry and event frames within budgets
// Not thread-safe: every method runs on the network thread. It reads the world only
// through SimulationService (snapshots, description, events) and writes it only through
// SimulationService::submit.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/protocol_error.hpp"
#include "server/session.hpp"
#include "server/simulation_service.hpp"

namespace phui::server {

struct HubOptions {
  std::string token;                // the control token (clients without it only observe)
  std::string server_name = "phui";
  double requests_per_s = 50.0;     // per-client request rate limit (token bucket) ...
  double request_burst = 100.0;     // ... and its burst
  std::size_t telemetry_budget_bytes = 256u << 10;  // see session.hpp
  std::size_t control_budget_bytes = 1u << 20;
  double default_rate_Hz = 30.0;    // `subscribe` without rate_Hz
  double foxglove_rate_Hz = 50.0;   // Foxglove subscriptions have no rate field
  double min_rate_Hz = 0.1;
  std::size_t max_events_per_batch = 256;
  std::size_t max_subscriptions = 512;
  // reported in `hello` only (enforced by the transport)
  std::size_t max_message_bytes = 64u << 10;
  std::size_t max_clients = 64;
};

struct HubStats {
  std::size_t sessions = 0;
  uint64_t requests = 0, errors = 0, rate_limited = 0;
  uint64_t telemetry_sent = 0, telemetry_dropped = 0;
  uint64_t events_sent = 0;
  uint64_t disconnected_slow = 0;  // closed for exceeding the control budget
  uint64_t bytes_sent = 0;
  std::size_t max_buffered_bytes = 0;  // the most any client had queued (after a send)
};

class ClientHub {
 public:
  ClientHub(SimulationService& service, HubOptions options);
  ~ClientHub();
  ClientHub(const ClientHub&) = delete;
  ClientHub& operator=(const ClientHub&) = delete;

  // A new client. `token` from the URL query (?token=...) or "" (then the client may
  // authenticate later with hello/auth). Returns the session id. Foxglove clients get
  // serverInfo and advertise right away.
  uint64_t open(std::unique_ptr<ClientLink> link, Protocol protocol, std::string_view token,
                double now_s);
  void close(uint64_t session);  // the transport closed (no more sends)
  void on_text(uint64_t session, std::string_view text, double now_s);
  void on_binary(uint64_t session, std::string_view bytes, double now_s);

  // Delivers what is due to every client: telemetry from the latest snapshot (decimated
  // per subscription, within budget), new events, description changes, Foxglove time.
  void pump(double now_s);

  // Asks every client to close (server shutdown).
  void close_all(uint16_t code, const std::string& reason);

  std::size_t size() const { return sessions_.size(); }
  HubStats stats() const;
  const Session* find(uint64_t session) const;
  const HubOptions& options() const { return opt_; }

  // The channels of a world: "world", "events", "vehicle/<name>"...
  static std::vector<std::string> channels_of(const WorldDescription& d);

 private:
  // ---- sending (budgets) ----
  // false, and the client dropped, when it is not reading even its replies
  bool control_room(Session& s);
  bool send_control(Session& s, const std::string& text);            // replies, events
  bool send_control_binary(Session& s, const std::string& bytes);
  bool telemetry_room(const Session& s) const;
  void send_telemetry(Session& s, const std::string& frame, bool binary);
  void note_buffered(const Session& s);
  void send_error(Session& s, const nlohmann::json* id, const std::string& op, ErrorCode code,
                  const std::string& message);

  // ---- shared request handling ----
  bool check_token(std::string_view token) const;
  // subscribe/unsubscribe bookkeeping shared by both protocols; throws ProtocolError
  Subscription& add_subscription(Session& s, const std::string& channel, double rate_Hz);
  SubmitResult submit_control(Session& s, const std::string& op, const nlohmann::json& request,
                              const nlohmann::json& id);

  // ---- pump parts ----
  void deliver_telemetry(Session& s, const Snapshot& snap);
  double phase_offset_s(uint64_t session, const std::string& channel, double rate_Hz) const;
  void deliver_events(Session& s, uint64_t log_next, double now_s);
  void on_description_changed(const WorldDescription& d);

  // ---- native protocol (native_protocol.cpp) ----
  void native_text(Session& s, std::string_view text, double now_s);
  void native_binary(Session& s);
  nlohmann::json native_request(Session& s, const std::string& op, const nlohmann::json& req,
                                const nlohmann::json& id);
  void native_events(Session& s, const std::vector<std::shared_ptr<const Event>>& events,
                     uint64_t dropped);
  void native_description_changed(Session& s, const WorldDescription& d);

  // ---- Foxglove protocol (foxglove_protocol.cpp) ----
  void foxglove_open(Session& s);
  void foxglove_text(Session& s, std::string_view text, double now_s);
  void foxglove_binary(Session& s, std::string_view bytes, double now_s);
  void foxglove_status(Session& s, int level, const std::string& message, const std::string& id = "");
  std::string foxglove_message(uint32_t subscription_id, double t_s, const std::string& payload) const;
  void foxglove_events(Session& s, const std::vector<std::shared_ptr<const Event>>& events);
  void foxglove_time(Session& s, double t_s);
  void foxglove_description_changed(Session& s, const WorldDescription& old_d, const WorldDescription& d);
  nlohmann::json foxglove_advertisement(const std::vector<std::string>& channels);
  nlohmann::json foxglove_parameters(const WorldDescription& d, const std::vector<std::string>& names) const;
  uint32_t channel_id(const std::string& channel);  // stable Foxglove channel id

  SimulationService& service_;
  HubOptions opt_;
  std::map<uint64_t, Session> sessions_;
  uint64_t next_session_ = 1;
  std::shared_ptr<const WorldDescription> description_;  // as of the last pump
  std::map<std::string, uint32_t> channel_ids_;
  uint32_t next_channel_id_ = 1;
  HubStats stats_;
};

}  // namespace phui::server
