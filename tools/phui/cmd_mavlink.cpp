// phui mavlink: the MAVLink v2 codec on the command line, so that independent
// implementations (node-mavlink in tests/node) can check it frame by frame.
//   phui mavlink encode  < JSON lines  > hex frames, one per line
//   phui mavlink decode  < hex frames  > JSON lines (one per frame, or one error line)
//   phui mavlink table   > JSON: the message table with every field's type and offset
//
// JSON values: integers as numbers, except 64-bit integers as decimal strings (JavaScript
// numbers hold only 53 bits; numbers are accepted on input too); floats as numbers, with
// non-finite values as the strings "NaN", "Infinity", "-Infinity"; arrays as arrays
// (shorter arrays are zero-filled on input).
#include <CLI/CLI.hpp>
#include <charconv>
#include <cmath>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>

#include "server/mavlink/mavlink_codec.hpp"
#include "server/mavlink/mavlink_messages.hpp"
#include "tools/phui/cli_command.hpp"
#include "tools/phui/option_values.hpp"

namespace {

using nlohmann::json;
namespace mav = phui::mavlink;

// ---- hex

std::optional<std::string> hex_to_bytes(const std::string& text, std::vector<uint8_t>& out) {
  out.clear();
  int nibble_count = 0;
  uint8_t byte = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (c == ' ' || c == '\t' || c == '\r' || c == ':') continue;
    int v = -1;
    if (c >= '0' && c <= '9') v = c - '0';
    else if (c >= 'a' && c <= 'f') v = c - 'a' + 10;
    else if (c >= 'A' && c <= 'F') v = c - 'A' + 10;
    if (v < 0) return "not a hex digit at column " + std::to_string(i + 1) + ": '" + std::string(1, c) + "'";
    byte = static_cast<uint8_t>((byte << 4) | v);
    if (++nibble_count % 2 == 0) out.push_back(byte);
  }
  if (nibble_count % 2) return std::string("odd number of hex digits");
  return std::nullopt;
}

std::string bytes_to_hex(std::span<const uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(bytes.size() * 2);
  for (const uint8_t b : bytes) {
    s.push_back(kDigits[b >> 4]);
    s.push_back(kDigits[b & 0xF]);
  }
  return s;
}

std::optional<std::string> parse_key(const std::string& hex, mav::SigningKey& key) {
  std::vector<uint8_t> bytes;
  if (auto err = hex_to_bytes(hex, bytes)) return "signing key: " + *err;
  if (bytes.size() != key.bytes.size()) {
    return "signing key: expected 32 bytes (64 hex digits), got " + std::to_string(bytes.size());
  }
  std::copy(bytes.begin(), bytes.end(), key.bytes.begin());
  return std::nullopt;
}

// ---- message-type dispatch by id

template <class F>
bool with_message_type(uint32_t id, F&& f) {
  bool found = false;
  mav::for_each_message_type([&]<class M>(std::type_identity<M> t) {
    if (M::kId == id) {
      found = true;
      f(t);
    }
  });
  return found;
}

// ---- struct -> JSON

template <class E>
json element_to_json(E e) {
  if constexpr (std::is_floating_point_v<E>) {
    if (std::isnan(e)) return "NaN";
    if (std::isinf(e)) return e > 0 ? "Infinity" : "-Infinity";
    return static_cast<double>(e);
  } else if constexpr (sizeof(E) == 8) {
    return std::to_string(e);
  } else if constexpr (std::is_signed_v<E>) {
    return static_cast<int64_t>(e);
  } else {
    return static_cast<uint64_t>(e);
  }
}

struct ToJson {
  json& out;
  template <class T>
  void operator()(std::string_view name, const T& field) {
    if constexpr (mav::FieldShape<T>::kArray) {
      json a = json::array();
      for (const auto& e : field) a.push_back(element_to_json(e));
      out[std::string(name)] = std::move(a);
    } else {
      out[std::string(name)] = element_to_json(field);
    }
  }
  void operator()(mav::ExtensionsBegin) {}
};

// ---- JSON -> struct (errors name the field)

template <class E>
std::optional<std::string> element_from_json(const json& j, E& out) {
  const std::string type(mav::type_name<E>());
  if constexpr (std::is_floating_point_v<E>) {
    if (j.is_string()) {
      const auto& s = j.get_ref<const std::string&>();
      if (s == "NaN") out = std::numeric_limits<E>::quiet_NaN();
      else if (s == "Infinity") out = std::numeric_limits<E>::infinity();
      else if (s == "-Infinity") out = -std::numeric_limits<E>::infinity();
      else return "expected a number or \"NaN\"/\"Infinity\"/\"-Infinity\" for " + type + ", got \"" + s + "\"";
      return std::nullopt;
    }
    if (!j.is_number()) return "expected a number for " + type + ", got " + j.dump();
    const double d = j.get<double>();
    if (std::abs(d) > static_cast<double>(std::numeric_limits<E>::max())) {
      return j.dump() + " is out of range for " + type;
    }
    out = static_cast<E>(d);
    return std::nullopt;
  } else {
    // integers: JSON integer numbers, or decimal strings (needed beyond 2^53)
    if (j.is_string()) {
      const auto& s = j.get_ref<const std::string&>();
      E v{};
      const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) {
        return "\"" + s + "\" is not a " + type + " (decimal integer in range)";
      }
      out = v;
      return std::nullopt;
    }
    if (j.is_number_unsigned()) {
      const uint64_t u = j.get<uint64_t>();
      if (u > static_cast<uint64_t>(std::numeric_limits<E>::max())) return j.dump() + " is out of range for " + type;
      out = static_cast<E>(u);
      return std::nullopt;
    }
    if (j.is_number_integer()) {
      const int64_t i = j.get<int64_t>();
      if constexpr (std::is_unsigned_v<E>) {
        if (i < 0) return j.dump() + " is out of range for " + type;
      } else {
        if (i < std::numeric_limits<E>::min() || i > std::numeric_limits<E>::max()) {
          return j.dump() + " is out of range for " + type;
        }
      }
      out = static_cast<E>(i);
      return std::nullopt;
    }
    return "expected an integer for " + type + ", got " + j.dump();
  }
}

struct FromJson {
  const json& in;
  std::string error;  // first error, "field: what"
  template <class T>
  void operator()(std::string_view name_sv, T& field) {
    const std::string name(name_sv);
    if (!error.empty() || !in.contains(name)) return;
    const json& j = in.at(name);
    using Shape = mav::FieldShape<T>;
    if constexpr (Shape::kArray) {
      if (!j.is_array()) {
        error = name + ": expected an array of at most " + std::to_string(Shape::kCount) + " values";
        return;
      }
      if (j.size() > Shape::kCount) {
        error = name + ": " + std::to_string(j.size()) + " values, at most " + std::to_string(Shape::kCount);
        return;
      }
      field = {};
      for (std::size_t i = 0; i < j.size(); ++i) {
        if (auto e = element_from_json(j[i], field[i])) {
          error = name + "[" + std::to_string(i) + "]: " + *e;
          return;
        }
      }
    } else {
      if (auto e = element_from_json(j, field)) error = name + ": " + *e;
    }
  }
  void operator()(mav::ExtensionsBegin) {}
};

template <class E>
std::optional<std::string> small_int(const json& obj, const char* key, E& out) {
  if (!obj.contains(key)) return std::nullopt;
  if (auto e = element_from_json(obj.at(key), out)) return std::string(key) + ": " + *e;
  return std::nullopt;
}

// ---- encode: one JSON object => one hex frame

std::optional<std::string> encode_line(const json& in, std::string& hex_out) {
  if (!in.is_object()) return "expected a JSON object";
  for (const auto& [key, value] : in.items()) {
    if (key != "msg" && key != "seq" && key != "sysid" && key != "compid" && key != "compat_flags" &&
        key != "fields" && key != "sign") {
      return "unknown key \"" + key + "\" (expected msg, seq, sysid, compid, compat_flags, fields, sign)";
    }
  }
  if (!in.contains("msg")) return "missing \"msg\" (a message name such as \"HEARTBEAT\", or an id)";
  const json& msg = in.at("msg");
  const mav::MessageInfo* info = nullptr;
  if (msg.is_string()) info = mav::find_message(msg.get_ref<const std::string&>());
  else if (msg.is_number_unsigned()) info = mav::find_message(msg.get<uint32_t>());
  if (!info) return "msg " + msg.dump() + " is not a message of this link (see `phui mavlink table`)";

  mav::FrameIds ids;
  for (auto err : {small_int(in, "seq", ids.seq), small_int(in, "sysid", ids.sysid),
                   small_int(in, "compid", ids.compid), small_int(in, "compat_flags", ids.compat_flags)}) {
    if (err) return err;
  }

  const json empty = json::object();
  const json& fields = in.contains("fields") ? in.at("fields") : empty;
  if (!fields.is_object()) return std::string("\"fields\" must be an object");
  const auto known = mav::field_infos(info->id);
  for (const auto& [key, value] : fields.items()) {
    const bool ok = std::any_of(known.begin(), known.end(), [&](const mav::FieldInfo& f) { return f.name == key; });
    if (!ok) return std::string(info->name) + " has no field \"" + key + "\"";
  }

  std::optional<mav::SignRequest> sign;
  if (in.contains("sign")) {
    const json& s = in.at("sign");
    if (!s.is_object() || !s.contains("key")) return std::string("\"sign\" must be {\"key\": hex, \"link_id\", \"timestamp\"}");
    sign.emplace();
    if (!s.at("key").is_string()) return std::string("sign.key must be a hex string");
    if (auto e = parse_key(s.at("key").get<std::string>(), sign->key)) return "sign." + *e;
    if (auto e = small_int(s, "link_id", sign->link_id)) return "sign." + *e;
    if (auto e = small_int(s, "timestamp", sign->timestamp)) return "sign." + *e;
  }

  std::optional<std::string> error;
  std::array<uint8_t, mav::kMaxPacketLen> frame{};
  with_message_type(info->id, [&]<class M>(std::type_identity<M>) {
    M m{};
    FromJson from{fields, {}};
    M::fields(m, from);
    if (!from.error.empty()) {
      error = std::string(info->name) + "." + from.error;
      return;
    }
    const auto r = mav::encode(m, ids, frame, sign ? &*sign : nullptr);
    if (!r.ok()) {
      error = std::string("encode: ") + mav::to_string(r.error);
      return;
    }
    hex_out = bytes_to_hex(std::span<const uint8_t>(frame.data(), r.size));
  });
  return error;
}

int run_encode() {
  std::string line;
  int line_no = 0;
  while (std::getline(std::cin, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    json in;
    try {
      in = json::parse(line);
    } catch (const json::parse_error& e) {
      std::cerr << "phui mavlink encode: line " << line_no << ": invalid JSON: " << e.what() << "\n";
      return 1;
    }
    std::string hex;
    if (auto err = encode_line(in, hex)) {
      std::cerr << "phui mavlink encode: line " << line_no << ": " << *err << "\n";
      return 1;
    }
    std::cout << hex << "\n";
  }
  return 0;
}

// ---- decode: one hex line => one JSON line per frame, or one error line

json frame_to_json(const mav::Frame& f, int line_no) {
  json out = {{"line", line_no},
              {"msg", std::string(f.info->name)},
              {"id", f.header.msgid},
              {"seq", f.header.seq},
              {"sysid", f.header.sysid},
              {"compid", f.header.compid},
              {"len", f.header.payload_len},
              {"incompat_flags", f.header.incompat_flags},
              {"compat_flags", f.header.compat_flags},
              {"signed", f.is_signed},
              {"signature_verified", f.signature_verified}};
  if (f.is_signed) {
    out["link_id"] = f.signature.link_id;
    out["timestamp"] = std::to_string(f.signature.timestamp);
  }
  json fields = json::object();
  with_message_type(f.header.msgid, [&]<class M>(std::type_identity<M>) {
    const auto m = mav::decode<M>(f);
    M::fields(*m, ToJson{fields});
  });
  out["fields"] = std::move(fields);
  return out;
}

// The reason a line gave no frame, from what the parser counted.
std::string rejection_reason(const mav::ParserStats& s) {
  if (s.bad_signature) return "bad_signature";
  if (s.signed_rejected) return "signed_rejected";
  if (s.unsigned_rejected) return "unsigned_rejected";
  if (s.unknown_ids) return "unknown_id";
  if (s.crc_errors) return "crc_error";
  if (s.bad_length) return "bad_length";
  if (s.unsupported_incompat_flags) return "unsupported_incompat_flags";
  if (s.truncated) return "truncated";
  return "no_frame";
}

json stats_to_json(const mav::ParserStats& s) {
  return {{"frames_ok", s.frames_ok},
          {"crc_errors", s.crc_errors},
          {"unknown_ids", s.unknown_ids},
          {"bad_length", s.bad_length},
          {"unsupported_incompat_flags", s.unsupported_incompat_flags},
          {"bad_signature", s.bad_signature},
          {"signed_rejected", s.signed_rejected},
          {"unsigned_rejected", s.unsigned_rejected},
          {"truncated", s.truncated},
          {"garbage_bytes", s.garbage_bytes},
          {"skipped_bytes", s.skipped_bytes}};
}

int run_decode(const mav::ParserConfig& config) {
  std::string line;
  int line_no = 0;
  std::vector<uint8_t> bytes;
  while (std::getline(std::cin, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (auto err = hex_to_bytes(line, bytes)) {
      std::cout << json{{"line", line_no}, {"error", "bad_hex"}, {"detail", *err}}.dump() << "\n";
      continue;
    }
    // each line is a datagram of its own: a fresh parser, finished at the end of the line
    mav::Parser parser(config);
    int frames = 0;
    auto emit = [&](const mav::Frame& f) {
      ++frames;
      std::cout << frame_to_json(f, line_no).dump() << "\n";
    };
    parser.feed(bytes, emit);
    parser.finish(emit);
    if (frames == 0) {
      std::cout << json{{"line", line_no}, {"error", rejection_reason(parser.stats())}, {"counts", stats_to_json(parser.stats())}}
                       .dump()
                << "\n";
    }
  }
  return 0;
}

// ---- table

int run_table() {
  json table = json::array();
  for (const auto& info : mav::kKnownMessages) {
    json fields = json::array();
    for (const auto& f : mav::field_infos(info.id)) {
      fields.push_back({{"name", std::string(f.name)},
                        {"type", std::string(f.type)},
                        {"element_size", f.element_size},
                        {"array_length", f.array_length},
                        {"offset", f.offset},
                        {"extension", f.extension}});
    }
    table.push_back({{"name", std::string(info.name)},
                     {"id", info.id},
                     {"crc_extra", info.crc_extra},
                     {"payload_len", info.payload_len},
                     {"fields", std::move(fields)}});
  }
  std::cout << table.dump(2) << "\n";
  return 0;
}

int run_mavlink(int argc, char** argv) {
  CLI::App app{"MAVLink v2 codec on the command line (used by the node-mavlink interop tests).", "phui mavlink"};
  app.require_subcommand(1);

  auto* encode = app.add_subcommand("encode", "JSON lines on stdin -> hex frames on stdout");
  encode->footer(
      "Input, one object per line:\n"
      "  {\"msg\": \"HEARTBEAT\" | id, \"seq\": 0, \"sysid\": 0, \"compid\": 0, \"compat_flags\": 0,\n"
      "   \"fields\": {\"type\": 6, ...},           missing fields are 0\n"
      "   \"sign\": {\"key\": \"<64 hex>\", \"link_id\": 0, \"timestamp\": 0}}   optional\n"
      "64-bit integers may be decimal strings; floats may be \"NaN\", \"Infinity\", \"-Infinity\".\n"
      "Stops with exit status 1 at the first bad line, naming it.");

  auto* decode = app.add_subcommand("decode", "hex frames on stdin (one datagram per line) -> JSON lines");
  std::string key_hex;
  bool reject_unsigned = false;
  bool reject_unverified = false;
  decode->add_option("--key", key_hex, "signing key (64 hex digits): verify signed frames");
  decode->add_flag("--reject-unsigned", reject_unsigned, "with --key: drop frames without signature");
  decode->add_flag("--reject-unverified", reject_unverified, "without --key: drop signed frames");
  decode->footer(
      "Output: one JSON object per decoded frame {line, msg, id, seq, sysid, compid, len,\n"
      "incompat_flags, compat_flags, signed, signature_verified, [link_id, timestamp], fields},\n"
      "or one {line, error, counts} when a line held no valid frame (error: crc_error,\n"
      "unknown_id, bad_length, unsupported_incompat_flags, bad_signature, truncated, ...).");

  auto* table = app.add_subcommand("table", "print the message table (ids, CRC_EXTRA, fields, offsets) as JSON");

  phui::cli::reject_option_values(app);

  CLI11_PARSE(app, argc, argv);

  if (encode->parsed()) return run_encode();
  if (table->parsed()) return run_table();
  if (decode->parsed()) {
    mav::ParserConfig config;
    if (!key_hex.empty()) {
      mav::SigningKey key;
      if (auto err = parse_key(key_hex, key)) {
        std::cerr << "phui mavlink decode: --key: " << *err << "\n";
        return 2;
      }
      config.key = key;
    }
    config.accept_unsigned = !reject_unsigned;
    config.accept_signed_without_key = !reject_unverified;
    return run_decode(config);
  }
  return 2;
}

const phui::cli::CliRegistration kRegistration{"mavlink", "MAVLink v2 codec: encode / decode / table (JSON <-> hex)",
                                               run_mavlink};

}  // namespace
