// libFuzzer target: a whole client session of the websocket protocol, as the server's
// network thread sees it — ClientHub::on_text / on_binary / pump over a FakeSimulation
// (tests/server/fake_simulation.hpp), native `phui.v1` or Foxglove, with or without the
// control token. Covers the frame guards (nesting depth, ids, envelope), every observe
// and control op, subscriptions and the telemetry/event writers.
//   (frames) => (no crash, sanitizer report or leak; every text frame the server sends is
//               a JSON object; native: every request gets exactly one reply)
// Input: the first line picks the session: 'n' native observer, 'N' native with the token
// in the URL, 'f' / 'F' the same for Foxglove; then one frame per line ('\n'); a line that
// starts with '!' is sent as a binary frame (without the '!'). 200 Hz of sim time passes
// per frame; a snapshot is published and the hub pumped after each one.
// fuzz-seeds: tests/fuzz/corpus/fuzz_command_parser
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "server/client_hub.hpp"
#include "tests/fuzz/fuzz_support.hpp"
#include "tests/server/fake_simulation.hpp"

namespace srv = phui::server;
using nlohmann::json;
using phui::fuzz::check;

namespace {

constexpr const char* kToken = "fuzz-token";

struct Sent {
  std::vector<std::string> texts;
  std::size_t binaries = 0;
  bool closed = false;
};

class RecordingLink final : public srv::ClientLink {
 public:
  explicit RecordingLink(Sent& out) : out_(out) {}
  std::size_t buffered_bytes() const override { return 0; }  // a client that keeps up
  void send_text(const std::string& text) override { out_.texts.push_back(text); }
  void send_binary(const std::string&) override { ++out_.binaries; }
  void close(uint16_t, const std::string&) override { out_.closed = true; }

 private:
  Sent& out_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::size_t first_nl = in.find('\n');
  const std::string_view mode = in.substr(0, first_nl);
  const char m = mode.empty() ? 'n' : mode[0];
  const bool foxglove = m == 'f' || m == 'F';
  const bool token = m == 'N' || m == 'F';

  srv::testing::FakeSimulation sim;  // not started: snapshots are published below
  srv::HubOptions opt;
  opt.token = kToken;
  srv::ClientHub hub(sim, opt);
  Sent sent;
  double now_s = 0.0;
  const uint64_t id = hub.open(std::make_unique<RecordingLink>(sent),
                               foxglove ? srv::Protocol::Foxglove : srv::Protocol::Native,
                               token ? kToken : "", now_s);

  std::size_t requests = 0;
  std::size_t pos = first_nl == std::string_view::npos ? in.size() : first_nl + 1;
  while (pos < in.size() && !sent.closed) {
    std::size_t end = in.find('\n', pos);
    if (end == std::string_view::npos) end = in.size();
    const std::string_view frame = in.substr(pos, end - pos);
    pos = end + 1;
    now_s += 0.005;
    if (!frame.empty() && frame[0] == '!') hub.on_binary(id, frame.substr(1), now_s);
    else hub.on_text(id, frame, now_s);
    ++requests;
    sim.publish(now_s);
    hub.pump(now_s);
  }

  std::size_t replies = 0;
  for (const std::string& t : sent.texts) {
    const json j = json::parse(t, nullptr, /*allow_exceptions=*/false);
    check(!j.is_discarded() && j.is_object(), "the server sent a text frame that is not a JSON object", t.substr(0, 400));
    const auto ok = j.find("ok");
    const auto op = j.find("op");
    check((ok != j.end() && ok->is_boolean()) || (op != j.end() && op->is_string()),
          "a server message has neither a boolean ok nor a string op", t.substr(0, 400));
    if (ok != j.end()) {
      ++replies;
      if (!ok->get<bool>()) {
        const auto e = j.find("error");
        check(e != j.end() && e->is_object() && e->contains("code") && e->contains("message") &&
                  (*e)["message"].is_string() && !(*e)["message"].get_ref<const std::string&>().empty(),
              "an error reply without error.code and a message", t.substr(0, 400));
      }
    }
  }
  if (!foxglove && !sent.closed)
    check(replies == requests, "native: not exactly one reply per request",
          std::to_string(requests) + " requests, " + std::to_string(replies) + " replies");
  return 0;
}
