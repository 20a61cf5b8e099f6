#pragma once
// Sha256: the SHA-256 hash (FIPS 180-4), for MAVLink v2 packet signing (the signature is
// the first 6 bytes of SHA-256(secret_key + header + payload + CRC + link_id + timestamp)).
// (bytes, in any number of update() calls) => (32-byte digest)
//
// Written out here because the platform ships no MAVLink library and the link must not
// pull in a crypto library for one hash. Allocation-free, no global state; one object per
// hash, not thread-safe. Checked against the FIPS 180-2 example vectors in the tests.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace phui::mavlink {

using Sha256Digest = std::array<uint8_t, 32>;

class Sha256 {
 public:
  Sha256() { reset(); }

  // Starts a new hash.
  void reset();
  // Appends bytes to the message being hashed.
  void update(std::span<const uint8_t> bytes);
  void update(std::string_view text);
  // Pads, finishes and returns the digest; the object must be reset() before reuse.
  Sha256Digest finish();

 private:
  void compress(const uint8_t* block);

  std::array<uint32_t, 8> h_{};
  std::array<uint8_t, 64> block_{};
  std::size_t block_len_ = 0;
  uint64_t total_len_ = 0;  // bytes hashed so far
};

// One-shot helpers.
Sha256Digest sha256(std::span<const uint8_t> bytes);
Sha256Digest sha256(std::string_view text);

}  // namespace phui::mavlink
