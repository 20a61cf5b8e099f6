// The same port over plain HTTP (the web client's files), and the handshake policy:
// Origin allow-list, maximum number of clients.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "server_fixture.hpp"

namespace phui::server::testing {
namespace {

namespace fs = std::filesystem;

// A blocking HTTP/1.1 request on loopback; returns the raw response.
std::string http(uint16_t port, const std::string& request) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return "";
  }
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::send(fd, request.data(), request.size(), 0);
  std::string out;
  char buf[4096];
  for (ssize_t n; (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) out.append(buf, static_cast<std::size_t>(n));
  ::close(fd);
  return out;
}

std::string get(uint16_t port, const std::string& path) {
  return http(port, "GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
}

int status_of(const std::string& response) {
  return response.size() > 12 ? std::stoi(response.substr(9, 3)) : 0;
}

TEST_F(ServerTest, ServesTheWebClientOverPlainHttpOnTheSamePort) {
  const fs::path web = fs::path(PHUI_BINARY_DIR) / "test-web-root";
  fs::remove_all(web);
  fs::create_directories(web / "assets");
  std::ofstream(web / "index.html") << "<!doctype html><title>phui</title>";
  std::ofstream(web / "assets" / "app.js") << "export const x = 1;";
  std::ofstream(fs::path(PHUI_BINARY_DIR) / "test-web-secret.txt") << "secret";
  ServerOptions o = test_options();
  o.web_root = web.string();
  start(o);
  const std::string index = get(server->port(), "/");
  EXPECT_EQ(status_of(index), 200) << index;
  EXPECT_NE(index.find("Content-Type: text/html; charset=utf-8"), std::string::npos);
  EXPECT_NE(index.find("<title>phui</title>"), std::string::npos);
  const std::string js = get(server->port(), "/assets/app.js");
  EXPECT_EQ(status_of(js), 200);
  EXPECT_NE(js.find("Content-Type: text/javascript"), std::string::npos);
  EXPECT_EQ(status_of(get(server->port(), "/nope.html")), 404);
  EXPECT_EQ(status_of(get(server->port(), "/../test-web-secret.txt")), 404);
  EXPECT_EQ(status_of(get(server->port(), "/%2e%2e/test-web-secret.txt")), 404);
  EXPECT_EQ(status_of(http(server->port(), "DELETE / HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n")), 405);
  // websockets still work on the same port
  auto c = client();
  EXPECT_TRUE(c->request({{"op", "ping"}})["ok"].get<bool>());
}

TEST_F(ServerTest, BrowsersFromOtherOriginsAreRefused) {
  start();
  WsTestClient evil;
  const std::string err = evil.connect(url(), {}, "http://evil.example.com");
  EXPECT_NE(err.find("http 403"), std::string::npos) << err;
  WsTestClient local;
  EXPECT_EQ(local.connect(url(), {}, "http://localhost:5173"), "");
  EXPECT_EQ(server->stats().rejected_origin, 1u);
}

TEST_F(ServerTest, ClientsBeyondTheMaximumAreRefused) {
  ServerOptions o = test_options();
  o.max_clients = 3;
  start(o);
  std::vector<std::unique_ptr<WsTestClient>> cs;
  for (int i = 0; i < 3; ++i) cs.push_back(client());
  WsTestClient extra;
  EXPECT_NE(extra.connect(url()).find("http 503"), std::string::npos);
  // a place frees up when one leaves
  cs[0]->close();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  WsTestClient later;
  EXPECT_EQ(later.connect(url()), "");
}

}  // namespace
}  // namespace phui::server::testing
