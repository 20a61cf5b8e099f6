#pragma once
// TextFrame: one server-to-client websocket text message framed once (RFC 6455 §5.2: FIN,
// opcode 1, unmasked, shortest length encoding), so that telemetry sent to many clients in
// one pump is UTF-8-checked and framed once instead of once per client.
#include <string>
#include <string_view>

namespace phui::server {

// The frame header for a final, unmasked text frame carrying `payload_bytes` bytes
// (2, 4 or 10 bytes long).
std::string text_frame_header(std::size_t payload_bytes);

// Whether `text` may be sent as a text frame (valid UTF-8; RFC 6455 §8.1). All-ASCII text,
// the usual case, is checked eight bytes at a time.
bool is_valid_utf8(std::string_view text);

}  // namespace phui::server
