// libFuzzer entry point for the MAVLink v2 streaming parser (server/mavlink/mavlink_codec).
// Not part of the default build (needs clang). Build and run by hand, e.g.:
//   clang++ -std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -I. -isystem /usr/include/eigen3 \
//     tests/fuzz/fuzz_mavlink_parser.cpp server/mavlink/mavlink_codec.cpp \
//     server/mavlink/mavlink_messages.cpp server/mavlink/sha256.cpp -o fuzz_mavlink_parser
//   ./fuzz_mavlink_parser -max_total_time=30
//
// Input: byte 0 picks the parser policy (signing key or not, accept flags), byte 1 the
// chunk size the stream is fed in; the rest is the byte stream. Beyond "no crash, no
// sanitizer report" it checks the parser's promises on every frame it hands out and the
// byte accounting at the end; a broken promise aborts.
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>

#include "server/mavlink/mavlink_codec.hpp"
#include "server/mavlink/mavlink_messages.hpp"

namespace mav = phui::mavlink;

namespace {

void check(bool ok) {
  if (!ok) std::abort();
}

// unpack then pack must give back the received (zero-filled) payload bit for bit
void check_typed_round_trip(const mav::Frame& f) {
  mav::for_each_message_type([&]<class M>(std::type_identity<M>) {
    if (M::kId != f.header.msgid) return;
    const auto m = mav::decode<M>(f);
    check(m.has_value());
    std::array<uint8_t, mav::kPayloadLen<M>> again{};
    mav::pack(*m, std::span<uint8_t, mav::kPayloadLen<M>>(again));
    for (std::size_t i = 0; i < again.size(); ++i) check(again[i] == f.payload[i]);
  });
}

void check_frame(const mav::Frame& f, const mav::ParserConfig& cfg) {
  check(f.info != nullptr);
  check(f.info->id == f.header.msgid);
  check(f.header.payload_len <= f.info->payload_len);
  check((f.header.incompat_flags & ~mav::kIncompatSupported) == 0);
  const std::size_t len = f.header.payload_len;
  const std::size_t total = mav::kHeaderLen + len + mav::kChecksumLen + (f.is_signed ? mav::kSignatureLen : 0);
  check(f.raw.size() == total);
  check(f.raw[0] == mav::kStx);
  // the CRC really is right
  uint16_t crc = mav::crc_x25(f.raw.subspan(1, mav::kHeaderLen - 1 + len));
  crc = mav::crc_accumulate(f.info->crc_extra, crc);
  check(f.raw[mav::kHeaderLen + len] == static_cast<uint8_t>(crc));
  check(f.raw[mav::kHeaderLen + len + 1] == static_cast<uint8_t>(crc >> 8));
  // the payload is what was received, zero-filled after it
  for (std::size_t i = 0; i < f.payload.size(); ++i) check(f.payload[i] == (i < len ? f.raw[mav::kHeaderLen + i] : 0));
  // signature policy was applied
  if (f.is_signed) {
    check(cfg.key.has_value() ? f.signature_verified : cfg.accept_signed_without_key);
    if (cfg.key) check(mav::compute_signature(*cfg.key, f.raw) == f.signature.value);
  } else {
    check(!cfg.key || cfg.accept_unsigned);
  }
  check_typed_round_trip(f);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const uint8_t policy = data[0];
  const std::size_t chunk = 1 + data[1] % 64;
  const std::span<const uint8_t> stream(data + 2, size - 2);

  mav::ParserConfig cfg;
  if (policy & 1) {
    mav::SigningKey key;
    for (std::size_t i = 0; i < key.bytes.size(); ++i) key.bytes[i] = static_cast<uint8_t>(i * 13 + 1);
    cfg.key = key;
  }
  cfg.accept_unsigned = (policy & 2) == 0;
  cfg.accept_signed_without_key = (policy & 4) == 0;

  mav::Parser parser(cfg);
  uint64_t frames = 0;
  auto on_frame = [&](const mav::Frame& f) {
    check_frame(f, cfg);
    ++frames;
  };
  for (std::size_t i = 0; i < stream.size(); i += chunk) {
    parser.feed(stream.subspan(i, std::min(chunk, stream.size() - i)), on_frame);
    check(parser.buffered() <= mav::kMaxPacketLen + 3);
  }
  parser.finish(on_frame);

  const auto& s = parser.stats();
  check(s.frames_ok == frames);
  check(parser.buffered() == 0);
  check(s.frame_bytes + s.skipped_bytes + s.garbage_bytes == stream.size());
  return 0;
}
