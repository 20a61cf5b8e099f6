// SerialTransport (see serial_transport.hpp): POSIX termios.
#include "server/mavlink/serial_transport.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <utility>

namespace phui::mavlink {

namespace {

const std::vector<std::pair<int, speed_t>>& baud_table() {
  static const std::vector<std::pair<int, speed_t>> table = {
      {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
      {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
      {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1500000, B1500000},
      {2000000, B2000000}, {3000000, B3000000},
  };
  return table;
}

}  // namespace

const std::vector<int>& supported_bauds() {
  static const std::vector<int> bauds = [] {
    std::vector<int> v;
    for (const auto& [b, s] : baud_table()) v.push_back(b);
    return v;
  }();
  return bauds;
}

Result<std::unique_ptr<SerialTransport>> SerialTransport::open(const SerialConfig& config) {
  using R = Result<std::unique_ptr<SerialTransport>>;
  const std::string where = "serial " + config.device;
  speed_t speed = 0;
  bool found = false;
  for (const auto& [b, s] : baud_table())
    if (b == config.baud) {
      speed = s;
      found = true;
    }
  if (!found) {
    std::string list;
    for (const int b : supported_bauds()) list += (list.empty() ? "" : ", ") + std::to_string(b);
    return R::failure(where + ": baud " + std::to_string(config.baud) + " not supported (supported: " + list + ")");
  }
  if (config.device.empty()) return R::failure("serial: no device given");
  std::unique_ptr<SerialTransport> t(new SerialTransport());
  t->fd_ = ::open(config.device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (t->fd_ < 0) return R::failure(where + ": open: " + std::strerror(errno));
  if (!::isatty(t->fd_)) return R::failure(where + ": not a terminal device");
  termios tio{};
  if (::tcgetattr(t->fd_, &tio) != 0) return R::failure(where + ": tcgetattr: " + std::strerror(errno));
  ::cfmakeraw(&tio);
  tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
  tio.c_cflag |= CS8 | CLOCAL | CREAD;
  if (config.hardware_flow_control) tio.c_cflag |= CRTSCTS;
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (::cfsetispeed(&tio, speed) != 0 || ::cfsetospeed(&tio, speed) != 0)
    return R::failure(where + ": cfsetspeed " + std::to_string(config.baud) + ": " + std::strerror(errno));
  if (::tcsetattr(t->fd_, TCSANOW, &tio) != 0) return R::failure(where + ": tcsetattr: " + std::strerror(errno));
  ::tcflush(t->fd_, TCIOFLUSH);  // drop whatever the line buffered before we owned it
  t->baud_ = config.baud;
  t->device_ = config.device;
  return R(std::move(t));
}

SerialTransport::~SerialTransport() {
  if (fd_ >= 0) ::close(fd_);
}

long SerialTransport::read(std::span<uint8_t> buf) {
  for (;;) {
    const ssize_t n = ::read(fd_, buf.data(), buf.size());
    if (n > 0) {
      ++stats_.reads;
      stats_.bytes_rx += static_cast<uint64_t>(n);
      return static_cast<long>(n);
    }
    if (n == 0) return 0;
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return 0;
    // EIO: the other end of a pty closed, or a USB adapter was unplugged
    ++stats_.read_errors;
    return -1;
  }
}

bool SerialTransport::write(std::span<const uint8_t> bytes) {
  std::size_t done = 0;
  int stalls = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK) && stalls < 3) {
      // output buffer full: wait briefly for room (a frame is < 300 bytes; at 57600 baud
      // that is ~50 ms of line time), then give up rather than block the control loop
      pollfd p{fd_, POLLOUT, 0};
      (void)::poll(&p, 1, 5);
      ++stalls;
      continue;
    }
    ++stats_.write_errors;
    return false;
  }
  ++stats_.writes;
  stats_.bytes_tx += bytes.size();
  return true;
}

std::string SerialTransport::describe() const { return "serial " + device_ + " @ " + std::to_string(baud_) + " 8N1"; }

}  // namespace phui::mavlink
