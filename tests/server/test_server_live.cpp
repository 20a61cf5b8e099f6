// End to end over websockets with the real world: `phui serve`'s parts (WorldRunner on
// its thread, WsServer) and a websocketpp client pushing a vehicle and watching the
// telemetry, as an operator in a browser would.
#include <gtest/gtest.h>

#include "server/default_scenario.hpp"
#include "server/world_runner.hpp"
#include "server/ws_server.hpp"
#include "ws_test_client.hpp"

#include <thread>

namespace phui::server::testing {
namespace {

using json = nlohmann::json;

Vec3 vec(const json& j) { return Vec3(j[0].get<double>(), j[1].get<double>(), j[2].get<double>()); }
Mat3 rot(const json& q) {
  return Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>()).toRotationMatrix();
}
bool is_telemetry(const Frame& f, const std::string& ch) {
  return f.json.is_object() && f.json.value("op", "") == "telemetry" && f.json.value("channel", "") == ch;
}

class LiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    WorldRunnerOptions wo;
    wo.speed = 2.0;  // twice real time keeps the test short; pacing is the runner's job
    auto r = WorldRunner::create(default_serve_scenario(), wo);
    ASSERT_TRUE(r.ok()) << r.error();
    runner = std::move(r).value();
    ServerOptions so;
    so.port = 0;
    so.hub.token = "secret";
    server = std::make_unique<WsServer>(*runner, so);
    ASSERT_EQ(server->start(), "");
    runner->start();
  }
  void TearDown() override {
    server->stop();
    runner->stop();
  }
  std::string url() const { return "ws://127.0.0.1:" + std::to_string(server->port()) + "/"; }
  std::unique_ptr<WorldRunner> runner;
  std::unique_ptr<WsServer> server;
};

TEST_F(LiveTest, PushOnS3ActivatesItAndTheObserverSeesFintAlongN3Within100ms) {
  WsTestClient observer, operator_;
  ASSERT_EQ(observer.connect(url()), "");
  ASSERT_EQ(operator_.connect(url() + "?token=secret"), "");
  json hello = observer.request({{"op", "hello"}});
  ASSERT_TRUE(hello["ok"].get<bool>());
  EXPECT_FALSE(hello["control"].get<bool>());
  const json& s3 = hello["world"]["vehicles"][0]["ring"]["sensors"][2];
  ASSERT_EQ(s3["number"], 3);
  const Vec3 N3_B = vec(s3["normal_B"]);
  ASSERT_TRUE(observer.request({{"op", "subscribe"}, {"channel", "vehicle/uav1"}, {"rate_Hz", 50}})["ok"].get<bool>());
  ASSERT_TRUE(observer.request({{"op", "subscribe"}, {"channel", "events"}})["ok"].get<bool>());

  // the observer may not push
  EXPECT_EQ(observer.request({{"op", "push"}, {"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2}, {"duration_s", 1}})["error"]["code"],
            "unauthorized");
  json r = operator_.request({{"op", "push"}, {"vehicle", "uav1"}, {"sensor", 3}, {"force_N", 2.0}, {"duration_s", 1.0}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();

  // the button event names s3
  auto ev = observer.wait_for([](const Frame& f) {
    if (f.json.value("op", "") != "events") return false;
    for (const auto& e : f.json["events"])
      if (e["type"] == "button" && e["vehicle"] == "uav1" && e["sensor"] == 3 && e["active"] == true) return true;
    return false;
  }, std::chrono::seconds(10));
  ASSERT_TRUE(ev) << "s3 never activated";
  // ...and within 100 ms of sim time after the first frame showing s3 active, the
  // observer's telemetry has F̂_int along R N_3 (the split attributes it to s3 alone)
  auto aligned = observer.wait_for([&](const Frame& f) {
    if (!is_telemetry(f, "vehicle/uav1")) return false;
    const json& d = f.json["data"];
    if (!d["measured"]["buttons"][2].get<bool>()) return false;
    const Vec3 F = vec(d["stack"]["F_int_W_N"]);
    const Vec3 N = rot(d["truth"]["q_WB_wxyz"]) * N3_B;
    return F.norm() > 0 && F.dot(N) / F.norm() > 0.99;
  }, std::chrono::seconds(10));
  ASSERT_TRUE(aligned);
  double t_first_active = -1.0;
  for (const auto& f : observer.frames())
    if (is_telemetry(f, "vehicle/uav1") && f.json["data"]["measured"]["buttons"][2].get<bool>()) {
      t_first_active = f.json["t_s"].get<double>();
      break;
    }
  EXPECT_LE(aligned->json["t_s"].get<double>() - t_first_active, 0.100 + 1e-9);

  // the observer's stream ran at its 50 Hz in sim time throughout
  std::vector<double> t;
  for (const auto& f : observer.frames())
    if (is_telemetry(f, "vehicle/uav1")) t.push_back(f.json["t_s"].get<double>());
  ASSERT_GE(t.size(), 10u);
  EXPECT_NEAR(static_cast<double>(t.size() - 1) / (t.back() - t.front()), 50.0, 5.0);
}

TEST_F(LiveTest, SetParamsOverTheWireReachesTheStack) {
  WsTestClient c;
  ASSERT_EQ(c.connect(url() + "?token=secret"), "");
  json r = c.request({{"op", "set_params"}, {"vehicle", "uav2"}, {"params", {{"admittance", {{"sigma_Npm", 0.5}}}}}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  ASSERT_TRUE(c.wait_for([](const Frame& f) { return f.json.value("op", "") == "world_changed"; }));
  json p = c.request({{"op", "get_params"}, {"vehicle", "uav2"}});
  EXPECT_EQ(p["params"]["admittance"]["sigma_Npm"], json::array({0.5, 0.5, 0.5}));
  // the world's own definition of the vehicle has it (what its stack runs with)
  EXPECT_EQ(runner->describe()->find_vehicle("uav2")->params.admittance.sigma_Npm, Vec3::Constant(0.5));
  // pause and single-step through the protocol: exactly N physics steps
  ASSERT_TRUE(c.request({{"op", "world"}, {"action", "pause"}})["ok"].get<bool>());
  for (int i = 0; i < 200 && !runner->latest()->world.paused; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const double t0 = runner->latest()->t_s;
  ASSERT_TRUE(c.request({{"op", "world"}, {"action", "step"}, {"steps", 100}})["ok"].get<bool>());
  for (int i = 0; i < 400 && runner->latest()->t_s < t0 + 0.1 - 1e-9; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_NEAR(runner->latest()->t_s, t0 + 0.1, 1e-9);
}

}  // namespace
}  // namespace phui::server::testing
