// websocketpp glue: handshake policy, HTTP files, framing limits, the network thread.
// Everything protocol-related is in ClientHub.
#include "server/ws_server.hpp"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <future>
#include <map>
#include <thread>
#include <unordered_map>

#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

#include "server/origin_policy.hpp"
#include "server/static_files.hpp"
#include "server/text_frame.hpp"

namespace phui::server {

namespace {

using Endpoint = websocketpp::server<websocketpp::config::asio>;
using ConnectionPtr = Endpoint::connection_ptr;
using websocketpp::connection_hdl;
namespace asio = websocketpp::lib::asio;

double steady_now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

// The value of `key` in a URL query ("a=1&token=xyz"), percent-decoded; "" if absent.
std::string query_value(const std::string& query, const std::string& key) {
  std::size_t pos = 0;
  while (pos <= query.size()) {
    const std::size_t amp = query.find('&', pos);
    const std::string part = query.substr(pos, amp == std::string::npos ? std::string::npos : amp - pos);
    pos = amp == std::string::npos ? query.size() + 1 : amp + 1;
    const std::size_t eq = part.find('=');
    if (eq == std::string::npos || part.substr(0, eq) != key) continue;
    return percent_decode(part.substr(eq + 1)).value_or("");
  }
  return "";
}

// Telemetry frames of one pump, each framed once and shared by every client it goes to
// (websocketpp would otherwise copy, UTF-8-check and frame it again per client). Keyed by
// the text's address: valid only while the pump's snapshot is alive, so cleared after
// every pump.
class SharedTextFrames {
 public:
  Endpoint::message_ptr get(const std::string& text) {
    auto it = frames_.find(text.data());
    if (it != frames_.end() && it->second->get_payload().size() == text.size()) return it->second;
    if (!is_valid_utf8(text)) return nullptr;  // websocketpp's own send refuses it
    auto m = std::make_shared<websocketpp::config::asio::message_type>(nullptr, websocketpp::frame::opcode::text);
    m->set_header(text_frame_header(text.size()));
    m->set_payload(text);
    m->set_prepared(true);
    frames_[text.data()] = m;
    return m;
  }
  void clear() { frames_.clear(); }

 private:
  std::unordered_map<const char*, Endpoint::message_ptr> frames_;
};

class WsLink final : public ClientLink {
 public:
  WsLink(ConnectionPtr con, SharedTextFrames& shared) : con_(std::move(con)), shared_(shared) {}
  std::size_t buffered_bytes() const override { return con_->get_buffered_amount(); }
  void send_text(const std::string& text) override {
    con_->send(text, websocketpp::frame::opcode::text);
  }
  void send_shared_text(const std::string& text) override {
    if (auto m = shared_.get(text)) con_->send(m);
    else send_text(text);
  }
  void send_binary(const std::string& bytes) override {
    con_->send(bytes, websocketpp::frame::opcode::binary);
  }
  void close(uint16_t code, const std::string& reason) override {
    websocketpp::lib::error_code ec;
    con_->close(code, reason, ec);
  }

 private:
  ConnectionPtr con_;
  SharedTextFrames& shared_;
};

}  // namespace

struct WsServer::Impl {
  Impl(SimulationService& s, ServerOptions o)
      : service(s),
        opt(std::move(o)),
        hub(service, [&] {
          HubOptions h = opt.hub;
          h.max_clients = opt.max_clients;
          h.max_message_bytes = opt.max_message_bytes;
          return h;
        }()),
        files(opt.web_root),
        origins(opt.bind, opt.allow_origins) {}

  SimulationService& service;
  SharedTextFrames shared_frames;  // network thread; outlives the hub's links
  ServerOptions opt;
  Endpoint ep;     // declared before hub: sessions (holding connections) go first
  ClientHub hub;
  StaticFiles files;
  OriginPolicy origins;
  std::unique_ptr<asio::steady_timer> housekeeping;
  std::map<connection_hdl, uint64_t, std::owner_less<connection_hdl>> ids;
  std::thread thread;
  std::atomic<bool> running{false};
  std::atomic<bool> pump_pending{false};
  std::atomic<uint16_t> bound_port{0};
  std::atomic<std::size_t> open_count{0};
  std::size_t pending_open = 0;  // validated, not yet open (network thread)
  std::atomic<uint64_t> rejected_origin{0}, rejected_full{0}, http_requests{0}, nodelay_sockets{0};

  void setup();
  void schedule_housekeeping();
  void pump() {  // ClientHub::pump, then forget its shared frames
    hub.pump(steady_now_s());
    shared_frames.clear();
  }
  void run_loop();
  void on_http(connection_hdl hdl);
  bool on_validate(connection_hdl hdl);
  void on_open(connection_hdl hdl);
  void on_gone(connection_hdl hdl, bool was_open);
  void on_message(connection_hdl hdl, Endpoint::message_ptr msg);
};

void WsServer::Impl::setup() {
  ep.clear_access_channels(websocketpp::log::alevel::all);
  ep.clear_error_channels(websocketpp::log::elevel::all);  // per-connection transport errors
                                                          // (a client vanishing) are not ours
  ep.init_asio();
  ep.set_reuse_addr(true);
  ep.set_max_message_size(opt.max_message_bytes);
  ep.set_max_http_body_size(opt.max_message_bytes);
  // TCP_NODELAY once the socket exists: websocketpp's socket_init handler runs before the
  // accept, on a socket that is not open yet, where setting an option silently fails (and
  // Nagle + delayed ACK then hold small frames for up to 40 ms)
  ep.set_tcp_post_init_handler([this](connection_hdl h) {
    websocketpp::lib::error_code wec;
    ConnectionPtr con = ep.get_con_from_hdl(h, wec);
    if (wec) return;
    asio::error_code ec;
    auto& s = con->get_raw_socket();
    s.set_option(asio::ip::tcp::no_delay(true), ec);
    asio::ip::tcp::no_delay in_effect;
    if (!ec) s.get_option(in_effect, ec);
    if (!ec && in_effect.value()) ++nodelay_sockets;
  });
  ep.set_validate_handler([this](connection_hdl h) { return on_validate(h); });
  ep.set_open_handler([this](connection_hdl h) { on_open(h); });
  ep.set_close_handler([this](connection_hdl h) { on_gone(h, true); });
  ep.set_fail_handler([this](connection_hdl h) { on_gone(h, false); });
  ep.set_message_handler([this](connection_hdl h, Endpoint::message_ptr m) { on_message(h, m); });
  ep.set_http_handler([this](connection_hdl h) { on_http(h); });
}

bool WsServer::Impl::on_validate(connection_hdl hdl) {
  websocketpp::lib::error_code ec;
  ConnectionPtr con = ep.get_con_from_hdl(hdl, ec);
  if (ec) return false;
  const std::string origin = con->get_request_header("Origin");
  if (!origins.allowed(origin)) {
    ++rejected_origin;
    con->set_status(websocketpp::http::status_code::forbidden);
    con->set_body("origin not allowed\n");
    return false;
  }
  if (hub.size() + pending_open >= opt.max_clients) {
    ++rejected_full;
    con->set_status(websocketpp::http::status_code::service_unavailable);
    con->set_body("too many clients\n");
    return false;
  }
  for (const auto& p : con->get_requested_subprotocols()) {
    if (p == "phui.v1" || p == "foxglove.websocket.v1" || p == "foxglove.sdk.v1") {
      con->select_subprotocol(p, ec);
      break;
    }
  }
  ++pending_open;
  return true;
}

void WsServer::Impl::on_open(connection_hdl hdl) {
  if (pending_open > 0) --pending_open;
  websocketpp::lib::error_code ec;
  ConnectionPtr con = ep.get_con_from_hdl(hdl, ec);
  if (ec) return;
  con->set_close_handshake_timeout(opt.close_handshake_timeout_ms);
  const std::string sub = con->get_subprotocol();
  const Protocol protocol = sub.rfind("foxglove.", 0) == 0 ? Protocol::Foxglove : Protocol::Native;
  const std::string token = query_value(con->get_uri()->get_query(), "token");
  ids[hdl] = hub.open(std::make_unique<WsLink>(con, shared_frames), protocol, token, steady_now_s());
  open_count = ids.size();
}

void WsServer::Impl::on_gone(connection_hdl hdl, bool was_open) {
  auto it = ids.find(hdl);
  if (it == ids.end()) {
    // a handshake that failed after validation
    if (!was_open && pending_open > 0) --pending_open;
    return;
  }
  hub.close(it->second);
  ids.erase(it);
  open_count = ids.size();
}

void WsServer::Impl::on_message(connection_hdl hdl, Endpoint::message_ptr msg) {
  auto it = ids.find(hdl);
  if (it == ids.end()) return;
  if (msg->get_opcode() == websocketpp::frame::opcode::text) hub.on_text(it->second, msg->get_payload(), steady_now_s());
  else hub.on_binary(it->second, msg->get_payload(), steady_now_s());
}

void WsServer::Impl::on_http(connection_hdl hdl) {
  ++http_requests;
  websocketpp::lib::error_code ec;
  ConnectionPtr con = ep.get_con_from_hdl(hdl, ec);
  if (ec) return;
  const HttpResponse r = files.serve(con->get_request().get_method(), con->get_resource());
  con->set_status(static_cast<websocketpp::http::status_code::value>(r.status));
  con->replace_header("Content-Type", r.content_type);
  con->replace_header("X-Content-Type-Options", "nosniff");
  con->replace_header("Cache-Control", "no-cache");
  if (r.status == 405) con->replace_header("Allow", "GET, HEAD");
  con->set_body(r.head_only ? std::string() : r.body);
}

void WsServer::Impl::schedule_housekeeping() {
  housekeeping->expires_after(std::chrono::microseconds(static_cast<long>(opt.housekeeping_interval_s * 1e6)));
  housekeeping->async_wait([this](const asio::error_code& ec) {
    if (ec || !running) return;
    pump();
    schedule_housekeeping();
  });
}

void WsServer::Impl::run_loop() {
  for (;;) {
    try {
      ep.run();
      return;
    } catch (const std::exception& e) {
      std::fprintf(stderr, "phui serve: network thread: %s\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "phui serve: network thread: unknown exception\n");
    }
    if (ep.stopped()) return;
  }
}

WsServer::WsServer(SimulationService& service, ServerOptions options)
    : impl_(std::make_unique<Impl>(service, std::move(options))) {}

WsServer::~WsServer() { stop(); }

std::string WsServer::start() {
  Impl& m = *impl_;
  if (m.running) return "already running";
  try {
    m.setup();
    websocketpp::lib::error_code ec;
    m.ep.listen(m.opt.bind, std::to_string(m.opt.port), ec);
    if (ec) return "cannot listen on " + m.opt.bind + ":" + std::to_string(m.opt.port) + ": " + ec.message();
    m.ep.start_accept(ec);
    if (ec) return "cannot accept: " + ec.message();
    asio::error_code aec;
    m.bound_port = m.ep.get_local_endpoint(aec).port();
    if (aec) return "cannot read the bound port: " + aec.message();
    m.housekeeping = std::make_unique<asio::steady_timer>(m.ep.get_io_service());
  } catch (const std::exception& e) {
    return std::string("cannot start the server: ") + e.what();
  }
  m.running = true;
  m.schedule_housekeeping();
  m.service.set_notifier([&m] {
    // coalesced: at most one pump queued however fast the world publishes
    if (!m.pump_pending.exchange(true))
      asio::post(m.ep.get_io_service(), [&m] {
        m.pump_pending = false;
        m.pump();
      });
  });
  m.thread = std::thread([&m] { m.run_loop(); });
  return "";
}

uint16_t WsServer::port() const { return impl_->bound_port; }

void WsServer::stop() {
  Impl& m = *impl_;
  if (!m.running.exchange(false)) return;
  m.service.set_notifier(nullptr);  // after this returns the world thread no longer posts
  asio::post(m.ep.get_io_service(), [&m] {
    websocketpp::lib::error_code ec;
    m.ep.stop_listening(ec);
    if (m.housekeeping) m.housekeeping->cancel();
    m.hub.close_all(websocketpp::close::status::going_away, "server shutting down");
  });
  // give clients the close handshake, then stop the loop
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(m.opt.close_handshake_timeout_ms + 500);
  while (m.open_count > 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  m.ep.stop();
  if (m.thread.joinable()) m.thread.join();
}

ServerStats WsServer::stats() const {
  Impl& m = *impl_;
  ServerStats s;
  s.rejected_origin = m.rejected_origin;
  s.rejected_full = m.rejected_full;
  s.http_requests = m.http_requests;
  s.nodelay_sockets = m.nodelay_sockets;
  if (m.running) {
    auto p = std::make_shared<std::promise<HubStats>>();
    auto f = p->get_future();
    asio::post(m.ep.get_io_service(), [&m, p] { p->set_value(m.hub.stats()); });
    if (f.wait_for(std::chrono::seconds(2)) == std::future_status::ready) s.hub = f.get();
  } else {
    s.hub = m.hub.stats();
  }
  return s;
}

}  // namespace phui::server
