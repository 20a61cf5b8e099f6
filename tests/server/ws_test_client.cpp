#include "ws_test_client.hpp"

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include <websocketpp/client.hpp>
#include <websocketpp/config/asio_no_tls_client.hpp>

namespace phui::server::testing {

using Client = websocketpp::client<websocketpp::config::asio_client>;

struct WsTestClient::Impl {
  Client ep;
  std::thread thread;
  Client::connection_ptr con;
  mutable std::mutex mu;
  std::condition_variable cv;
  std::vector<Frame> frames;
  bool opened = false, failed = false, is_closed = false;
  std::string fail_reason;
  int close_code = 0;
  std::string subprotocol;
  std::atomic<long long> next_id{1};
};

WsTestClient::WsTestClient() : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.ep.clear_access_channels(websocketpp::log::alevel::all);
  m.ep.clear_error_channels(websocketpp::log::elevel::all);
  m.ep.init_asio();
  m.ep.set_max_message_size(64u << 20);
  m.ep.start_perpetual();
  m.thread = std::thread([&m] { m.ep.run(); });
}

WsTestClient::~WsTestClient() {
  Impl& m = *impl_;
  close();
  m.ep.stop_perpetual();
  m.ep.stop();
  if (m.thread.joinable()) m.thread.join();
}

std::string WsTestClient::connect(const std::string& url, const std::vector<std::string>& subprotocols,
                                  const std::string& origin) {
  Impl& m = *impl_;
  websocketpp::lib::error_code ec;
  auto con = m.ep.get_connection(url, ec);
  if (ec) return "bad url: " + ec.message();
  for (const auto& p : subprotocols) con->add_subprotocol(p, ec);
  if (!origin.empty()) con->replace_header("Origin", origin);
  con->set_open_handler([&m](websocketpp::connection_hdl) {
    std::lock_guard lock(m.mu);
    m.opened = true;
    m.subprotocol = m.con->get_response_header("Sec-WebSocket-Protocol");  // (client get_subprotocol() is never set)
    m.cv.notify_all();
  });
  con->set_fail_handler([&m](websocketpp::connection_hdl) {
    std::lock_guard lock(m.mu);
    m.failed = true;
    m.fail_reason = "http " + std::to_string(m.con->get_response_code()) + " " + m.con->get_ec().message();
    m.cv.notify_all();
  });
  con->set_close_handler([&m](websocketpp::connection_hdl) {
    std::lock_guard lock(m.mu);
    m.is_closed = true;
    m.close_code = m.con->get_remote_close_code();
    m.cv.notify_all();
  });
  con->set_message_handler([&m](websocketpp::connection_hdl, Client::message_ptr msg) {
    Frame f;
    f.binary = msg->get_opcode() == websocketpp::frame::opcode::binary;
    f.data = msg->get_payload();
    if (!f.binary) f.json = nlohmann::json::parse(f.data, nullptr, false);
    std::lock_guard lock(m.mu);
    m.frames.push_back(std::move(f));
    m.cv.notify_all();
  });
  {
    std::lock_guard lock(m.mu);
    m.con = con;
  }
  m.ep.connect(con);
  std::unique_lock lock(m.mu);
  m.cv.wait_for(lock, kTimeout, [&] { return m.opened || m.failed; });
  if (m.opened) return "";
  return m.failed ? m.fail_reason : "timeout";
}

std::string WsTestClient::subprotocol() const {
  std::lock_guard lock(impl_->mu);
  return impl_->subprotocol;
}

void WsTestClient::send_text(const std::string& text) {
  websocketpp::lib::error_code ec;
  impl_->ep.send(impl_->con->get_handle(), text, websocketpp::frame::opcode::text, ec);
}

void WsTestClient::send_binary(const std::string& bytes) {
  websocketpp::lib::error_code ec;
  impl_->ep.send(impl_->con->get_handle(), bytes, websocketpp::frame::opcode::binary, ec);
}

nlohmann::json WsTestClient::request(nlohmann::json req, std::chrono::milliseconds timeout) {
  const long long id = impl_->next_id++;
  req["id"] = id;
  const std::size_t from = frame_count();
  send_json(req);
  auto f = wait_for(
      [&](const Frame& fr) { return fr.json.is_object() && fr.json.contains("ok") && fr.json.value("id", -1LL) == id; },
      timeout, from);
  return f ? f->json : nlohmann::json();
}

std::optional<Frame> WsTestClient::wait_for(const std::function<bool(const Frame&)>& match,
                                            std::chrono::milliseconds timeout, std::size_t from) {
  Impl& m = *impl_;
  std::unique_lock lock(m.mu);
  std::size_t i = from;
  std::optional<Frame> found;
  m.cv.wait_for(lock, timeout, [&] {
    for (; i < m.frames.size(); ++i)
      if (match(m.frames[i])) {
        found = m.frames[i];
        return true;
      }
    return false;
  });
  return found;
}

std::size_t WsTestClient::wait_count(const std::function<bool(const Frame&)>& match, std::size_t n,
                                     std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  std::unique_lock lock(m.mu);
  std::size_t i = 0, count = 0;
  m.cv.wait_for(lock, timeout, [&] {
    for (; i < m.frames.size(); ++i)
      if (match(m.frames[i])) ++count;
    return count >= n;
  });
  return count;
}

std::vector<Frame> WsTestClient::frames() const {
  std::lock_guard lock(impl_->mu);
  return impl_->frames;
}

std::size_t WsTestClient::frame_count() const {
  std::lock_guard lock(impl_->mu);
  return impl_->frames.size();
}

void WsTestClient::clear() {
  std::lock_guard lock(impl_->mu);
  impl_->frames.clear();
}

bool WsTestClient::wait_closed(std::chrono::milliseconds timeout) {
  std::unique_lock lock(impl_->mu);
  return impl_->cv.wait_for(lock, timeout, [&] { return impl_->is_closed || impl_->failed; });
}

bool WsTestClient::closed() const {
  std::lock_guard lock(impl_->mu);
  return impl_->is_closed;
}

int WsTestClient::close_code() const {
  std::lock_guard lock(impl_->mu);
  return impl_->close_code;
}

void WsTestClient::pause_reading() {
  auto con = impl_->con;
  websocketpp::lib::asio::post(impl_->ep.get_io_service(), [con] { con->pause_reading(); });
}

void WsTestClient::resume_reading() {
  auto con = impl_->con;
  websocketpp::lib::asio::post(impl_->ep.get_io_service(), [con] { con->resume_reading(); });
}

void WsTestClient::close() {
  Impl& m = *impl_;
  {
    std::lock_guard lock(m.mu);
    if (!m.con || !m.opened || m.is_closed) return;
  }
  websocketpp::lib::error_code ec;
  m.ep.close(m.con->get_handle(), websocketpp::close::status::normal, "bye", ec);
  wait_closed(std::chrono::milliseconds(2000));
}

}  // namespace phui::server::testing
