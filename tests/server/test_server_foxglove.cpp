// The Foxglove WebSocket protocol, from the C++ side (the Node test drives the npm
// FoxgloveClient): serverInfo and advertise on connect, binary message data with the
// subscription id and sim timestamps, time, parameters, clientPublish, status on errors.
#include <gtest/gtest.h>

#include <cstring>
#include <set>
#include <thread>

#include "server_fixture.hpp"

namespace phui::server::testing {
namespace {

using json = nlohmann::json;

uint32_t u32(const std::string& b, std::size_t at) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}
uint64_t u64(const std::string& b, std::size_t at) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(static_cast<unsigned char>(b[at + i])) << (8 * i);
  return v;
}
std::string client_message(uint32_t channel, const std::string& payload) {
  std::string m(1, '\x01');
  for (int i = 0; i < 4; ++i) m += static_cast<char>((channel >> (8 * i)) & 0xff);
  return m + payload;
}
bool is_op(const Frame& f, const std::string& op) { return f.json.is_object() && f.json.value("op", "") == op; }

class FoxgloveTest : public ServerTest {
 protected:
  std::unique_ptr<WsTestClient> fox(const std::string& query = "", const char* sub = "foxglove.websocket.v1") {
    auto c = std::make_unique<WsTestClient>();
    EXPECT_EQ(c->connect(url(query), {sub}), "");
    EXPECT_EQ(c->subprotocol(), sub);
    return c;
  }
  // channel id by topic, from the advertisement
  static uint32_t channel(const WsTestClient& c, const std::string& topic) {
    for (const auto& f : c.frames())
      if (is_op(f, "advertise"))
        for (const auto& ch : f.json["channels"])
          if (ch["topic"] == topic) return ch["id"].get<uint32_t>();
    return 0;
  }
};

TEST_F(FoxgloveTest, ServerInfoAndAdvertisementOnConnect) {
  start();
  auto c = fox();
  auto info = c->wait_for([](const Frame& f) { return is_op(f, "serverInfo"); });
  ASSERT_TRUE(info);
  EXPECT_EQ(info->json["name"], "phui");
  for (const char* cap : {"clientPublish", "parameters", "parametersSubscribe", "time"})
    EXPECT_NE(std::find(info->json["capabilities"].begin(), info->json["capabilities"].end(), cap),
              info->json["capabilities"].end())
        << cap;
  EXPECT_EQ(info->json["supportedEncodings"], json::array({"json"}));
  auto adv = c->wait_for([](const Frame& f) { return is_op(f, "advertise"); });
  ASSERT_TRUE(adv);
  std::set<std::string> topics;
  for (const auto& ch : adv->json["channels"]) {
    topics.insert(ch["topic"]);
    EXPECT_EQ(ch["encoding"], "json");
    EXPECT_EQ(ch["schemaEncoding"], "jsonschema");
    const json schema = json::parse(ch["schema"].get<std::string>());  // a JSON Schema document
    EXPECT_EQ(schema["type"], "object");
  }
  EXPECT_EQ(topics, (std::set<std::string>{"/world", "/events", "/vehicle/alpha", "/vehicle/beta"}));
  // the newer subprotocol name works too
  auto sdk = fox("", "foxglove.sdk.v1");
  EXPECT_TRUE(sdk->wait_for([](const Frame& f) { return is_op(f, "serverInfo"); }));
}

TEST_F(FoxgloveTest, SubscriptionsGetBinaryMessagesStampedWithSimTime) {
  start();
  auto c = fox();
  ASSERT_TRUE(c->wait_for([](const Frame& f) { return is_op(f, "advertise"); }));
  const uint32_t alpha = channel(*c, "/vehicle/alpha");
  c->send_json({{"op", "subscribe"}, {"subscriptions", {{{"id", 0}, {"channelId", alpha}}}}});
  auto is_msg = [](const Frame& f) { return f.binary && !f.data.empty() && f.data[0] == 0x01; };
  ASSERT_GE(c->wait_count(is_msg, 20), 20u);
  bool saw_time = false;
  for (const auto& f : c->frames()) {
    if (f.binary && f.data[0] == 0x02) {
      saw_time = true;
      EXPECT_EQ(f.data.size(), 9u);
    }
    if (!is_msg(f)) continue;
    EXPECT_EQ(u32(f.data, 1), 0u);  // our subscription id
    const json payload = json::parse(f.data.substr(13));
    EXPECT_EQ(payload["name"], "alpha");
    // the timestamp is the frame's sim time in ns
    EXPECT_EQ(u64(f.data, 5), static_cast<uint64_t>(std::llround(payload["t_s"].get<double>() * 1e9)));
  }
  EXPECT_TRUE(saw_time);
  // unsubscribing stops them
  c->send_json({{"op", "unsubscribe"}, {"subscriptionIds", {0}}});
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  const std::size_t n = c->frame_count();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto frames = c->frames();
  std::size_t after = 0;
  for (std::size_t i = n; i < frames.size(); ++i) after += is_msg(frames[i]);
  EXPECT_EQ(after, 0u);
}

TEST_F(FoxgloveTest, ParametersMapVehicleParamsAndNeedTheToken) {
  start();
  auto c = fox();
  c->send_json({{"op", "getParameters"}, {"parameterNames", {"alpha.admittance.sigma_Npm", "beta.splitter.solver"}}, {"id", "g1"}});
  auto pv = c->wait_for([](const Frame& f) { return is_op(f, "parameterValues"); });
  ASSERT_TRUE(pv);
  EXPECT_EQ(pv->json["id"], "g1");
  ASSERT_EQ(pv->json["parameters"].size(), 2u);
  EXPECT_EQ(pv->json["parameters"][0]["name"], "alpha.admittance.sigma_Npm");
  EXPECT_EQ(pv->json["parameters"][0]["value"], json::array({0.0, 0.0, 0.0}));
  EXPECT_EQ(pv->json["parameters"][0]["type"], "float64_array");
  EXPECT_EQ(pv->json["parameters"][1]["value"], "fast");

  // without the token: a status error, nothing queued
  c->send_json({{"op", "setParameters"}, {"parameters", {{{"name", "alpha.admittance.sigma_Npm"}, {"value", 0.5}}}}});
  auto st = c->wait_for([](const Frame& f) { return is_op(f, "status"); });
  ASSERT_TRUE(st);
  EXPECT_EQ(st->json["level"], 2);
  EXPECT_NE(st->json["message"].get<std::string>().find("unauthorized"), std::string::npos);
  EXPECT_TRUE(sim->commands().empty());

  // with ?token=: validated, queued, answered with the values as they will be applied
  auto ctl = fox("?token=secret");
  ctl->send_json({{"op", "subscribeParameterUpdates"}, {"parameterNames", {"alpha.admittance.sigma_Npm"}}});
  ctl->send_json({{"op", "setParameters"},
                  {"parameters", {{{"name", "alpha.admittance.sigma_Npm"}, {"value", 0.5}}}},
                  {"id", "s1"}});
  auto reply = ctl->wait_for([](const Frame& f) { return is_op(f, "parameterValues") && f.json.value("id", "") == "s1"; });
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->json["parameters"][0]["value"], json::array({0.5, 0.5, 0.5}));
  ASSERT_EQ(sim->commands().size(), 1u);
  EXPECT_EQ(std::get<SetParamsCommand>(sim->commands()[0].command).params.admittance.sigma_Npm, Vec3::Constant(0.5));
  // the change is pushed to parameter subscribers once the world has it
  auto update = ctl->wait_for([](const Frame& f) { return is_op(f, "parameterValues") && !f.json.contains("id"); });
  ASSERT_TRUE(update);
  EXPECT_EQ(update->json["parameters"][0]["name"], "alpha.admittance.sigma_Npm");

  // a bad value or name: refused as a whole, named in the status
  ctl->clear();
  ctl->send_json({{"op", "setParameters"},
                  {"parameters",
                   {{{"name", "alpha.admittance.delta_Nspm"}, {"value", 2.0}}, {{"name", "alpha.admittance.t_f_s"}, {"value", -1}}}}});
  auto bad = ctl->wait_for([](const Frame& f) { return is_op(f, "status"); });
  ASSERT_TRUE(bad);
  EXPECT_NE(bad->json["message"].get<std::string>().find("t_f_s"), std::string::npos);
  ctl->send_json({{"op", "setParameters"}, {"parameters", {{{"name", "alpha.mass_kg"}, {"value", 2.0}}}}});
  EXPECT_TRUE(ctl->wait_for([](const Frame& f) { return is_op(f, "status") && f.json["message"].get<std::string>().find("unknown parameter") != std::string::npos; }));
  EXPECT_EQ(sim->commands().size(), 1u);
}

TEST_F(FoxgloveTest, ClientPublishOnPushIsAPush) {
  start();
  auto c = fox("?token=secret");
  c->send_json({{"op", "advertise"}, {"channels", {{{"id", 7}, {"topic", "/push"}, {"encoding", "json"}, {"schemaName", "phui.Push"}}}}});
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  c->send_binary(client_message(7, R"({"vehicle":"beta","sensor":5,"force_N":1.5,"duration_s":0.5})"));
  for (int i = 0; i < 100 && sim->commands().empty(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(sim->commands().size(), 1u);
  const AvatarActCommand a = std::get<AvatarActCommand>(sim->commands()[0].command);  // a copy: commands() returns by value
  EXPECT_EQ(a.vehicle, "beta");
  EXPECT_EQ(a.sensor, 5);
  EXPECT_EQ(a.force_N, 1.5);
  // errors come back as status messages
  c->send_binary(client_message(7, R"({"vehicle":"beta","sensor":55,"force_N":1.5,"duration_s":0.5})"));
  auto st = c->wait_for([](const Frame& f) { return is_op(f, "status"); });
  ASSERT_TRUE(st);
  EXPECT_NE(st->json["message"].get<std::string>().find("unknown_sensor"), std::string::npos);
  c->send_binary(client_message(99, "{}"));  // not advertised
  EXPECT_TRUE(c->wait_for([](const Frame& f) { return is_op(f, "status") && f.json["message"].get<std::string>().find("not advertised") != std::string::npos; }));
  c->send_json({{"op", "advertise"}, {"channels", {{{"id", 8}, {"topic", "/fly"}, {"encoding", "json"}, {"schemaName", "x"}}}}});
  EXPECT_TRUE(c->wait_for([](const Frame& f) { return is_op(f, "status") && f.json["message"].get<std::string>().find("unsupported topic") != std::string::npos; }));
  // without the token clientPublish is refused
  auto obs = fox();
  obs->send_json({{"op", "advertise"}, {"channels", {{{"id", 1}, {"topic", "/push"}, {"encoding", "json"}, {"schemaName", "p"}}}}});
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  obs->send_binary(client_message(1, R"({"vehicle":"beta","sensor":5,"force_N":1.5,"duration_s":0.5})"));
  EXPECT_TRUE(obs->wait_for([](const Frame& f) { return is_op(f, "status") && f.json["message"].get<std::string>().find("unauthorized") != std::string::npos; }));
  EXPECT_EQ(sim->commands().size(), 1u);
}

}  // namespace
}  // namespace phui::server::testing
