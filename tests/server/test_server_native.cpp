// The native protocol over real websockets, against a fake world: hello, subscriptions at
// the requested rate (in sim time), observation without the token, control with it.
#include <gtest/gtest.h>

#include <thread>

#include "server_fixture.hpp"

namespace phui::server::testing {
namespace {

using json = nlohmann::json;

TEST_F(ServerTest, HelloDescribesTheWorldAndWhetherTheClientMayControl) {
  start();
  auto c = client();
  EXPECT_EQ(c->subprotocol(), "");  // none offered: native protocol

  json r = c->request({{"op", "hello"}});
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(r["server"]["protocol"], "phui.v1");
  EXPECT_FALSE(r["control"].get<bool>());
  ASSERT_EQ(r["world"]["vehicles"].size(), 2u);
  EXPECT_EQ(r["world"]["vehicles"][0]["name"], "alpha");
  // the paper's ring: 8 buttons at L = 0.34 m, inward normals N_i = -p_i / L
  const json& ring = r["world"]["vehicles"][0]["ring"];
  ASSERT_EQ(ring["sensors"].size(), 8u);
  for (const json& s : ring["sensors"]) {
    const Vec3 p(s["position_B_m"][0], s["position_B_m"][1], s["position_B_m"][2]);
    const Vec3 n(s["normal_B"][0], s["normal_B"][1], s["normal_B"][2]);
    EXPECT_NEAR(p.norm(), 0.34, 1e-12);
    EXPECT_NEAR((n + p / 0.34).norm(), 0.0, 1e-12);
  }
  EXPECT_EQ(r["world"]["avatars"][0]["name"], "hand");
  EXPECT_EQ(r["limits"]["max_message_bytes"], 65536);

  json wrong = c->request({{"op", "hello"}, {"token", "guess"}});
  EXPECT_FALSE(wrong["ok"].get<bool>());
  EXPECT_EQ(wrong["error"]["code"], "unauthorized");

  json good = c->request({{"op", "hello"}, {"token", "secret"}, {"client", "gtest"}});
  ASSERT_TRUE(good["ok"].get<bool>()) << good.dump();
  EXPECT_TRUE(good["control"].get<bool>());
}

TEST_F(ServerTest, NativeSubprotocolIsSelectedWhenOffered) {
  start();
  auto c = client({"phui.v1"});
  EXPECT_EQ(c->subprotocol(), "phui.v1");
  EXPECT_TRUE(c->request({{"op", "ping"}})["ok"].get<bool>());
}

// Rate (frames per second of SIM time) of the telemetry frames of one channel.
double sim_rate_Hz(const std::vector<Frame>& frames, const std::string& channel, std::size_t* n_out = nullptr) {
  std::vector<double> t;
  for (const auto& f : frames)
    if (is_telemetry(f, channel)) t.push_back(f.json["t_s"].get<double>());
  if (n_out) *n_out = t.size();
  if (t.size() < 2) return 0.0;
  return static_cast<double>(t.size() - 1) / (t.back() - t.front());
}

TEST_F(ServerTest, SubscriptionsDeliverTheirOwnRatesMeasuredInSimTime) {
  start();  // snapshots every 4 ms of sim time (250 Hz)
  auto c = client();
  ASSERT_TRUE(c->request({{"op", "subscribe"}, {"channel", "vehicle/alpha"}, {"rate_Hz", 50}})["ok"].get<bool>());
  ASSERT_TRUE(c->request({{"op", "subscribe"}, {"channel", "world"}, {"rate_Hz", 30}})["ok"].get<bool>());
  ASSERT_GE(c->wait_count([](const Frame& f) { return is_telemetry(f, "world"); }, 60), 60u);
  const auto frames = c->frames();
  std::size_t n_alpha = 0, n_world = 0;
  const double alpha = sim_rate_Hz(frames, "vehicle/alpha", &n_alpha);
  const double world = sim_rate_Hz(frames, "world", &n_world);
  EXPECT_NEAR(alpha, 50.0, 5.0) << n_alpha << " frames";
  EXPECT_NEAR(world, 30.0, 3.0) << n_world << " frames";

  // frames are in order, never repeated, and carry their channel's data
  double last_t = -1.0;
  for (const auto& f : frames) {
    if (!is_telemetry(f, "vehicle/alpha")) continue;
    const json& d = f.json["data"];
    EXPECT_EQ(d["name"], "alpha");
    EXPECT_GT(f.json["t_s"].get<double>(), last_t);
    last_t = f.json["t_s"].get<double>();
    // the fake puts vehicle i at (t, i, 1)
    EXPECT_NEAR(d["truth"]["p_W_m"][0].get<double>(), last_t, 1e-9);
    EXPECT_EQ(d["truth"]["p_W_m"][1].get<double>(), 0.0);
  }

  // unsubscribe stops the channel; a second unsubscribe is an error
  ASSERT_TRUE(c->request({{"op", "unsubscribe"}, {"channel", "vehicle/alpha"}})["ok"].get<bool>());
  json again = c->request({{"op", "unsubscribe"}, {"channel", "vehicle/alpha"}});
  EXPECT_EQ(again["error"]["code"], "not_subscribed");
  const std::size_t mark = c->frame_count();
  ASSERT_GE(c->wait_count([&](const Frame& f) { return is_telemetry(f, "world"); }, n_world + 10), n_world + 10);
  const auto later = c->frames();
  std::size_t alpha_after = 0;
  for (std::size_t i = mark; i < later.size(); ++i) alpha_after += is_telemetry(later[i], "vehicle/alpha");
  EXPECT_EQ(alpha_after, 0u);
}

TEST_F(ServerTest, ControlWithoutTheTokenIsRefusedWhileObservationContinues) {
  start();
  auto c = client();
  ASSERT_TRUE(c->request({{"op", "subscribe"}, {"channel", "vehicle/beta"}, {"rate_Hz", 100}})["ok"].get<bool>());
  const json push = {{"op", "push"}, {"vehicle", "alpha"}, {"sensor", 3}, {"force_N", 2.0}, {"duration_s", 1.0}};
  json r = c->request(push);
  EXPECT_FALSE(r["ok"].get<bool>());
  EXPECT_EQ(r["error"]["code"], "unauthorized");
  EXPECT_EQ(r["op"], "push");
  EXPECT_TRUE(sim->commands().empty());
  // still observing
  const std::size_t n = c->wait_count([](const Frame& f) { return is_telemetry(f, "vehicle/beta"); }, 1);
  EXPECT_GE(c->wait_count([](const Frame& f) { return is_telemetry(f, "vehicle/beta"); }, n + 20), n + 20);

  // with the token: accepted and queued as a typed command
  ASSERT_TRUE(c->request({{"op", "auth"}, {"token", "secret"}})["ok"].get<bool>());
  r = c->request(push);
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  const auto cmds = sim->commands();
  ASSERT_EQ(cmds.size(), 1u);
  const auto* act = std::get_if<AvatarActCommand>(&cmds[0].command);
  ASSERT_NE(act, nullptr);
  EXPECT_EQ(act->kind, AvatarActionKind::PushSensor);
  EXPECT_EQ(act->sensor, 3);
  EXPECT_EQ(act->vehicle, "alpha");
  EXPECT_EQ(act->force_N, 2.0);
  EXPECT_EQ(cmds[0].op, "push");
  EXPECT_EQ(cmds[0].request_id, r["id"]);
}

TEST_F(ServerTest, TokenInTheUrlGrantsControl) {
  start();
  WsTestClient c;
  ASSERT_EQ(c.connect(url("?token=secret")), "");
  json r = c.request({{"op", "hello"}});
  EXPECT_TRUE(r["control"].get<bool>());
  WsTestClient bad;
  ASSERT_EQ(bad.connect(url("?token=nope")), "");
  EXPECT_FALSE(bad.request({{"op", "hello"}})["control"].get<bool>());
}

TEST_F(ServerTest, SetParamsIsValidatedQueuedAndAnnouncedAsAWorldChange) {
  start();
  auto c = client();
  ASSERT_TRUE(c->request({{"op", "auth"}, {"token", "secret"}})["ok"].get<bool>());
  json r = c->request({{"op", "set_params"},
                       {"vehicle", "beta"},
                       {"params", {{"admittance", {{"sigma_Npm", 0.5}}}, {"tracker", {{"feedforward_force", false}}}}}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  auto changed = c->wait_for([](const Frame& f) { return f.json.is_object() && f.json.value("op", "") == "world_changed"; });
  ASSERT_TRUE(changed);
  json p = c->request({{"op", "get_params"}, {"vehicle", "beta"}});
  ASSERT_TRUE(p["ok"].get<bool>());
  EXPECT_EQ(p["params"]["admittance"]["sigma_Npm"], json::array({0.5, 0.5, 0.5}));
  EXPECT_EQ(p["params"]["tracker"]["feedforward_force"], false);
  // the other vehicle is untouched
  json a = c->request({{"op", "get_params"}, {"vehicle", "alpha"}});
  EXPECT_EQ(a["params"]["admittance"]["sigma_Npm"], json::array({0.0, 0.0, 0.0}));
}

TEST_F(ServerTest, EventsReachSubscribersAndCommandFailuresReachTheirSender) {
  start();
  auto sub = client();
  auto other = client();
  ASSERT_TRUE(sub->request({{"op", "subscribe"}, {"channel", "events"}})["ok"].get<bool>());
  json hello = other->request({{"op", "hello"}});
  const uint64_t other_session = hello["session"].get<uint64_t>();
  sim->event("button", {{"vehicle", "alpha"}, {"sensor", 3}, {"active", true}, {"level", 1}});
  sim->event("command_failed", {{"op", "push"}, {"id", 7}, {"error", {{"code", "failed"}, {"message", "gone"}}}},
             other_session);
  auto is_events = [](const Frame& f) { return f.json.is_object() && f.json.value("op", "") == "events"; };
  auto ev = sub->wait_for([&](const Frame& f) { return is_events(f) && f.json["events"][0]["type"] == "button"; });
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->json["events"][0]["sensor"], 3);
  auto mine = other->wait_for(is_events);
  ASSERT_TRUE(mine);
  ASSERT_EQ(mine->json["events"].size(), 1u);  // not subscribed: only its own failure
  EXPECT_EQ(mine->json["events"][0]["type"], "command_failed");
  EXPECT_EQ(mine->json["events"][0]["id"], 7);
  // the subscriber never sees another client's command failure
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (const auto& f : sub->frames()) {
    if (!is_events(f)) continue;
    for (const auto& e : f.json["events"]) EXPECT_NE(e["type"], "command_failed");
  }
}

TEST_F(ServerTest, SpawnedAndRemovedVehiclesUpdateChannels) {
  start();
  auto c = client();
  ASSERT_TRUE(c->request({{"op", "auth"}, {"token", "secret"}})["ok"].get<bool>());
  ASSERT_TRUE(c->request({{"op", "subscribe"}, {"channel", "vehicle/beta"}})["ok"].get<bool>());
  json r = c->request({{"op", "world"}, {"action", "spawn_vehicle"}, {"vehicle", "gamma"}, {"position_W_m", {1, 2, 1}}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  ASSERT_TRUE(c->wait_for([](const Frame& f) { return f.json.value("op", "") == "world_changed"; }));
  ASSERT_TRUE(c->request({{"op", "subscribe"}, {"channel", "vehicle/gamma"}})["ok"].get<bool>());
  ASSERT_TRUE(c->wait_for([](const Frame& f) { return is_telemetry(f, "vehicle/gamma"); }));
  // removing beta ends its subscription, announced in world_changed
  c->clear();
  ASSERT_TRUE(c->request({{"op", "world"}, {"action", "remove_vehicle"}, {"vehicle", "beta"}})["ok"].get<bool>());
  auto ch = c->wait_for([](const Frame& f) { return f.json.value("op", "") == "world_changed"; });
  ASSERT_TRUE(ch);
  EXPECT_EQ(ch->json["unsubscribed"], json::array({"vehicle/beta"}));
  json again = c->request({{"op", "subscribe"}, {"channel", "vehicle/beta"}});
  EXPECT_EQ(again["error"]["code"], "unknown_vehicle");
}

}  // namespace
}  // namespace phui::server::testing
