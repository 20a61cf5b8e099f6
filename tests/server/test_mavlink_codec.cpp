// MAVLink v2 codec: CRC, SHA-256, framing, the PROTOCOLS.md test vector, round trips of
// every message, trimming and zero-fill, 24-bit ids, hostile input, signing.
// The independent peer (node-mavlink) is exercised in tests/node/mavlink.test.mjs.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "engine/rng.hpp"
#include "server/mavlink/mavlink_codec.hpp"
#include "server/mavlink/mavlink_messages.hpp"
#include "server/mavlink/sha256.hpp"

namespace mav = phui::mavlink;
using Bytes = std::vector<uint8_t>;

namespace {

// ---- helpers

std::string hex(std::span<const uint8_t> b) {
  static constexpr char d[] = "0123456789abcdef";
  std::string s;
  for (const uint8_t x : b) {
    s.push_back(d[x >> 4]);
    s.push_back(d[x & 15]);
  }
  return s;
}

Bytes from_hex(std::string_view h) {
  Bytes out;
  int n = 0;
  uint8_t v = 0;
  for (const char c : h) {
    if (c == ' ') continue;
    v = static_cast<uint8_t>((v << 4) | (c <= '9' ? c - '0' : c - 'a' + 10));
    if (++n % 2 == 0) out.push_back(v);
  }
  return out;
}

// A frame copied out of the parser callback (Frame::raw is only valid inside it).
struct Received {
  mav::FrameHeader header;
  Bytes raw;
  std::array<uint8_t, mav::kMaxPayloadLen> payload{};
  bool is_signed = false;
  bool verified = false;
  mav::Signature signature;
};

std::vector<Received> parse_all(mav::Parser& parser, std::span<const uint8_t> bytes, bool finish = true) {
  std::vector<Received> out;
  auto collect = [&](const mav::Frame& f) {
    out.push_back({f.header, Bytes(f.raw.begin(), f.raw.end()), f.payload, f.is_signed, f.signature_verified,
                   f.signature});
  };
  parser.feed(bytes, collect);
  if (finish) parser.finish(collect);
  return out;
}

std::vector<Received> parse_all(std::span<const uint8_t> bytes, mav::ParserConfig cfg = {}) {
  mav::Parser parser(std::move(cfg));
  return parse_all(parser, bytes);
}

template <class M>
Bytes encode_bytes(const M& m, mav::FrameIds ids = {}, const mav::SignRequest* sign = nullptr) {
  std::array<uint8_t, mav::kMaxPacketLen> buf{};
  const auto r = mav::encode(m, ids, buf, sign);
  EXPECT_TRUE(r.ok()) << mav::to_string(r.error);
  return Bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(r.size));
}

// A frame with the given header and payload bytes and a correct CRC for crc_extra
// (lets tests build frames the encoder refuses to make: len 0, oversized, odd flags).
Bytes raw_frame(uint32_t msgid, std::span<const uint8_t> payload, uint8_t crc_extra, uint8_t incompat = 0,
                uint8_t len_override = 0, bool override_len = false) {
  Bytes f = {mav::kStx, static_cast<uint8_t>(override_len ? len_override : payload.size()), incompat, 0, 1, 2, 3,
             static_cast<uint8_t>(msgid), static_cast<uint8_t>(msgid >> 8), static_cast<uint8_t>(msgid >> 16)};
  for (const uint8_t b : payload) f.push_back(b);  // (not insert: GCC 12 -Warray-bounds false positive)
  uint16_t crc = mav::crc_x25(std::span<const uint8_t>(f.data() + 1, f.size() - 1));
  crc = mav::crc_accumulate(crc_extra, crc);
  f.push_back(static_cast<uint8_t>(crc));
  f.push_back(static_cast<uint8_t>(crc >> 8));
  return f;
}

// Random field values: integers from all their bits, floats from random bit patterns
// (denormals, infinities, -0 included) except NaN, so == comparisons are meaningful.
struct RandomFill {
  phui::Rng& rng;
  template <class T>
  void operator()(std::string_view, T& f) {
    if constexpr (mav::FieldShape<T>::kArray) {
      for (auto& e : f) fill(e);
    } else {
      fill(f);
    }
  }
  void operator()(mav::ExtensionsBegin) {}
  template <class E>
  void fill(E& e) {
    if constexpr (std::is_same_v<E, float>) {
      do e = std::bit_cast<float>(static_cast<uint32_t>(rng())); while (std::isnan(e));
    } else {
      e = static_cast<E>(rng());
    }
  }
};

// Field values as (name, bit pattern), for exact comparisons and readable failures.
struct FieldBits {
  std::vector<std::pair<std::string, uint64_t>>& out;
  template <class T>
  void operator()(std::string_view name, const T& f) {
    if constexpr (mav::FieldShape<T>::kArray) {
      for (std::size_t i = 0; i < f.size(); ++i) add(std::string(name) + "[" + std::to_string(i) + "]", f[i]);
    } else {
      add(std::string(name), f);
    }
  }
  void operator()(mav::ExtensionsBegin) {}
  template <class E>
  void add(std::string n, E e) {
    out.emplace_back(std::move(n), static_cast<uint64_t>(std::bit_cast<mav::detail::UintOfSize<E>>(e)));
  }
};

template <class M>
std::vector<std::pair<std::string, uint64_t>> bits_of(const M& m) {
  std::vector<std::pair<std::string, uint64_t>> out;
  M::fields(m, FieldBits{out});
  return out;
}

template <class M>
M random_message(phui::Rng& rng) {
  M m{};
  M::fields(m, RandomFill{rng});
  return m;
}

}  // namespace

// ---- CRC

TEST(MavlinkCrc, Mcrf4xxCheckValue) {
  // the catalogue check value of CRC-16/MCRF4XX (poly 0x1021 reflected, init 0xFFFF)
  static_assert(mav::crc_x25(std::string_view("123456789")) == 0x6F91);
  const std::string s = "123456789";
  EXPECT_EQ(mav::crc_x25(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s.data()), s.size())), 0x6F91);
  EXPECT_EQ(mav::crc_x25(std::span<const uint8_t>{}), mav::kCrcInit);
}

TEST(MavlinkCrc, CrcExtraDerivedFromFieldListsMatchesTable) {
  // computed as mavgen does (message name, base field types and names, array lengths):
  // equal to the table's CRC_EXTRA only if the base field lists are right
  int checked = 0;
  mav::for_each_message_type([&]<class M>(std::type_identity<M>) {
    EXPECT_EQ(mav::computed_crc_extra<M>(), mav::info_of<M>().crc_extra) << mav::info_of<M>().name;
    EXPECT_EQ(mav::computed_payload_len<M>(), mav::info_of<M>().payload_len) << mav::info_of<M>().name;
    ++checked;
  });
  EXPECT_EQ(checked, 15);
}

// ---- SHA-256 (FIPS 180-2 examples)

TEST(Sha256, KnownVectors) {
  EXPECT_EQ(hex(mav::sha256("")), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(hex(mav::sha256("abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(hex(mav::sha256("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq")),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(hex(mav::sha256("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklmnopqrlmnop"
                            "qrsmnopqrstnopqrstu")),
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(hex(mav::sha256(std::string(1000000, 'a'))),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, ChunkingDoesNotChangeTheDigest) {
  // every split point of messages around the 55/56/64-byte padding boundaries
  phui::Rng rng(7);
  for (const std::size_t size : {0u, 1u, 55u, 56u, 63u, 64u, 65u, 119u, 120u, 200u}) {
    Bytes msg(size);
    for (auto& b : msg) b = static_cast<uint8_t>(rng());
    const auto whole = mav::sha256(msg);
    for (std::size_t cut = 0; cut <= size; ++cut) {
      mav::Sha256 h;
      h.update(std::span<const uint8_t>(msg).first(cut));
      h.update(std::span<const uint8_t>(msg).subspan(cut));
      ASSERT_EQ(h.finish(), whole) << "size " << size << " cut " << cut;
    }
  }
}

// ---- the PROTOCOLS.md test vector

TEST(MavlinkFrame, HeartbeatTestVectorEncodesByteExact) {
  mav::Heartbeat hb;
  hb.type = 6;       // MAV_TYPE_GCS
  hb.autopilot = 8;  // MAV_AUTOPILOT_INVALID
  hb.base_mode = 0;
  hb.system_status = 4;  // MAV_STATE_ACTIVE
  hb.mavlink_version = 3;
  hb.custom_mode = 0;
  EXPECT_EQ(hex(encode_bytes(hb, {.seq = 7, .sysid = 255, .compid = 190})),
            "fd09000007ffbe0000000000000006080004037efa");
}

TEST(MavlinkFrame, HeartbeatTestVectorDecodes) {
  const Bytes wire = from_hex("fd 09 00 00 07 ff be 00 00 00 00 00 00 00 06 08 00 04 03 7e fa");
  mav::Parser parser;
  const auto frames = parse_all(parser, wire);
  ASSERT_EQ(frames.size(), 1u);
  const auto& f = frames[0];
  EXPECT_EQ(f.header.seq, 7);
  EXPECT_EQ(f.header.sysid, 255);
  EXPECT_EQ(f.header.compid, 190);
  EXPECT_EQ(f.header.msgid, 0u);
  EXPECT_EQ(f.header.payload_len, 9);
  EXPECT_FALSE(f.is_signed);
  mav::Frame frame;
  frame.header = f.header;
  frame.info = mav::find_message(0);
  frame.payload = f.payload;
  const auto hb = mav::decode<mav::Heartbeat>(frame);
  ASSERT_TRUE(hb);
  EXPECT_EQ(hb->type, 6);
  EXPECT_EQ(hb->autopilot, 8);
  EXPECT_EQ(hb->base_mode, 0);
  EXPECT_EQ(hb->system_status, 4);
  EXPECT_EQ(hb->mavlink_version, 3);
  EXPECT_EQ(hb->custom_mode, 0u);
  EXPECT_FALSE(mav::decode<mav::SysStatus>(frame)) << "a HEARTBEAT frame is not a SYS_STATUS";
  EXPECT_EQ(parser.stats().frames_ok, 1u);
  EXPECT_EQ(parser.stats().garbage_bytes, 0u);
}

// ---- round trips of every message type

namespace {
// Sets every element of the field named `target` to all-ones bits, all others to zero.
struct Only {
  std::string_view target;
  template <class T>
  void operator()(std::string_view name, T& f) {
    if constexpr (mav::FieldShape<T>::kArray) {
      for (auto& e : f) set(name, e);
    } else {
      set(name, f);
    }
  }
  void operator()(mav::ExtensionsBegin) {}
  template <class E>
  void set(std::string_view name, E& e) {
    using U = mav::detail::UintOfSize<E>;
    e = name == target ? std::bit_cast<E>(static_cast<U>(~U{0})) : E{};
  }
};
}  // namespace

template <class M>
class MavlinkRoundTrip : public ::testing::Test {};
using AllMessageTypes =
    ::testing::Types<mav::Heartbeat, mav::SysStatus, mav::AttitudeQuaternion, mav::LocalPositionNed, mav::ServoOutputRaw,
                     mav::CommandLong, mav::CommandAck, mav::SetAttitudeTarget, mav::AttitudeTarget,
                     mav::SetPositionTargetLocalNed, mav::HighresImu, mav::AttPosMocap, mav::ButtonChange,
                     mav::Odometry, mav::ActuatorOutputStatus>;
TYPED_TEST_SUITE(MavlinkRoundTrip, AllMessageTypes);

TYPED_TEST(MavlinkRoundTrip, RandomValuesSurviveEncodeParseDecode) {
  using M = TypeParam;
  phui::Rng rng(phui::derive_seed(2024, M::kId));
  mav::Parser parser;
  for (int trial = 0; trial < 64; ++trial) {
    const M sent = random_message<M>(rng);
    const mav::FrameIds ids{static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()),
                            static_cast<uint8_t>(rng())};
    const Bytes wire = encode_bytes(sent, ids);
    int got = 0;
    parser.feed(wire, [&](const mav::Frame& f) {
      ++got;
      EXPECT_EQ(f.header.msgid, M::kId);
      EXPECT_EQ(f.header.seq, ids.seq);
      EXPECT_EQ(f.header.sysid, ids.sysid);
      EXPECT_EQ(f.header.compid, ids.compid);
      EXPECT_EQ(f.header.compat_flags, ids.compat_flags);
      EXPECT_EQ(f.raw.size(), wire.size());
      const auto back = mav::decode<M>(f);
      ASSERT_TRUE(back);
      EXPECT_EQ(bits_of(*back), bits_of(sent)) << "trial " << trial;
    });
    ASSERT_EQ(got, 1) << "trial " << trial;
  }
  EXPECT_EQ(parser.stats().frames_ok, 64u);
  EXPECT_EQ(parser.stats().garbage_bytes + parser.stats().crc_errors + parser.stats().skipped_bytes, 0u);
}

TYPED_TEST(MavlinkRoundTrip, EachFieldLandsAtItsOwnBytes) {
  // one field non-zero at a time: exactly that field's bytes are non-zero in the payload,
  // so fields never overlap and the whole payload is covered
  using M = TypeParam;
  constexpr std::size_t len = mav::kPayloadLen<M>;
  std::array<int, len> owner{};
  owner.fill(-1);
  const auto infos = mav::field_infos(M::kId);
  for (std::size_t i = 0; i < infos.size(); ++i) {
    const auto& fi = infos[i];
    M m{};
    M::fields(m, Only{fi.name});
    std::array<uint8_t, len> payload{};
    mav::pack(m, std::span<uint8_t, len>(payload));
    const std::size_t size = (fi.array_length ? fi.array_length : 1) * fi.element_size;
    for (std::size_t b = 0; b < len; ++b) {
      const bool inside = b >= fi.offset && b < fi.offset + size;
      EXPECT_EQ(payload[b], inside ? 0xFF : 0x00) << fi.name << " byte " << b;
      if (inside) {
        EXPECT_EQ(owner[b], -1) << "byte " << b << " claimed twice";
        owner[b] = static_cast<int>(i);
      }
    }
  }
  for (std::size_t b = 0; b < len; ++b) EXPECT_NE(owner[b], -1) << "byte " << b << " belongs to no field";
}

TEST(MavlinkMessages, OffsetsOfExtensionFieldsAsInCommonXml) {
  // anchors from common.xml (base fields sorted by size, extensions appended in order);
  // the full field tables are compared against node-mavlink in tests/node
  auto offset = [](uint32_t id, std::string_view name) -> long {
    for (const auto& f : mav::field_infos(id))
      if (f.name == name) return static_cast<long>(f.offset);
    return -1;
  };
  EXPECT_EQ(offset(331, "frame_id"), 228);
  EXPECT_EQ(offset(331, "reset_counter"), 230);
  EXPECT_EQ(offset(331, "quality"), 232);
  EXPECT_EQ(offset(36, "port"), 20);
  EXPECT_EQ(offset(36, "servo9_raw"), 21);
  EXPECT_EQ(offset(36, "servo16_raw"), 35);
  EXPECT_EQ(offset(77, "progress"), 3);
  EXPECT_EQ(offset(77, "result_param2"), 4);
  EXPECT_EQ(offset(77, "target_component"), 9);
  EXPECT_EQ(offset(82, "type_mask"), 38);
  EXPECT_EQ(offset(82, "thrust_body"), 39);
  EXPECT_EQ(offset(105, "id"), 62);
  EXPECT_EQ(offset(138, "covariance"), 36);
  EXPECT_EQ(offset(31, "repr_offset_q"), 32);
  EXPECT_EQ(offset(1, "onboard_control_sensors_present_extended"), 31);
  EXPECT_EQ(offset(375, "actuator"), 12);
  EXPECT_EQ(offset(0, "no_such_field"), -1);
  EXPECT_TRUE(mav::field_infos(12345).empty());
}

// ---- trimming and zero-fill

TEST(MavlinkFrame, TrailingZerosAreTrimmedButOneByteKept) {
  // all-zero payload: one byte goes out
  mav::Heartbeat zero;
  zero.mavlink_version = 0;
  const Bytes z = encode_bytes(zero);
  EXPECT_EQ(z[1], 1);
  EXPECT_EQ(z.size(), mav::kHeaderLen + 1 + mav::kChecksumLen);

  // COMMAND_ACK with only the base fields set: the 7 extension bytes are trimmed
  mav::CommandAck ack;
  ack.command = 400;
  ack.result = 0;  // MAV_RESULT_ACCEPTED: zero, trimmed too
  const Bytes a = encode_bytes(ack);
  EXPECT_EQ(a[1], 2) << "command (2 bytes) kept, result and extensions trimmed";

  // zeros in the middle stay
  mav::CommandAck mid;
  mid.command = 0;
  mid.target_component = 1;
  const Bytes m = encode_bytes(mid);
  EXPECT_EQ(m[1], 10);
}

TEST(MavlinkFrame, ShortPayloadIsZeroFilledNotLeftFromThePreviousFrame) {
  // a full ODOMETRY with every byte non-zero, then a trimmed one: the second must read
  // zeros where it sent nothing, not the first frame's bytes
  mav::Odometry full;
  full.time_usec = ~uint64_t{0};
  full.x = full.y = full.z = -1.0f;
  full.q = {0.5f, 0.5f, 0.5f, 0.5f};
  full.pose_covariance.fill(2.0f);
  full.velocity_covariance.fill(3.0f);
  full.frame_id = 20;
  full.child_frame_id = 12;
  full.reset_counter = 9;
  full.estimator_type = 6;
  full.quality = -1;
  mav::Odometry small;
  small.time_usec = 42;
  small.q = {0.0f, 0.0f, 0.0f, 0.0f};
  Bytes stream = encode_bytes(full);
  const Bytes second = encode_bytes(small);
  EXPECT_EQ(second[1], 1) << "only the low byte of time_usec is non-zero";
  stream.insert(stream.end(), second.begin(), second.end());

  std::vector<mav::Odometry> got;
  mav::Parser parser;
  parser.feed(stream, [&](const mav::Frame& f) {
    got.push_back(*mav::decode<mav::Odometry>(f));
    EXPECT_TRUE(std::all_of(f.payload.begin() + f.header.payload_len, f.payload.end(), [](uint8_t b) { return b == 0; }));
  });
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(bits_of(got[0]), bits_of(full));
  EXPECT_EQ(bits_of(got[1]), bits_of(small));
  EXPECT_EQ(got[1].quality, 0);
  EXPECT_EQ(got[1].pose_covariance[20], 0.0f);
}

TEST(MavlinkFrame, ZeroLengthPayloadDecodesAsAllZero) {
  // node-mavlink trims an all-zero payload to nothing; accept it
  const auto* info = mav::find_message("ATTITUDE_TARGET");
  const Bytes f = raw_frame(info->id, {}, info->crc_extra);
  const auto frames = parse_all(f);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].header.payload_len, 0);
  mav::Frame frame;
  frame.header = frames[0].header;
  frame.payload = frames[0].payload;
  const auto t = mav::decode<mav::AttitudeTarget>(frame);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->q[0], 0.0f);
  EXPECT_EQ(t->thrust, 0.0f);
}

// ---- 24-bit ids

TEST(MavlinkFrame, TwentyFourBitIdsAreLittleEndianOnTheWire) {
  phui::Rng rng(331);
  const auto odo = random_message<mav::Odometry>(rng);
  const Bytes o = encode_bytes(odo);
  EXPECT_EQ(o[7], 0x4B);  // 331 = 0x00014B
  EXPECT_EQ(o[8], 0x01);
  EXPECT_EQ(o[9], 0x00);
  const auto act = random_message<mav::ActuatorOutputStatus>(rng);
  const Bytes a = encode_bytes(act);
  EXPECT_EQ(a[7], 0x77);  // 375 = 0x000177
  EXPECT_EQ(a[8], 0x01);
  const auto btn = random_message<mav::ButtonChange>(rng);
  const Bytes b = encode_bytes(btn);
  EXPECT_EQ(b[7], 0x01);  // 257 = 0x000101
  EXPECT_EQ(b[8], 0x01);

  Bytes stream = o;
  stream.insert(stream.end(), a.begin(), a.end());
  stream.insert(stream.end(), b.begin(), b.end());
  std::vector<uint32_t> ids;
  mav::Parser parser;
  parser.feed(stream, [&](const mav::Frame& f) {
    ids.push_back(f.header.msgid);
    if (f.header.msgid == 331) {
      EXPECT_EQ(bits_of(*mav::decode<mav::Odometry>(f)), bits_of(odo));
    } else if (f.header.msgid == 375) {
      EXPECT_EQ(bits_of(*mav::decode<mav::ActuatorOutputStatus>(f)), bits_of(act));
    } else if (f.header.msgid == 257) {
      EXPECT_EQ(bits_of(*mav::decode<mav::ButtonChange>(f)), bits_of(btn));
    }
  });
  EXPECT_EQ(ids, (std::vector<uint32_t>{331, 375, 257}));
}

// ---- hostile input

namespace {
Bytes heartbeat_frame(uint8_t seq) {
  mav::Heartbeat hb;
  hb.type = 2;
  hb.autopilot = 12;
  hb.custom_mode = 0x01020304u + seq;
  return encode_bytes(hb, {.seq = seq, .sysid = 1, .compid = 1});
}
Bytes cat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}
}  // namespace

TEST(MavlinkParser, CorruptedCrcIsCountedAndTheNextFrameRecovered) {
  Bytes bad = heartbeat_frame(1);
  bad.back() ^= 0x55;
  const Bytes good = heartbeat_frame(2);
  mav::Parser parser;
  const auto frames = parse_all(parser, cat({bad, good}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].raw, good);
  EXPECT_EQ(parser.stats().crc_errors, 1u);
  EXPECT_EQ(parser.stats().garbage_bytes, bad.size());
}

TEST(MavlinkParser, EverySingleBitFlipIsRejectedAndTheFollowingFrameRecovered) {
  // CRC-16 detects every single-bit error; whatever the flipped bit does to the framing
  // (start byte, length, flags, id), the frame after it must still come through intact
  const Bytes frame = heartbeat_frame(1);
  const Bytes good = heartbeat_frame(2);
  for (std::size_t byte = 0; byte < frame.size(); ++byte) {
    for (int bit = 0; bit < 8; ++bit) {
      Bytes bad = frame;
      bad[byte] ^= static_cast<uint8_t>(1u << bit);
      mav::Parser parser;
      const auto frames = parse_all(parser, cat({bad, good, good}));
      ASSERT_EQ(frames.size(), 2u) << "flip byte " << byte << " bit " << bit;
      EXPECT_EQ(frames[0].raw, good);
      EXPECT_EQ(frames[1].raw, good);
      const auto& s = parser.stats();
      EXPECT_EQ(s.frame_bytes + s.skipped_bytes + s.garbage_bytes, bad.size() + 2 * good.size());
    }
  }
}

TEST(MavlinkParser, TruncatedFrameIsSkippedAndCountedAtEndOfInput) {
  const Bytes good = heartbeat_frame(3);
  for (std::size_t cut = 1; cut < good.size(); ++cut) {
    const Bytes part(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut));
    // mid-stream: the cut frame swallows the start of the next one, which is still found
    mav::Parser parser;
    auto frames = parse_all(parser, cat({part, good}));
    ASSERT_EQ(frames.size(), 1u) << "cut " << cut;
    EXPECT_EQ(frames[0].raw, good);
    // at the end of a datagram: counted as truncated, nothing yielded
    mav::Parser tail;
    frames = parse_all(tail, cat({good, part}));
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_GE(tail.stats().truncated, 1u) << "cut " << cut;
    EXPECT_EQ(tail.buffered(), 0u);
  }
}

TEST(MavlinkParser, OversizedLengthForAKnownIdIsBadLength) {
  // HEARTBEAT is 9 bytes at most; a frame claiming 40 is not a HEARTBEAT, whatever its CRC
  const Bytes payload(40, 0x11);
  const Bytes big = raw_frame(0, payload, 50);
  const Bytes good = heartbeat_frame(4);
  mav::Parser parser;
  const auto frames = parse_all(parser, cat({big, good}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].raw, good);
  EXPECT_EQ(parser.stats().bad_length, 1u);
}

TEST(MavlinkParser, UnknownIdsAreSkippedWholeAndCounted) {
  // a well-formed frame of a message this link does not know (PX4 sends dozens)
  const Bytes payload = {0xFD, 0x05, 0x00, 0xFD, 0x00, 0x00, 1, 2, 3, 4, 5, 0xFD};  // stray start bytes inside
  const Bytes unknown = raw_frame(0x123456, payload, 0x42);
  const Bytes good = heartbeat_frame(5);
  mav::Parser parser;
  auto frames = parse_all(parser, cat({unknown, good, unknown}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].raw, good);
  EXPECT_EQ(parser.stats().unknown_ids, 2u) << "the last one is confirmed by the end of input";
  EXPECT_EQ(parser.stats().skipped_bytes, 2 * unknown.size());
  EXPECT_EQ(parser.stats().garbage_bytes, 0u);
}

TEST(MavlinkParser, UnknownIdCandidateDoesNotSwallowAValidFrameInsideIt) {
  // a stray 0xFD whose "header" claims an unknown id and a length that covers a valid
  // frame and ends right before another one: the valid frame inside must not be skipped
  const Bytes good = heartbeat_frame(6);
  const Bytes good2 = heartbeat_frame(7);
  Bytes fake = {mav::kStx, 0, 0x00, 0x00, 9, 9, 9, 0x56, 0x34, 0x12};  // unknown id 0x123456
  fake[1] = static_cast<uint8_t>(good.size() - mav::kChecksumLen);     // ends exactly where good2 starts
  mav::Parser parser;
  const auto frames = parse_all(parser, cat({fake, good, good2}));
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames[0].raw, good);
  EXPECT_EQ(frames[1].raw, good2);
  EXPECT_EQ(parser.stats().unknown_ids, 0u);
  EXPECT_EQ(parser.stats().garbage_bytes, fake.size());
}

TEST(MavlinkParser, UnknownIncompatFlagsAreDropped) {
  // a frame with a correct CRC but an incompatibility bit this codec does not implement
  mav::Heartbeat hb;
  hb.type = 1;
  std::array<uint8_t, 9> payload{};
  mav::pack(hb, std::span<uint8_t, 9>(payload));
  const Bytes odd = raw_frame(0, payload, 50, /*incompat=*/0x02);
  const Bytes good = heartbeat_frame(8);
  mav::Parser parser;
  const auto frames = parse_all(parser, cat({odd, good}));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].raw, good);
  EXPECT_EQ(parser.stats().unsupported_incompat_flags, 1u);
}

TEST(MavlinkParser, ChunkingDoesNotMatter) {
  // the same stream fed whole, byte by byte and in random chunks gives the same frames
  phui::Rng rng(99);
  Bytes stream;
  for (int i = 0; i < 50; ++i) {
    const Bytes f = i % 2 ? encode_bytes(random_message<mav::Odometry>(rng)) : heartbeat_frame(static_cast<uint8_t>(i));
    stream.insert(stream.end(), f.begin(), f.end());
    stream.push_back(static_cast<uint8_t>(rng()));  // one byte of noise between frames
  }
  const auto whole = parse_all(stream);
  ASSERT_EQ(whole.size(), 50u);
  mav::Parser bytewise;
  std::vector<Received> a;
  for (const uint8_t b : stream) {
    const auto got = parse_all(bytewise, std::span<const uint8_t>(&b, 1), false);
    a.insert(a.end(), got.begin(), got.end());
  }
  mav::Parser chunked;
  std::vector<Received> c;
  for (std::size_t i = 0; i < stream.size();) {
    const std::size_t n = std::min<std::size_t>(stream.size() - i, rng() % 40);
    const auto got = parse_all(chunked, std::span<const uint8_t>(stream).subspan(i, n), false);
    c.insert(c.end(), got.begin(), got.end());
    i += n;
  }
  ASSERT_EQ(a.size(), whole.size());
  ASSERT_EQ(c.size(), whole.size());
  for (std::size_t i = 0; i < whole.size(); ++i) {
    EXPECT_EQ(a[i].raw, whole[i].raw);
    EXPECT_EQ(c[i].raw, whole[i].raw);
  }
}

namespace {

// A random valid frame of a random known message type.
Bytes random_valid_frame(phui::Rng& rng) {
  Bytes out;
  const std::size_t which = rng() % mav::kKnownMessages.size();
  std::size_t i = 0;
  mav::for_each_message_type([&]<class M>(std::type_identity<M>) {
    if (i++ != which) return;
    M m = random_message<M>(rng);
    // zero a random tail so that trimming varies
    std::array<uint8_t, mav::kPayloadLen<M>> p{};
    mav::pack(m, std::span<uint8_t, mav::kPayloadLen<M>>(p));
    std::fill(p.begin() + static_cast<std::ptrdiff_t>(rng() % (p.size() + 1)), p.end(), uint8_t{0});
    m = mav::unpack<M>(std::span<const uint8_t, mav::kPayloadLen<M>>(p));
    out = encode_bytes(m, {static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng()), static_cast<uint8_t>(rng())});
  });
  return out;
}

}  // namespace

TEST(MavlinkParser, LongRandomGarbageWithValidFramesInterleaved) {
  // 2000 valid frames separated by every kind of noise: random bytes, bursts of start
  // bytes, bit-flipped frames, truncated frames, well-formed unknown-id frames, fake
  // headers of known ids. Every valid frame must come out, intact and in order, and
  // nothing else; every byte must be accounted for.
  phui::Rng rng(20240601);
  Bytes stream;
  std::vector<Bytes> expected;
  uint64_t unknown_sent = 0;
  for (int i = 0; i < 2000; ++i) {
    switch (rng() % 7) {
      case 0: {  // random bytes
        const std::size_t n = rng() % 64;
        for (std::size_t k = 0; k < n; ++k) stream.push_back(static_cast<uint8_t>(rng()));
        break;
      }
      case 1: {  // start-byte-heavy noise
        const std::size_t n = rng() % 64;
        for (std::size_t k = 0; k < n; ++k) stream.push_back(rng() % 3 ? mav::kStx : static_cast<uint8_t>(rng()));
        break;
      }
      case 2: {  // a valid frame with one bit flipped
        Bytes f = random_valid_frame(rng);
        f[rng() % f.size()] ^= static_cast<uint8_t>(1u << (rng() % 8));
        stream.insert(stream.end(), f.begin(), f.end());
        break;
      }
      case 3: {  // a truncated frame
        const Bytes f = random_valid_frame(rng);
        stream.insert(stream.end(), f.begin(), f.begin() + static_cast<std::ptrdiff_t>(1 + rng() % (f.size() - 1)));
        break;
      }
      case 4: {  // a well-formed frame of an unknown message
        Bytes payload(1 + rng() % 40);
        for (auto& b : payload) b = static_cast<uint8_t>(rng());
        payload.back() |= 1;  // no trailing zero
        const Bytes f = raw_frame(0x800000 | static_cast<uint32_t>(rng() % 0x7FFFFF), payload,
                                  static_cast<uint8_t>(rng()));
        stream.insert(stream.end(), f.begin(), f.end());
        ++unknown_sent;
        break;
      }
      case 5: {  // a fake header of a known id followed by random bytes
        const auto& info = mav::kKnownMessages[rng() % mav::kKnownMessages.size()];
        stream.insert(stream.end(), {mav::kStx, static_cast<uint8_t>(rng() % (info.payload_len + 1)), 0, 0, 1, 1, 1,
                                     static_cast<uint8_t>(info.id), static_cast<uint8_t>(info.id >> 8), 0});
        const std::size_t n = rng() % 32;
        for (std::size_t k = 0; k < n; ++k) stream.push_back(static_cast<uint8_t>(rng()));
        break;
      }
      default: break;  // frames back to back
    }
    const Bytes f = random_valid_frame(rng);
    stream.insert(stream.end(), f.begin(), f.end());
    expected.push_back(f);
  }

  mav::Parser parser;
  std::vector<Bytes> got;
  for (std::size_t i = 0; i < stream.size();) {  // random chunking, as from a serial port
    const std::size_t n = std::min<std::size_t>(stream.size() - i, 1 + rng() % 300);
    parser.feed(std::span<const uint8_t>(stream).subspan(i, n),
                [&](const mav::Frame& f) { got.emplace_back(f.raw.begin(), f.raw.end()); });
    i += n;
  }
  parser.finish([&](const mav::Frame& f) { got.emplace_back(f.raw.begin(), f.raw.end()); });

  ASSERT_EQ(got.size(), expected.size());
  for (std::size_t i = 0; i < expected.size(); ++i) ASSERT_EQ(got[i], expected[i]) << "frame " << i;
  const auto& s = parser.stats();
  EXPECT_EQ(s.frames_ok, expected.size());
  EXPECT_GT(s.crc_errors, 0u);
  EXPECT_GT(s.bad_length, 0u);
  EXPECT_GT(s.unsupported_incompat_flags, 0u);
  EXPECT_GT(s.unknown_ids, 0u);
  EXPECT_LE(s.unknown_ids, unknown_sent + s.unsupported_incompat_flags);
  EXPECT_EQ(s.frame_bytes + s.skipped_bytes + s.garbage_bytes, stream.size());
  EXPECT_EQ(parser.buffered(), 0u);
}

TEST(MavlinkParser, PureNoiseYieldsNothingAndNeverOverflows) {
  // a megabyte of random bytes, then a megabyte biased to start bytes and known ids
  phui::Rng rng(5);
  Bytes noise(1 << 20);
  for (auto& b : noise) b = static_cast<uint8_t>(rng());
  Bytes biased(1 << 20);
  for (std::size_t i = 0; i < biased.size(); ++i) {
    const uint64_t r = rng();
    biased[i] = (r & 3) == 0 ? mav::kStx : (r & 3) == 1 ? static_cast<uint8_t>(r >> 8 & 1) : static_cast<uint8_t>(r >> 16);
  }
  for (const Bytes* input : {&noise, &biased}) {
    mav::Parser parser;
    uint64_t frames = 0;
    parser.feed(*input, [&](const mav::Frame&) { ++frames; });
    parser.finish([&](const mav::Frame&) { ++frames; });
    EXPECT_EQ(frames, 0u);
    const auto& s = parser.stats();
    EXPECT_EQ(s.frame_bytes + s.skipped_bytes + s.garbage_bytes, input->size());
    // then the same parser still decodes a clean frame
    const Bytes good = heartbeat_frame(9);
    EXPECT_EQ(parse_all(parser, good).size(), 1u);
  }
}

// ---- encoder errors

TEST(MavlinkEncoder, RejectsWhatItCannotFrame) {
  const auto& info = *mav::find_message("HEARTBEAT");
  std::array<uint8_t, mav::kMaxPacketLen> out{};
  const Bytes too_long(10, 1);
  EXPECT_EQ(mav::encode_frame(info, {}, too_long, out).error, mav::EncodeError::PayloadTooLong);
  std::array<uint8_t, 20> small{};  // a full heartbeat needs 21
  const Bytes payload(9, 1);
  const auto r = mav::encode_frame(info, {}, payload, small);
  EXPECT_EQ(r.error, mav::EncodeError::BufferTooSmall);
  EXPECT_EQ(r.size, 0u);
  EXPECT_TRUE(std::all_of(small.begin(), small.end(), [](uint8_t b) { return b == 0; })) << "nothing written";
  mav::SignRequest sign;
  sign.timestamp = uint64_t{1} << 48;
  EXPECT_EQ(mav::encode_frame(info, {}, payload, out, &sign).error, mav::EncodeError::TimestampOutOfRange);
  EXPECT_STRNE(mav::to_string(mav::EncodeError::BufferTooSmall), "unknown");
}

// ---- signing

namespace {
mav::SigningKey test_key(uint8_t seed) {
  mav::SigningKey k;
  for (std::size_t i = 0; i < k.bytes.size(); ++i) k.bytes[i] = static_cast<uint8_t>(seed + 7 * i);
  return k;
}
}  // namespace

TEST(MavlinkSigning, SignedFrameLayoutAndSignatureFollowTheSpec) {
  mav::SignRequest sign{test_key(1), 3, 0x0000123456789ABCull};
  const Bytes f = encode_bytes(mav::Heartbeat{}, {.seq = 1, .sysid = 2, .compid = 3}, &sign);
  const std::size_t len = f[1];
  ASSERT_EQ(f.size(), mav::kHeaderLen + len + mav::kChecksumLen + mav::kSignatureLen);
  EXPECT_EQ(f[2], mav::kIncompatSigned);
  const std::size_t s = mav::kHeaderLen + len + mav::kChecksumLen;
  EXPECT_EQ(f[s], 3) << "link id";
  EXPECT_EQ(hex(std::span<const uint8_t>(f).subspan(s + 1, 6)), "bc9a78563412") << "48-bit timestamp, little-endian";
  // signature = SHA-256(key | header | payload | crc | link_id | timestamp)[0..6]
  mav::Sha256 h;
  h.update(sign.key.bytes);
  h.update(std::span<const uint8_t>(f).first(mav::kHeaderLen));                  // header
  h.update(std::span<const uint8_t>(f).subspan(mav::kHeaderLen, len));           // payload
  h.update(std::span<const uint8_t>(f).subspan(mav::kHeaderLen + len, 2));       // crc
  h.update(std::span<const uint8_t>(f).subspan(s, 7));                           // link id + timestamp
  const auto digest = h.finish();
  EXPECT_EQ(hex(std::span<const uint8_t>(f).subspan(s + 7, 6)), hex(std::span<const uint8_t>(digest).first(6)));
}

TEST(MavlinkSigning, SignThenVerify) {
  const auto key = test_key(1);
  mav::SignRequest sign{key, 7, 1000};
  phui::Rng rng(3);
  const auto sent = random_message<mav::SetAttitudeTarget>(rng);
  const Bytes f = encode_bytes(sent, {.seq = 9}, &sign);
  mav::ParserConfig cfg;
  cfg.key = key;
  mav::Parser parser(cfg);
  int got = 0;
  parser.feed(f, [&](const mav::Frame& fr) {
    ++got;
    EXPECT_TRUE(fr.is_signed);
    EXPECT_TRUE(fr.signature_verified);
    EXPECT_EQ(fr.signature.link_id, 7);
    EXPECT_EQ(fr.signature.timestamp, 1000u);
    EXPECT_EQ(bits_of(*mav::decode<mav::SetAttitudeTarget>(fr)), bits_of(sent));
  });
  EXPECT_EQ(got, 1);
}

TEST(MavlinkSigning, TamperedOrWronglyKeyedFramesAreRejected) {
  const auto key = test_key(1);
  mav::SignRequest sign{key, 0, 555};
  mav::Heartbeat hb;
  hb.custom_mode = 77;
  const Bytes good = encode_bytes(hb, {.seq = 1}, &sign);
  mav::ParserConfig cfg;
  cfg.key = key;

  // a payload byte changed and the CRC recomputed: only the signature can tell
  Bytes tampered = good;
  const std::size_t len = tampered[1];
  tampered[mav::kHeaderLen] ^= 0x01;
  uint16_t crc = mav::crc_x25(std::span<const uint8_t>(tampered.data() + 1, mav::kHeaderLen - 1 + len));
  crc = mav::crc_accumulate(50, crc);
  tampered[mav::kHeaderLen + len] = static_cast<uint8_t>(crc);
  tampered[mav::kHeaderLen + len + 1] = static_cast<uint8_t>(crc >> 8);
  {
    mav::Parser parser(cfg);
    EXPECT_TRUE(parse_all(parser, cat({tampered, heartbeat_frame(2)})).size() == 1);
    EXPECT_EQ(parser.stats().bad_signature, 1u);
    EXPECT_EQ(parser.stats().crc_errors, 0u);
  }
  // the timestamp changed (replaying with a new time): signature no longer matches
  Bytes retimed = good;
  retimed[mav::kHeaderLen + len + mav::kChecksumLen + 1] ^= 0x80;
  {
    mav::Parser parser(cfg);
    EXPECT_TRUE(parse_all(parser, retimed).empty());
    EXPECT_EQ(parser.stats().bad_signature, 1u);
  }
  // another key
  {
    mav::ParserConfig other;
    other.key = test_key(2);
    mav::Parser parser(other);
    EXPECT_TRUE(parse_all(parser, good).empty());
    EXPECT_EQ(parser.stats().bad_signature, 1u);
  }
  // untouched: accepted
  {
    mav::Parser parser(cfg);
    const auto frames = parse_all(parser, good);
    ASSERT_EQ(frames.size(), 1u);
    EXPECT_TRUE(frames[0].verified);
  }
}

TEST(MavlinkSigning, PolicyForSignedWithoutKeyAndUnsignedWithKey) {
  mav::SignRequest sign{test_key(1), 0, 1};
  const Bytes signed_frame = encode_bytes(mav::Heartbeat{}, {}, &sign);
  const Bytes unsigned_frame = heartbeat_frame(1);

  // no key, default: signed frames accepted, marked unverified
  auto frames = parse_all(signed_frame);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(frames[0].is_signed);
  EXPECT_FALSE(frames[0].verified);
  // no key, strict: dropped
  mav::ParserConfig strict;
  strict.accept_signed_without_key = false;
  mav::Parser p1(strict);
  EXPECT_TRUE(parse_all(p1, signed_frame).empty());
  EXPECT_EQ(p1.stats().signed_rejected, 1u);
  // key, default: unsigned frames still accepted
  mav::ParserConfig keyed;
  keyed.key = test_key(1);
  EXPECT_EQ(parse_all(unsigned_frame, keyed).size(), 1u);
  // key, strict: unsigned dropped, signed accepted
  keyed.accept_unsigned = false;
  mav::Parser p2(keyed);
  EXPECT_EQ(parse_all(p2, cat({unsigned_frame, signed_frame})).size(), 1u);
  EXPECT_EQ(p2.stats().unsigned_rejected, 1u);
}
