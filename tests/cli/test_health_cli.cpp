// `phui health` (the container HEALTHCHECK) end to end: the built binary is pointed at a
// loopback listener of the test that answers with a canned reply (or not at all), and its
// exit status is checked against the contract: 0 for an HTTP answer below 500, 1 for a 5xx,
// a non-HTTP answer, a closed connection, a silent server (timeout) or a refused port,
// 2 for bad usage. Also checks the request it sends is a well-formed HTTP GET of --path.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <string>
#include <thread>

namespace {

// A loopback listener serving exactly one connection on its own thread: reads the request
// head (up to the blank line), then sends `reply` (nothing if empty) and closes — or, with
// `silent`, keeps the connection open without answering until the client gives up.
class OneShotServer {
 public:
  OneShotServer(std::string reply, bool silent = false) : reply_(std::move(reply)), silent_(silent) {
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    if (fd_ < 0 || ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd_, 1) != 0) {
      ADD_FAILURE() << "cannot listen on loopback";
      return;
    }
    socklen_t len = sizeof a;
    ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~OneShotServer() {
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
  }
  int port() const { return port_; }
  // The request head received (valid after the client has exited).
  std::string request() {
    if (thread_.joinable()) thread_.join();
    return request_;
  }

 private:
  void serve() {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 20000) <= 0) return;  // the client never came
    const int c = ::accept(fd_, nullptr, nullptr);
    if (c < 0) return;
    char buf[512];
    while (request_.find("\r\n\r\n") == std::string::npos && request_.size() < 8192) {
      const ssize_t n = ::recv(c, buf, sizeof buf, 0);
      if (n <= 0) break;
      request_.append(buf, static_cast<std::size_t>(n));
    }
    if (silent_) {
      ::recv(c, buf, sizeof buf, 0);  // blocks until the client closes (its timeout)
    } else if (!reply_.empty()) {
      ::send(c, reply_.data(), reply_.size(), MSG_NOSIGNAL);
    }
    ::close(c);
  }

  std::string reply_;
  bool silent_;
  int fd_ = -1;
  int port_ = 0;
  std::string request_;
  std::thread thread_;
};

int run_health(const std::string& args) {
  const std::string command = std::string("\"") + PHUI_BINARY_DIR + "/phui\" health " + args + " >/dev/null 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string port_args(const OneShotServer& s) { return "--port " + std::to_string(s.port()); }

TEST(HealthCli, HttpOkIsHealthyAndTheRequestIsAGetOfThePath) {
  OneShotServer s("HTTP/1.1 200 OK\r\nContent-Length: 2\r\n\r\nok");
  EXPECT_EQ(run_health(port_args(s) + " --path /index.html"), 0);
  const std::string req = s.request();
  EXPECT_EQ(req.rfind("GET /index.html HTTP/1.1\r\n", 0), 0u) << req;
  EXPECT_NE(req.find("\r\nHost: 127.0.0.1:" + std::to_string(s.port()) + "\r\n"), std::string::npos) << req;
  EXPECT_NE(req.find("\r\n\r\n"), std::string::npos) << "request head not terminated: " << req;
}

TEST(HealthCli, ClientErrorStatusStillMeansTheServerAnswers) {
  // a server started without --web answers 404 to "/": alive
  OneShotServer s("HTTP/1.1 404 Not Found\r\nContent-Length: 0\r\n\r\n");
  EXPECT_EQ(run_health(port_args(s)), 0);
}

TEST(HealthCli, ServerErrorIsUnhealthy) {
  OneShotServer s("HTTP/1.1 503 Service Unavailable\r\n\r\n");
  EXPECT_EQ(run_health(port_args(s)), 1);
}

TEST(HealthCli, NonHttpAnswerIsUnhealthy) {
  OneShotServer s("SSH-2.0-OpenSSH_9.2\r\n");
  EXPECT_EQ(run_health(port_args(s)), 1);
}

TEST(HealthCli, ClosedWithoutAnswerIsUnhealthy) {
  OneShotServer s("");
  EXPECT_EQ(run_health(port_args(s)), 1);
}

TEST(HealthCli, SilentServerTimesOut) {
  OneShotServer s("", /*silent=*/true);
  EXPECT_EQ(run_health(port_args(s) + " --timeout 0.3"), 1);
}

TEST(HealthCli, RefusedPortIsUnhealthy) {
  int port = 0;
  {
    OneShotServer s("HTTP/1.1 200 OK\r\n\r\n");  // learn a free port, then serve it once
    port = s.port();
    EXPECT_EQ(run_health("--port " + std::to_string(port)), 0);
  }  // closed: nothing listens there any more
  EXPECT_EQ(run_health("--port " + std::to_string(port) + " --timeout 2"), 1);
}

TEST(HealthCli, BadUsageIsExitTwo) {
  EXPECT_EQ(run_health("--port 0"), 2);
  EXPECT_EQ(run_health("--port 70000"), 2);
  EXPECT_EQ(run_health("--path no-slash"), 2);
  EXPECT_EQ(run_health("--bogus"), 2);
}

}  // namespace
