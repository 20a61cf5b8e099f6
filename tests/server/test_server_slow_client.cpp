// A slow or stuck client never slows the world or the other clients, and what the server
// holds for it stays bounded: telemetry beyond the budget is dropped (latest value wins),
// and a client that does not even read its replies is disconnected.
#include <gtest/gtest.h>

#include <thread>

#include "server_fixture.hpp"

namespace phui::server::testing {
namespace {

using json = nlohmann::json;

constexpr std::size_t kTelemetryBudget = 64u << 10;
constexpr std::size_t kControlBudget = 256u << 10;

ServerOptions slow_options() {
  ServerOptions o = test_options();
  o.hub.telemetry_budget_bytes = kTelemetryBudget;
  o.hub.control_budget_bytes = kControlBudget;
  return o;
}

std::vector<double> telemetry_times(const WsTestClient& c, const std::string& channel) {
  std::vector<double> t;
  for (const auto& f : c.frames())
    if (is_telemetry(f, channel)) t.push_back(f.json["t_s"].get<double>());
  return t;
}

TEST_F(ServerTest, AStalledClientIsBoundedAndDoesNotDisturbOthers) {
  start(slow_options());  // the fake world runs 2x real time: 500 snapshots per wall second
  auto good = client();
  ASSERT_TRUE(good->request({{"op", "subscribe"}, {"channel", "vehicle/alpha"}, {"rate_Hz", 50}})["ok"].get<bool>());

  auto stalled = client();
  for (const char* ch : {"world", "vehicle/alpha", "vehicle/beta"})
    ASSERT_TRUE(stalled->request({{"op", "subscribe"}, {"channel", ch}, {"rate_Hz", 250}})["ok"].get<bool>());
  stalled->pause_reading();

  // until the socket buffers are full and the server starts dropping for it
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (server->stats().hub.telemetry_dropped < 2000 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const HubStats st = server->stats().hub;
  ASSERT_GE(st.telemetry_dropped, 2000u) << "the stalled client never hit its budget";
  // bounded: never more than the budget plus the frame that crossed it is queued
  EXPECT_LE(st.max_buffered_bytes, kTelemetryBudget + 16u * 1024u);

  // the good client kept its rate throughout: no stall (a server blocked on the stalled
  // client would leave a hole as long as the stall; 0.25 s of sim time = 125 ms of wall
  // time leaves room for scheduling on a loaded machine)
  const auto t = telemetry_times(*good, "vehicle/alpha");
  ASSERT_GE(t.size(), 20u);
  double max_gap = 0.0;
  for (std::size_t i = 1; i < t.size(); ++i) max_gap = std::max(max_gap, t[i] - t[i - 1]);
  EXPECT_LE(max_gap, 0.25);
  EXPECT_NEAR(static_cast<double>(t.size() - 1) / (t.back() - t.front()), 50.0, 5.0);

  // the stalled client recovers when it reads again, and gets fresh frames (latest value)
  const double t_now = sim->latest()->t_s;
  stalled->resume_reading();
  auto fresh = stalled->wait_for([&](const Frame& f) {
    return is_telemetry(f, "world") && f.json["t_s"].get<double>() >= t_now;
  }, std::chrono::seconds(10));
  EXPECT_TRUE(fresh);
}

// Small frames leave at once: every accepted socket has TCP_NODELAY in effect, read back
// from the socket (with Nagle on, a frame behind an unacknowledged one waits for the
// peer's delayed ACK, up to 40 ms on Linux)
TEST_F(ServerTest, EveryAcceptedSocketHasNagleOff) {
  start(test_options());
  auto a = client();
  auto b = client();
  ASSERT_TRUE(a->request({{"op", "hello"}})["ok"].get<bool>());
  ASSERT_TRUE(b->request({{"op", "hello"}})["ok"].get<bool>());
  EXPECT_EQ(server->stats().nodelay_sockets, 2u);
}

TEST_F(ServerTest, AClientThatDoesNotReadItsRepliesIsDisconnected) {
  start(slow_options());
  auto good = client();
  ASSERT_TRUE(good->request({{"op", "subscribe"}, {"channel", "world"}, {"rate_Hz", 50}})["ok"].get<bool>());
  auto stuck = client();
  for (const char* ch : {"world", "vehicle/alpha", "vehicle/beta"})
    ASSERT_TRUE(stuck->request({{"op", "subscribe"}, {"channel", ch}, {"rate_Hz", 250}})["ok"].get<bool>());
  stuck->pause_reading();
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (server->stats().hub.telemetry_dropped < 100 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  ASSERT_GE(server->stats().hub.telemetry_dropped, 100u);
  // its socket is full; every request now queues a reply the server cannot deliver
  // (~200-byte replies; fewer than the 2000 rate-limited requests in a row that count as
  // a flood, so this is the send budget at work, not the flood guard)
  const std::string pad(100, 'x');
  for (int i = 0; i < 1900; ++i) stuck->send_json({{"op", "ping"}, {"id", pad + std::to_string(i)}});
  const auto deadline2 = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (server->stats().hub.disconnected_slow == 0 && std::chrono::steady_clock::now() < deadline2)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const HubStats st = server->stats().hub;
  EXPECT_EQ(st.disconnected_slow, 1u);
  EXPECT_LE(st.max_buffered_bytes, kControlBudget + 4u * 1024u);
  // the good client is unaffected
  const std::size_t n = good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, 1);
  EXPECT_GE(good->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, n + 10), n + 10);
}

}  // namespace
}  // namespace phui::server::testing
