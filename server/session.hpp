#pragma once
// Session: the server's state of one connected client — protocol, authorisation, rate
// limit, subscriptions with their decimation state, event cursor — and ClientLink, the
// transport side it sends through. Sessions live on the network thread only.
//
// Send budgets (a slow or stuck client never slows the world or other clients):
//   telemetry — sent only while the link's unsent bytes are below telemetry_budget;
//               otherwise the frame is skipped and the next snapshot is tried instead
//               (latest-value semantics: nothing stale is ever queued);
//   replies and events — have priority (they pass while telemetry is held back) but are
//               bounded too: past control_budget the client is not reading at all and
//               is disconnected (close code 1008).
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/token_bucket.hpp"

namespace phui::server {

// The transport of one client (websocketpp in ws_server.cpp; a recorder in tests).
// Called on the network thread only.
class ClientLink {
 public:
  virtual ~ClientLink() = default;
  // bytes accepted by send_*() and not yet handed to the socket
  virtual std::size_t buffered_bytes() const = 0;
  virtual void send_text(const std::string& text) = 0;
  // Telemetry text that other clients may be sent in the same ClientHub::pump: the
  // transport may frame it once and share the frame (`text` outlives the pump).
  virtual void send_shared_text(const std::string& text) { send_text(text); }
  virtual void send_binary(const std::string& bytes) = 0;
  virtual void close(uint16_t code, const std::string& reason) = 0;
};

enum class Protocol { Native, Foxglove };

// One subscribed channel.
struct Subscription {
  std::string channel;      // "world", "vehicle/<name>", "events"
  double rate_Hz = 30.0;    // requested rate (sim time); events: max batches per second
  double next_due_s = 0.0;  // sim time of the next frame
  uint64_t epoch = ~0ull;   // snapshot epoch next_due_s refers to
  uint64_t last_seq = 0;    // last snapshot sent (never send one twice)
  uint32_t foxglove_id = 0; // Foxglove subscription id (Foxglove sessions)
  uint64_t sent = 0, dropped = 0;
};

// A channel the client advertised for clientPublish (Foxglove).
struct ClientChannel {
  uint32_t id = 0;
  std::string topic;  // "/push", "/impact", ... (a control op)
  std::string op;
};

struct Session {
  uint64_t id = 0;
  Protocol protocol = Protocol::Native;
  std::unique_ptr<ClientLink> link;
  bool control = false;             // holds the token
  bool closing = false;             // close() requested: send nothing more
  TokenBucket bucket{50.0, 100.0};
  int limited_in_a_row = 0;         // rate-limited requests since the last accepted one
  std::map<std::string, Subscription> subs;  // by channel
  uint64_t event_cursor = 0;        // next EventLog seq to read
  uint64_t events_dropped = 0;      // overwritten before delivery (reported once)
  double last_events_flush_s = -1e9;  // wall clock, for the events rate cap
  uint64_t description_version = 0; // last description the client was told about
  // Foxglove
  std::map<uint32_t, ClientChannel> client_channels;
  bool parameter_updates = false;   // subscribed to parameter updates
  std::vector<std::string> parameter_names;  // subscribed names ([] = all)
  double last_time_sent_s = -1.0;   // sim time of the last `time` message
  // statistics
  uint64_t requests = 0, errors = 0, telemetry_sent = 0, telemetry_dropped = 0;
};

}  // namespace phui::server
