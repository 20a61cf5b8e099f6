// phui health: is a `phui serve` answering on its port? The container HEALTHCHECK
// (docker/Dockerfile): one plain HTTP GET (the server serves the web client's static files
// over HTTP on its websocket port), no extra tool needed in the image.
// (host, port, path, timeout) => (exit 0 and "healthy: HTTP <code> from <host>:<port><path>"
//   when an HTTP response with a status below 500 arrives in time; exit 1 naming why not
//   (refused, timeout, not HTTP, 5xx); exit 2 on bad usage)
//
//   phui health                       # 127.0.0.1:8765, path /
//   phui health --port 9000 --timeout 1
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include <CLI/CLI.hpp>

#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"

namespace phui::cli {
namespace {

using Clock = std::chrono::steady_clock;

// Owns a socket descriptor.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

int remaining_ms(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left > 0 ? static_cast<int>(left) : 0;
}

// Waits for `events` on fd until the deadline; "" when ready, else why not.
std::string wait_for(int fd, short events, Clock::time_point deadline, const char* what) {
  pollfd p{fd, events, 0};
  for (;;) {
    const int n = ::poll(&p, 1, remaining_ms(deadline));
    if (n > 0) return "";
    if (n == 0) return std::string("timeout while ") + what;
    if (errno != EINTR) return std::string(what) + ": " + std::strerror(errno);
  }
}

// Connects to host:port within the deadline; fills `out`. "" on success, else why not.
std::string connect_to(const std::string& host, int port, Clock::time_point deadline, Fd& out) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* list = nullptr;
  const std::string service = std::to_string(port);
  if (int rc = ::getaddrinfo(host.c_str(), service.c_str(), &hints, &list); rc != 0)
    return "cannot resolve " + host + ": " + ::gai_strerror(rc);
  std::string why = "no address for " + host;
  for (addrinfo* a = list; a; a = a->ai_next) {
    Fd s;
    s.fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (s.fd < 0) {
      why = std::string("socket: ") + std::strerror(errno);
      continue;
    }
    if (::connect(s.fd, a->ai_addr, a->ai_addrlen) != 0) {
      if (errno != EINPROGRESS) {
        why = std::string("connect: ") + std::strerror(errno);
        continue;
      }
      why = wait_for(s.fd, POLLOUT, deadline, "connecting");
      if (!why.empty()) continue;
      int err = 0;
      socklen_t len = sizeof err;
      ::getsockopt(s.fd, SOL_SOCKET, SO_ERROR, &err, &len);
      if (err != 0) {
        why = std::string("connect: ") + std::strerror(err);
        continue;
      }
    }
    std::swap(out.fd, s.fd);
    why.clear();
    break;
  }
  ::freeaddrinfo(list);
  return why;
}

// The status code of an HTTP status line ("HTTP/1.1 200 OK"), -1 if it is not one.
int status_code(const std::string& line) {
  if (line.size() < 12 || line.compare(0, 7, "HTTP/1.") != 0 || line[8] != ' ') return -1;
  int code = 0;
  for (int i = 9; i < 12; ++i) {
    if (line[i] < '0' || line[i] > '9') return -1;
    code = code * 10 + (line[i] - '0');
  }
  return code >= 100 ? code : -1;
}

int run(int argc, char** argv) {
  CLI::App app{"Health check of a running `phui serve`: one HTTP GET to its port; exit 0 when it answers.",
               "phui health"};
  std::string host = "127.0.0.1", path = "/";
  int port = 8765;
  double timeout_s = 3.0;
  app.add_option("--host", host, "server address")->capture_default_str();
  app.add_option("--port", port, "server port")->check(CLI::Range(1, 65535))->capture_default_str();
  app.add_option("--path", path, "HTTP path to GET")->capture_default_str();
  app.add_option("--timeout", timeout_s, "seconds for connect + answer")
      ->check(CLI::Range(0.01, 600.0))
      ->capture_default_str();
  try {
    phui::cli::reject_option_values(app);
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (path.empty() || path[0] != '/' || path.find_first_of("\r\n ") != std::string::npos) {
    std::fprintf(stderr, "phui health: --path must start with / and contain no spaces or line breaks\n");
    return 2;
  }
  const std::string where = host + ":" + std::to_string(port) + path;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  auto unhealthy = [&](const std::string& why) {
    std::fprintf(stderr, "unhealthy: %s: %s\n", where.c_str(), why.c_str());
    return 1;
  };

  Fd s;
  if (std::string why = connect_to(host, port, deadline, s); !why.empty()) return unhealthy(why);

  const std::string request = "GET " + path + " HTTP/1.1\r\nHost: " + host + ":" + std::to_string(port) +
                              "\r\nUser-Agent: phui-health\r\nConnection: close\r\n\r\n";
  for (std::size_t sent = 0; sent < request.size();) {
    if (std::string why = wait_for(s.fd, POLLOUT, deadline, "sending"); !why.empty()) return unhealthy(why);
    const ssize_t n = ::send(s.fd, request.data() + sent, request.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno != EAGAIN && errno != EINTR) return unhealthy(std::string("send: ") + std::strerror(errno));
    if (n > 0) sent += static_cast<std::size_t>(n);
  }

  std::string reply;  // up to the end of the status line
  while (reply.find("\r\n") == std::string::npos && reply.size() < 256) {
    if (std::string why = wait_for(s.fd, POLLIN, deadline, "waiting for the answer"); !why.empty())
      return unhealthy(why);
    char buf[256];
    const ssize_t n = ::recv(s.fd, buf, sizeof buf, 0);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EAGAIN || errno == EINTR) continue;
      return unhealthy(std::string("recv: ") + std::strerror(errno));
    }
    reply.append(buf, static_cast<std::size_t>(n));
  }
  const std::string line = reply.substr(0, reply.find("\r\n"));
  const int code = status_code(line);
  if (code < 0) return unhealthy(reply.empty() ? "connection closed without an answer" : "not an HTTP answer");
  if (code >= 500) return unhealthy("HTTP " + std::to_string(code));
  std::printf("healthy: HTTP %d from %s\n", code, where.c_str());
  return 0;
}

const CliRegistration kRegistration{"health", "is a phui server answering on its port? (container health check)",
                                    run};

}  // namespace
}  // namespace phui::cli
