// Motion-capture UDP stream (server/mavlink/mocap_udp.hpp): the datagram format, and the
// receiver over loopback (127.0.0.1): ordering, loss counting, dropout, clock offset.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "server/mavlink/mocap_udp.hpp"

using namespace phui;
using namespace phui::mavlink;

TEST(MocapDatagram, RoundTripAndLayout) {
  MocapDatagram d;
  d.seq = 0x01020304;
  d.body_id = 7;
  d.t_capture_s = 12.5;
  d.p_W_m = Vec3(1.0, -2.0, 3.25);
  d.q_WB = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()));
  const auto b = encode_mocap_datagram(d);
  ASSERT_EQ(b.size(), 80u);
  // little-endian magic "PHMC" and seq at the documented offsets
  EXPECT_EQ(b[0], 'P');
  EXPECT_EQ(b[1], 'H');
  EXPECT_EQ(b[2], 'M');
  EXPECT_EQ(b[3], 'C');
  EXPECT_EQ(b[4], 0x04);
  EXPECT_EQ(b[7], 0x01);
  double t = 0.0;
  std::memcpy(&t, &b[16], 8);  // this machine is little-endian, as the format
  EXPECT_EQ(t, 12.5);
  const auto r = decode_mocap_datagram(b);
  ASSERT_TRUE(r.ok()) << r.error();
  EXPECT_EQ(r->seq, d.seq);
  EXPECT_EQ(r->body_id, 7u);
  EXPECT_EQ(r->t_capture_s, 12.5);
  EXPECT_EQ(r->p_W_m, d.p_W_m);
  EXPECT_NEAR(r->q_WB.angularDistance(d.q_WB), 0.0, 1e-12);
}

TEST(MocapDatagram, BadInputIsRejectedWithAReason) {
  MocapDatagram d;
  auto b = encode_mocap_datagram(d);
  EXPECT_NE(decode_mocap_datagram(std::span<const uint8_t>(b.data(), 79)).error().find("79 bytes"), std::string::npos);
  auto bad = b;
  bad[0] ^= 0xFF;
  EXPECT_NE(decode_mocap_datagram(bad).error().find("magic"), std::string::npos);
  d.q_WB = Eigen::Quaterniond(2.0, 0.0, 0.0, 0.0);
  EXPECT_NE(decode_mocap_datagram(encode_mocap_datagram(d)).error().find("unit"), std::string::npos);
  d.q_WB = Eigen::Quaterniond::Identity();
  d.p_W_m.x() = std::nan("");
  EXPECT_NE(decode_mocap_datagram(encode_mocap_datagram(d)).error().find("non-finite"), std::string::npos);
}

TEST(MocapUdp, ReceiverOrdersCountsLossAndDetectsDropout) {
  MocapReceiverConfig rc;
  rc.bind = {"127.0.0.1", 0};
  rc.timeout_s = 0.1;
  auto rx = MocapUdpReceiver::open(rc);
  ASSERT_TRUE(rx.ok()) << rx.error();
  auto tx = MocapUdpSender::open({"127.0.0.1", rx.value()->local_port()}, 3);
  ASSERT_TRUE(tx.ok()) << tx.error();
  std::vector<PoseSample> got;
  const auto collect = [&](const PoseSample& s) { got.push_back(s); };
  // the mocap clock runs 100 s ahead of ours; arrival latency 4 ms, then 2 ms
  ASSERT_TRUE(tx.value()->send(100.0, Vec3(1, 2, 3), Mat3::Identity()));
  rx.value()->poll(0.004, collect);
  ASSERT_TRUE(tx.value()->send(100.01, Vec3(1, 2, 3.1), Rz(0.1)));
  rx.value()->poll(0.012, collect);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_NEAR(rx.value()->clock_offset_s(), 0.002 - 100.0, 1e-9);  // the smallest latency
  // capture time on our clock: capture + offset, the offset absorbing the smallest latency
  EXPECT_NEAR(got[1].t_s, 100.01 + rx.value()->clock_offset_s(), 1e-9);
  EXPECT_LT(got[1].t_s, 0.012 + 1e-9);
  EXPECT_NEAR(yaw_of(got[1].R_WB), 0.1, 1e-12);
  EXPECT_FALSE(rx.value()->dropped_out(0.1));
  EXPECT_TRUE(rx.value()->dropped_out(0.113));
  rx.value()->poll(0.2, collect);
  EXPECT_EQ(rx.value()->stats().dropouts, 1u);
  // a gap of 3 lost captures (seq 2, 3, 4 never sent), then an untracked one
  MocapDatagram d;
  d.body_id = 3;
  d.t_capture_s = 100.3;
  d.seq = 5;
  EXPECT_TRUE(rx.value()->accept(encode_mocap_datagram(d), 0.302).has_value());
  EXPECT_EQ(rx.value()->stats().lost, 3u);
  d.seq = 4;  // late: dropped
  EXPECT_FALSE(rx.value()->accept(encode_mocap_datagram(d), 0.303).has_value());
  EXPECT_EQ(rx.value()->stats().out_of_order, 1u);
  d.seq = 6;
  d.flags = 0;  // occluded
  EXPECT_FALSE(rx.value()->accept(encode_mocap_datagram(d), 0.31).has_value());
  EXPECT_EQ(rx.value()->stats().untracked, 1u);
  d.seq = 7;
  d.flags = kMocapFlagTracked;
  d.body_id = 9;  // another body
  EXPECT_FALSE(rx.value()->accept(encode_mocap_datagram(d), 0.32).has_value());
  EXPECT_EQ(rx.value()->stats().other_body, 1u);
}
