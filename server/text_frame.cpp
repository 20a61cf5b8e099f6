#include "server/text_frame.hpp"

#include <cstdint>
#include <cstring>

#include <websocketpp/utf8_validator.hpp>

namespace phui::server {

std::string text_frame_header(std::size_t n) {
  std::string h;
  h.push_back(static_cast<char>(0x81));  // FIN | opcode 1 (text)
  if (n < 126) {
    h.push_back(static_cast<char>(n));
  } else if (n <= 0xFFFF) {
    h.push_back(static_cast<char>(126));
    h.push_back(static_cast<char>((n >> 8) & 0xFF));
    h.push_back(static_cast<char>(n & 0xFF));
  } else {
    h.push_back(static_cast<char>(127));
    for (int shift = 56; shift >= 0; shift -= 8)
      h.push_back(static_cast<char>((static_cast<uint64_t>(n) >> shift) & 0xFF));
  }
  return h;
}

bool is_valid_utf8(std::string_view text) {
  const char* p = text.data();
  std::size_t n = text.size();
  uint64_t high = 0;
  for (; n >= 8; p += 8, n -= 8) {
    uint64_t w;
    std::memcpy(&w, p, 8);
    high |= w;
  }
  for (; n > 0; ++p, --n) high |= static_cast<unsigned char>(*p);
  if ((high & 0x8080808080808080ull) == 0) return true;  // ASCII
  websocketpp::utf8_validator::validator v;
  return v.decode(text.begin(), text.end()) && v.complete();
}

}  // namespace phui::server
