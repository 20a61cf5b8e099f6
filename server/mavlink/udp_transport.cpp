// UdpTransport (see udp_transport.hpp): POSIX sockets, non-blocking, IPv4.
#include "server/mavlink/udp_transport.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <memory>

namespace phui::mavlink {

namespace {

std::string errno_text() { return std::strerror(errno); }

bool to_sockaddr(const UdpEndpoint& e, sockaddr_in& out) {
  std::memset(&out, 0, sizeof out);
  out.sin_family = AF_INET;
  out.sin_port = htons(e.port);
  return inet_pton(AF_INET, e.host.c_str(), &out.sin_addr) == 1;
}

UdpEndpoint from_sockaddr(const sockaddr_in& a) {
  char buf[INET_ADDRSTRLEN] = {};
  inet_ntop(AF_INET, &a.sin_addr, buf, sizeof buf);
  return UdpEndpoint{buf, ntohs(a.sin_port)};
}

bool same_address(const sockaddr_in& a, const sockaddr_in& b) {
  return a.sin_addr.s_addr == b.sin_addr.s_addr && a.sin_port == b.sin_port;
}

}  // namespace

Result<UdpEndpoint> parse_udp_endpoint(const std::string& text, const std::string& what) {
  const auto fail = [&](const std::string& why) {
    return Result<UdpEndpoint>::failure(what + " '" + text + "': " + why);
  };
  UdpEndpoint e;
  std::string port_text = text;
  if (const auto colon = text.rfind(':'); colon != std::string::npos) {
    if (colon > 0) e.host = text.substr(0, colon);
    port_text = text.substr(colon + 1);
  }
  if (port_text.empty() || port_text.size() > 5 || port_text.find_first_not_of("0123456789") != std::string::npos)
    return fail("expected HOST:PORT with a numeric port");
  const long port = std::stol(port_text);
  if (port < 1 || port > 65535) return fail("port must be 1..65535");
  e.port = static_cast<uint16_t>(port);
  sockaddr_in sa{};
  if (!to_sockaddr(e, sa)) return fail("host must be a dotted IPv4 address (e.g. 127.0.0.1)");
  return e;
}

Result<std::unique_ptr<UdpTransport>> UdpTransport::open(const UdpConfig& config) {
  using R = Result<std::unique_ptr<UdpTransport>>;
  const std::string where = "udp bind " + config.bind.to_string();
  sockaddr_in local{};
  if (!to_sockaddr(config.bind, local)) return R::failure(where + ": not a dotted IPv4 address");
  std::unique_ptr<UdpTransport> t(new UdpTransport());
  t->fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (t->fd_ < 0) return R::failure(where + ": socket: " + errno_text());
  if (config.recv_buffer_bytes > 0) {
    const int size = config.recv_buffer_bytes;
    (void)::setsockopt(t->fd_, SOL_SOCKET, SO_RCVBUF, &size, sizeof size);  // a hint only
  }
  if (::bind(t->fd_, reinterpret_cast<const sockaddr*>(&local), sizeof local) != 0)
    return R::failure(where + ": bind: " + errno_text());
  sockaddr_in bound{};
  socklen_t len = sizeof bound;
  if (::getsockname(t->fd_, reinterpret_cast<sockaddr*>(&bound), &len) != 0)
    return R::failure(where + ": getsockname: " + errno_text());
  t->local_port_ = ntohs(bound.sin_port);
  t->bind_host_ = config.bind.host;
  t->learn_peer_ = config.learn_peer;
  if (config.peer) {
    if (!to_sockaddr(*config.peer, t->peer_))
      return R::failure("udp peer " + config.peer->to_string() + ": not a dotted IPv4 address");
    if (config.peer->port == 0) return R::failure("udp peer " + config.peer->to_string() + ": port must be 1..65535");
    t->has_peer_ = true;
  }
  return R(std::move(t));
}

UdpTransport::~UdpTransport() {
  if (fd_ >= 0) ::close(fd_);
}

long UdpTransport::read(std::span<uint8_t> buf) {
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buf.data(), buf.size(), 0, reinterpret_cast<sockaddr*>(&from), &len);
    if (n < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
      if (errno == EINTR) continue;
      // ECONNREFUSED: an ICMP "port unreachable" for an earlier send (peer not up yet)
      ++stats_.read_errors;
      return -1;
    }
    if (!has_peer_ || learn_peer_) {
      peer_ = from;
      has_peer_ = true;
    } else if (!same_address(from, peer_)) {
      ++foreign_;
      continue;  // not our peer: drop, look for the next datagram
    }
    ++stats_.reads;
    stats_.bytes_rx += static_cast<uint64_t>(n);
    return static_cast<long>(n);
  }
}

bool UdpTransport::write(std::span<const uint8_t> bytes) {
  if (!has_peer_) {
    ++stats_.write_errors;
    return false;
  }
  for (;;) {
    const ssize_t n = ::sendto(fd_, bytes.data(), bytes.size(), 0, reinterpret_cast<const sockaddr*>(&peer_),
                               sizeof peer_);
    if (n < 0 && errno == EINTR) continue;
    if (n != static_cast<ssize_t>(bytes.size())) {
      ++stats_.write_errors;  // EAGAIN (buffer full), ECONNREFUSED (peer gone), ...
      return false;
    }
    ++stats_.writes;
    stats_.bytes_tx += bytes.size();
    return true;
  }
}

UdpEndpoint UdpTransport::peer() const { return has_peer_ ? from_sockaddr(peer_) : UdpEndpoint{"", 0}; }

void UdpTransport::set_peer(const UdpEndpoint& peer) {
  sockaddr_in a{};
  if (to_sockaddr(peer, a) && peer.port != 0) {
    peer_ = a;
    has_peer_ = true;
  }
}

std::string UdpTransport::describe() const {
  std::string s = "udp " + bind_host_ + ":" + std::to_string(local_port_);
  s += has_peer_ ? " <-> " + peer().to_string() : " (peer not known yet)";
  return s;
}

}  // namespace phui::mavlink
