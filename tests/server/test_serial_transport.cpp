// SerialTransport on a pseudo-terminal pair (posix_openpt/grantpt/unlockpt): no hardware.
// The transport opens the slave side as it would open /dev/ttyAMA0; the test plays the
// flight controller on the master side.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "server/mavlink/mavlink_messages.hpp"
#include "server/mavlink/serial_transport.hpp"

using namespace phui::mavlink;

namespace {

struct Pty {
  int master = -1;
  std::string slave;
  Pty() {
    master = posix_openpt(O_RDWR | O_NOCTTY);
    if (master < 0 || grantpt(master) != 0 || unlockpt(master) != 0) return;
    slave = ptsname(master);
    fcntl(master, F_SETFL, fcntl(master, F_GETFL) | O_NONBLOCK);
    // raw on the master side too, so the test sees the bytes as sent
    termios t{};
    tcgetattr(master, &t);
    cfmakeraw(&t);
    tcsetattr(master, TCSANOW, &t);
  }
  ~Pty() {
    if (master >= 0) close(master);
  }
  // reads until n bytes arrived or ~2 s of silence
  std::vector<uint8_t> read_n(std::size_t n) const {
    std::vector<uint8_t> out;
    uint8_t buf[512];
    int idle = 0;
    while (out.size() < n && idle < 200) {
      pollfd p{master, POLLIN, 0};
      if (poll(&p, 1, 10) <= 0) {
        ++idle;
        continue;
      }
      const ssize_t k = ::read(master, buf, sizeof buf);
      if (k > 0) out.insert(out.end(), buf, buf + k);
    }
    return out;
  }
  void write_all(const std::vector<uint8_t>& bytes) const {
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t k = ::write(master, bytes.data() + done, bytes.size() - done);
      if (k > 0) done += static_cast<std::size_t>(k);
      else poll(nullptr, 0, 1);
    }
  }
};

std::vector<uint8_t> read_from(SerialTransport& s, std::size_t n) {
  std::vector<uint8_t> out;
  std::array<uint8_t, 300> buf{};
  for (int idle = 0; out.size() < n && idle < 200;) {
    const long k = s.read(buf);
    if (k > 0) {
      out.insert(out.end(), buf.begin(), buf.begin() + k);
      idle = 0;
    } else {
      ++idle;
      poll(nullptr, 0, 10);
    }
  }
  return out;
}

}  // namespace

TEST(SerialTransport, RawModePassesEveryByteValueBothWays) {
  Pty pty;
  ASSERT_FALSE(pty.slave.empty());
  auto s = SerialTransport::open({pty.slave, 921600, false});
  ASSERT_TRUE(s.ok()) << s.error();
  // all 256 byte values, including CR, LF, ^C, ^D, XON/XOFF, DEL — a cooked tty would eat
  // or translate several of them (and 0xFD, MAVLink's start byte, must survive too)
  std::vector<uint8_t> all(256);
  for (int i = 0; i < 256; ++i) all[i] = static_cast<uint8_t>(i);
  ASSERT_TRUE(s.value()->write(all));
  EXPECT_EQ(pty.read_n(256), all);
  pty.write_all(all);
  EXPECT_EQ(read_from(*s.value(), 256), all);
  // nothing waiting: read() returns 0 at once (non-blocking)
  std::array<uint8_t, 16> buf{};
  EXPECT_EQ(s.value()->read(buf), 0);
  EXPECT_FALSE(s.value()->datagram());
}

TEST(SerialTransport, LineIsRaw8N1AtTheRequestedBaud) {
  Pty pty;
  ASSERT_FALSE(pty.slave.empty());
  auto s = SerialTransport::open({pty.slave, 57600, false});
  ASSERT_TRUE(s.ok()) << s.error();
  termios t{};
  ASSERT_EQ(tcgetattr(s.value()->fd(), &t), 0);
  EXPECT_EQ(t.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(t.c_cflag & PARENB, 0u);
  EXPECT_EQ(t.c_cflag & CSTOPB, 0u);
  EXPECT_EQ(t.c_lflag & (ICANON | ECHO | ISIG), 0u);
  EXPECT_EQ(t.c_iflag & (IXON | IXOFF | ICRNL), 0u);
  EXPECT_EQ(t.c_oflag & OPOST, 0u);
  EXPECT_EQ(cfgetospeed(&t), static_cast<speed_t>(B57600));
  EXPECT_EQ(s.value()->describe(), "serial " + pty.slave + " @ 57600 8N1");
}

TEST(SerialTransport, MavlinkFramesSurviveArbitraryChunking) {
  Pty pty;
  ASSERT_FALSE(pty.slave.empty());
  auto s = SerialTransport::open({pty.slave, 115200, false});
  ASSERT_TRUE(s.ok()) << s.error();
  // the flight controller writes 200 frames; they arrive in whatever pieces the line gives
  std::vector<uint8_t> stream;
  phui::Rng rng(11);
  for (int i = 0; i < 200; ++i) {
    AttitudeQuaternion a;
    a.time_boot_ms = static_cast<uint32_t>(i);
    a.rollspeed = static_cast<float>(rng.normal());
    std::array<uint8_t, kMaxPacketLen> buf{};
    const auto r = encode(a, FrameIds{static_cast<uint8_t>(i), 1, 1, 0}, buf);
    stream.insert(stream.end(), buf.begin(), buf.begin() + r.size);
  }
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min<std::size_t>(1 + static_cast<std::size_t>(rng.uniform(0.0, 97.0)), stream.size() - pos);
    pty.write_all(std::vector<uint8_t>(stream.begin() + pos, stream.begin() + pos + n));
    pos += n;
  }
  const auto got = read_from(*s.value(), stream.size());
  ASSERT_EQ(got.size(), stream.size());
  Parser parser;
  std::vector<uint32_t> times;
  parser.feed(got, [&](const Frame& f) {
    if (auto a = decode<AttitudeQuaternion>(f)) times.push_back(a->time_boot_ms);
  });
  ASSERT_EQ(times.size(), 200u);
  for (uint32_t i = 0; i < 200; ++i) EXPECT_EQ(times[i], i);
  EXPECT_EQ(parser.stats().crc_errors, 0u);
}

TEST(SerialTransport, OpenErrorsNameTheDeviceAndTheReason) {
  auto bad_baud = SerialTransport::open({"/dev/ttyS0", 12345, false});
  ASSERT_FALSE(bad_baud.ok());
  EXPECT_NE(bad_baud.error().find("baud 12345 not supported"), std::string::npos) << bad_baud.error();
  EXPECT_NE(bad_baud.error().find("921600"), std::string::npos);  // lists what is supported
  auto missing = SerialTransport::open({"/dev/phui-no-such-tty", 921600, false});
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.error().find("/dev/phui-no-such-tty"), std::string::npos);
  auto not_tty = SerialTransport::open({"/dev/null", 921600, false});
  ASSERT_FALSE(not_tty.ok());
  EXPECT_NE(not_tty.error().find("not a terminal"), std::string::npos) << not_tty.error();
}
