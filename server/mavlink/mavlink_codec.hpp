#pragma once
// MAVLink v2 framing (PROTOCOLS.md "MAVLink v2"): CRC-16/MCRF4XX with CRC_EXTRA, the frame
// encoder, the streaming parser and optional packet signing. Typed messages live in
// mavlink_messages.hpp; NED <-> NWU conversions in ned_nwu.hpp.
//
// Wire format of one frame (all multi-byte numbers little-endian):
//   0xFD | len | incompat_flags | compat_flags | seq | sysid | compid | msgid (3 bytes)
//   | payload (len bytes, trailing zeros trimmed) | CRC (2) | [signature (13)]
// CRC = CRC-16/MCRF4XX over bytes 1 .. 9+len, then the message's CRC_EXTRA byte.
// Signature (incompat flag 0x01) = link_id (1) | timestamp (6, 10 µs since 2015-01-01)
//   | first 6 bytes of SHA-256(secret_key (32) | bytes 0 .. 9+len+2 | link_id | timestamp).
//
// Allocation-free: the encoder writes into the caller's buffer (at most kMaxPacketLen
// bytes); the parser owns one fixed buffer. Nothing here knows about sockets or threads.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <utility>

namespace phui::mavlink {

inline constexpr uint8_t kStx = 0xFD;    // MAVLink v2 start byte
inline constexpr std::size_t kHeaderLen = 10;
inline constexpr std::size_t kChecksumLen = 2;
inline constexpr std::size_t kSignatureLen = 13;
inline constexpr std::size_t kMaxPayloadLen = 255;
inline constexpr std::size_t kMaxPacketLen = kHeaderLen + kMaxPayloadLen + kChecksumLen + kSignatureLen;
static_assert(kMaxPacketLen == 280);

inline constexpr uint8_t kIncompatSigned = 0x01;
inline constexpr uint8_t kIncompatSupported = kIncompatSigned;  // frames with other bits are dropped
inline constexpr uint32_t kMaxMsgId = 0xFFFFFF;                 // 24-bit ids

// ---- CRC-16/MCRF4XX (the "X.25" CRC of MAVLink): poly 0x1021 reflected, init 0xFFFF,
// no final xor. crc_x25("123456789") == 0x6F91.
inline constexpr uint16_t kCrcInit = 0xFFFF;

constexpr uint16_t crc_accumulate(uint8_t byte, uint16_t crc) {
  uint8_t tmp = static_cast<uint8_t>(byte ^ static_cast<uint8_t>(crc & 0xFF));
  tmp = static_cast<uint8_t>(tmp ^ static_cast<uint8_t>(tmp << 4));
  return static_cast<uint16_t>((crc >> 8) ^ (uint16_t{tmp} << 8) ^ (uint16_t{tmp} << 3) ^ (tmp >> 4));
}

constexpr uint16_t crc_x25(std::span<const uint8_t> bytes, uint16_t crc = kCrcInit) {
  for (const uint8_t b : bytes) crc = crc_accumulate(b, crc);
  return crc;
}

constexpr uint16_t crc_x25(std::string_view text, uint16_t crc = kCrcInit) {
  for (const char c : text) crc = crc_accumulate(static_cast<uint8_t>(c), crc);
  return crc;
}

// ---- the messages this link knows (PROTOCOLS.md table). payload_len is the full length
// including the extension fields; a frame may carry fewer bytes (trimmed) but never more.
struct MessageInfo {
  uint32_t id = 0;
  std::string_view name;
  uint8_t crc_extra = 0;
  uint8_t payload_len = 0;
};

inline constexpr std::array<MessageInfo, 15> kKnownMessages{{
    {0, "HEARTBEAT", 50, 9},
    {1, "SYS_STATUS", 124, 43},
    {31, "ATTITUDE_QUATERNION", 246, 48},
    {32, "LOCAL_POSITION_NED", 185, 28},
    {36, "SERVO_OUTPUT_RAW", 222, 37},
    {76, "COMMAND_LONG", 152, 33},
    {77, "COMMAND_ACK", 143, 10},
    {82, "SET_ATTITUDE_TARGET", 49, 51},
    {83, "ATTITUDE_TARGET", 22, 37},
    {84, "SET_POSITION_TARGET_LOCAL_NED", 143, 53},
    {105, "HIGHRES_IMU", 93, 63},
    {138, "ATT_POS_MOCAP", 109, 120},
    {257, "BUTTON_CHANGE", 131, 9},
    {331, "ODOMETRY", 91, 233},
    {375, "ACTUATOR_OUTPUT_STATUS", 251, 140},
}};

// The table entry of a message id / name, or nullptr when this link does not know it.
constexpr const MessageInfo* find_message(uint32_t id) {
  for (const auto& m : kKnownMessages)
    if (m.id == id) return &m;
  return nullptr;
}
constexpr const MessageInfo* find_message(std::string_view name) {
  for (const auto& m : kKnownMessages)
    if (m.name == name) return &m;
  return nullptr;
}

// ---- signing
struct SigningKey {
  std::array<uint8_t, 32> bytes{};  // the shared secret (MAVLink: 32 bytes)
};

struct Signature {
  uint8_t link_id = 0;
  uint64_t timestamp = 0;         // 48-bit, units of 10 µs since 2015-01-01 00:00 UTC
  std::array<uint8_t, 6> value{}; // first 6 bytes of the SHA-256
};

// How to sign an outgoing frame. The timestamp is the caller's (deterministic; the link
// layer keeps it monotonic per link as the MAVLink signing spec requires).
struct SignRequest {
  SigningKey key;
  uint8_t link_id = 0;
  uint64_t timestamp = 0;  // must fit in 48 bits
};

// The 6-byte signature of a signed frame `frame` (the 13-byte signature block already has
// link_id and timestamp filled; its last 6 bytes are ignored). frame.size() must be
// 10 + len + 2 + 13.
std::array<uint8_t, 6> compute_signature(const SigningKey& key, std::span<const uint8_t> frame);

// ---- encoder
struct FrameIds {
  uint8_t seq = 0;
  uint8_t sysid = 0;
  uint8_t compid = 0;
  uint8_t compat_flags = 0;
};

enum class EncodeError : uint8_t {
  None,
  PayloadTooLong,      // more bytes than the message's full payload length
  BufferTooSmall,      // `out` cannot hold the frame (kMaxPacketLen always suffices)
  MsgIdOutOfRange,     // id does not fit in 24 bits
  TimestampOutOfRange  // signing timestamp does not fit in 48 bits
};
const char* to_string(EncodeError e);

struct EncodeResult {
  std::size_t size = 0;  // bytes written to `out` (0 on error)
  EncodeError error = EncodeError::None;
  bool ok() const { return error == EncodeError::None; }
};

// (message info, ids, payload of at most info.payload_len bytes, optional signing)
//   => one MAVLink v2 frame in `out`: trailing zero payload bytes trimmed (>= 1 kept).
// A payload shorter than the full length is treated as zero-filled.
EncodeResult encode_frame(const MessageInfo& info, const FrameIds& ids, std::span<const uint8_t> payload,
                          std::span<uint8_t> out, const SignRequest* sign = nullptr);

// ---- streaming parser
struct FrameHeader {
  uint8_t payload_len = 0;  // as on the wire (after the sender's trimming)
  uint8_t incompat_flags = 0;
  uint8_t compat_flags = 0;
  uint8_t seq = 0;
  uint8_t sysid = 0;
  uint8_t compid = 0;
  uint32_t msgid = 0;
};

// One received, validated frame. The payload is zero-filled to the message's full length
// (and beyond, up to 255 bytes), so unpacking never reads past what was received.
struct Frame {
  FrameHeader header;
  const MessageInfo* info = nullptr;  // never null in a frame handed out by the parser
  std::array<uint8_t, kMaxPayloadLen> payload{};
  bool is_signed = false;
  bool signature_verified = false;  // true only if a key was configured and it matched
  Signature signature;              // valid when is_signed
  std::span<const uint8_t> raw;     // the frame's wire bytes; valid only inside the callback

  std::span<const uint8_t> full_payload() const { return {payload.data(), info ? info->payload_len : 0u}; }
};

// Counters. Every byte fed ends up in exactly one of frame_bytes, skipped_bytes and
// garbage_bytes once it has left the parser's buffer (see Parser::buffered()).
// The rejection counters count candidate frames: in a noisy stream a stray 0xFD followed by
// random bytes is a candidate too, so they also count line noise, not only real frames.
struct ParserStats {
  uint64_t frames_ok = 0;                   // frames handed out
  uint64_t crc_errors = 0;                  // known id, length fine, CRC wrong
  uint64_t unknown_ids = 0;                 // id not in kKnownMessages: skipped whole
  uint64_t bad_length = 0;                  // payload longer than the message's full length
  uint64_t unsupported_incompat_flags = 0;  // incompat bits other than "signed"
  uint64_t bad_signature = 0;               // key configured, signature did not match
  uint64_t signed_rejected = 0;             // signed, no key, policy says reject
  uint64_t unsigned_rejected = 0;           // unsigned, key configured, policy says reject
  uint64_t truncated = 0;                   // incomplete candidate at end of input
  uint64_t frame_bytes = 0;                 // bytes of frames handed out
  uint64_t skipped_bytes = 0;               // bytes of well-framed frames skipped whole
  uint64_t garbage_bytes = 0;               // bytes discarded while resynchronising
};

struct ParserConfig {
  std::optional<SigningKey> key;          // set: signatures of signed frames are verified
  bool accept_unsigned = true;            // with a key: also accept frames without signature
  bool accept_signed_without_key = true;  // without a key: accept signed frames unverified
};

// Parser: feed it bytes in any chunking; it hands out every valid frame in stream order.
// (bytes) => (frames, stats)
//
// Resynchronisation: a candidate frame that fails validation (bad flags, length, CRC) is
// dropped one byte at a time, and the search for the next 0xFD restarts at the byte after
// its start, so a valid frame hidden inside a bad candidate is still found.
// A frame with an unknown id cannot be validated (its CRC_EXTRA is unknown). It is skipped
// whole (counted in unknown_ids) when what follows it looks like a v2 header (0xFD, then
// supported incompat flags two bytes on) — or the input ends right after it — and no
// CRC-valid frame of a known message starts inside it; otherwise it is treated as noise.
// That is how real unknown traffic (a flight controller sends many more messages than this
// link knows) is skipped without letting a stray 0xFD in line noise swallow the valid
// frames after it. The look-ahead is why the buffer holds kMaxPacketLen + 3 bytes.
// A candidate is judged once its claimed length has arrived, so line noise can delay the
// frames behind it by up to that many bytes, never drop them.
//
// Signing: with a key, signatures are verified; replay protection (timestamps increasing
// per link id) is left to the link layer, which gets link id and timestamp in the Frame.
//
// Allocation-free, fixed buffer. Not thread-safe: one parser per link.
class Parser {
 public:
  explicit Parser(ParserConfig config = {}) : config_(std::move(config)) {}

  // Feeds bytes; calls on_frame(const Frame&) for each complete valid frame.
  template <class OnFrame>
  void feed(std::span<const uint8_t> bytes, OnFrame&& on_frame) {
    for (const uint8_t b : bytes) {
      push(b);
      while (const Frame* f = next()) on_frame(*f);
    }
  }

  // Declares the end of the input (e.g. the end of a UDP datagram: MAVLink frames never
  // span datagrams): an unknown-id frame complete at the end is skipped whole, incomplete
  // candidates are counted as truncated and rescanned for valid frames inside.
  template <class OnFrame>
  void finish(OnFrame&& on_frame) {
    at_end_ = true;
    while (const Frame* f = next()) on_frame(*f);
    at_end_ = false;
  }

  const ParserStats& stats() const { return stats_; }
  std::size_t buffered() const { return n_ - consume_; }  // bytes held, not yet accounted
  void reset();                                           // drop buffer and counters

 private:
  enum class Step : uint8_t { NeedMore, Yield, Progress };
  void push(uint8_t byte);
  const Frame* next();
  Step step();
  Step drop_garbage(std::size_t count);
  Step skip_frame(std::size_t total, uint64_t& counter);
  void drop(std::size_t count);

  ParserConfig config_;
  static constexpr std::size_t kLookahead = 3;  // STX, len, incompat_flags of the next frame
  bool known_frame_valid_at(std::size_t pos) const;
  bool next_header_plausible(std::size_t total) const;

  std::array<uint8_t, kMaxPacketLen + kLookahead> buf_{};  // one candidate + look-ahead
  std::size_t n_ = 0;
  std::size_t consume_ = 0;  // size of the frame handed out last, dropped on the next call
  bool at_end_ = false;
  Frame frame_;
  ParserStats stats_;
};

}  // namespace phui::mavlink
