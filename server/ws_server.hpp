#pragma once
// WsServer: the network side of `phui serve` — one websocketpp endpoint (Boost.Asio) on
// its own thread, serving on one port
//   - websocket clients: subprotocol `phui.v1` or none => native protocol,
//     `foxglove.websocket.v1` / `foxglove.sdk.v1` => Foxglove (ClientHub);
//   - plain HTTP: the static files of the web client (StaticFiles).
// Handshake checks: Origin allow-list (browsers), max clients. Limits: message size
// (64 KiB: bigger frames close the connection with 1009), TCP_NODELAY, per-client request
// rate and send budgets (client_hub.hpp, session.hpp).
// Threads: start() spawns the network thread; everything the hub does runs on it. The
// service's notifier only posts a coalesced "pump" to that thread. Other methods are
// thread-safe.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "server/client_hub.hpp"
#include "server/simulation_service.hpp"

namespace phui::server {

struct ServerOptions {
  std::string bind = "127.0.0.1";
  uint16_t port = 8765;        // 0: an ephemeral port (see WsServer::port())
  std::string web_root;        // "" = no static files
  std::vector<std::string> allow_origins;  // beyond the defaults; "*" = any
  std::size_t max_clients = 64;
  std::size_t max_message_bytes = 64u << 10;
  double housekeeping_interval_s = 0.05;  // pump even without snapshots (paused world)
  long close_handshake_timeout_ms = 1000;
  HubOptions hub;  // token, rate limits, budgets (max_clients/max_message_bytes copied in)
};

struct ServerStats {
  HubStats hub;
  uint64_t rejected_origin = 0, rejected_full = 0, http_requests = 0;
  uint64_t nodelay_sockets = 0;  // accepted sockets with TCP_NODELAY in effect (read back)
};

class WsServer {
 public:
  WsServer(SimulationService& service, ServerOptions options);
  ~WsServer();  // stop()
  WsServer(const WsServer&) = delete;
  WsServer& operator=(const WsServer&) = delete;

  // Binds and starts serving on the network thread; "" on success, else why not.
  std::string start();
  // The bound port (after start(); resolves port 0).
  uint16_t port() const;
  // Closes every client (1001 going away), stops listening, joins the thread. Idempotent.
  void stop();

  // A snapshot of the counters (thread-safe; taken on the network thread).
  ServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace phui::server
