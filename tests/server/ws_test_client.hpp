#pragma once
// WsTestClient: a websocketpp client (client<config::asio_client>) on its own thread, for
// the server's integration tests. Collects every received frame; helpers wait (with a
// timeout) for a frame matching a predicate. Thread-safe.
#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace phui::server::testing {

struct Frame {
  bool binary = false;
  std::string data;
  nlohmann::json json;  // parsed text frames (discarded value if not JSON)
};

class WsTestClient {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::chrono::milliseconds kTimeout{5000};

  WsTestClient();
  ~WsTestClient();

  // Connects and waits for the handshake. Returns "" or why it failed ("http 403 ...").
  std::string connect(const std::string& url, const std::vector<std::string>& subprotocols = {},
                      const std::string& origin = "");
  std::string subprotocol() const;

  void send_text(const std::string& text);
  void send_binary(const std::string& bytes);
  void send_json(const nlohmann::json& j) { send_text(j.dump()); }

  // Sends `req` with a fresh numeric id and waits for the reply carrying that id.
  nlohmann::json request(nlohmann::json req, std::chrono::milliseconds timeout = kTimeout);

  // The first frame (from index `from` on) that matches; nullopt on timeout.
  std::optional<Frame> wait_for(const std::function<bool(const Frame&)>& match,
                                std::chrono::milliseconds timeout = kTimeout, std::size_t from = 0);
  // Waits until at least `n` frames match (returns how many matched at the end).
  std::size_t wait_count(const std::function<bool(const Frame&)>& match, std::size_t n,
                         std::chrono::milliseconds timeout = kTimeout);

  std::vector<Frame> frames() const;  // everything so far
  std::size_t frame_count() const;
  void clear();

  bool wait_closed(std::chrono::milliseconds timeout = kTimeout);
  bool closed() const;
  int close_code() const;  // the server's close code (remote), 0 if none

  void pause_reading();   // stop reading from the socket (a stuck client)
  void resume_reading();
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace phui::server::testing
