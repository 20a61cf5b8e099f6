#pragma once
// A WsServer on an ephemeral loopback port over a FakeSimulation, for the integration
// tests. Token "secret".
#include <gtest/gtest.h>

#include <memory>
#include <string>

#include "fake_simulation.hpp"
#include "server/ws_server.hpp"
#include "ws_test_client.hpp"

namespace phui::server::testing {

inline ServerOptions test_options() {
  ServerOptions o;
  o.bind = "127.0.0.1";
  o.port = 0;
  o.hub.token = "secret";
  o.max_clients = 16;
  return o;
}

class ServerTest : public ::testing::Test {
 protected:
  void start(ServerOptions o = test_options()) {
    sim = std::make_unique<FakeSimulation>();
    server = std::make_unique<WsServer>(*sim, o);
    ASSERT_EQ(server->start(), "");
    ASSERT_GT(server->port(), 0);
    sim->start();
  }
  void TearDown() override {
    if (server) server->stop();
    if (sim) sim->stop();
  }
  std::string url(const std::string& query = "") const {
    return "ws://127.0.0.1:" + std::to_string(server->port()) + "/" + query;
  }
  // A connected native client.
  std::unique_ptr<WsTestClient> client(const std::vector<std::string>& subprotocols = {}) {
    auto c = std::make_unique<WsTestClient>();
    const std::string err = c->connect(url(), subprotocols);
    EXPECT_EQ(err, "");
    return c;
  }

  std::unique_ptr<FakeSimulation> sim;
  std::unique_ptr<WsServer> server;
};

inline bool is_telemetry(const Frame& f, const std::string& channel) {
  return f.json.is_object() && f.json.value("op", "") == "telemetry" && f.json.value("channel", "") == channel;
}

}  // namespace phui::server::testing
