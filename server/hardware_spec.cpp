// HardwareSpec (see hardware_spec.hpp).
#include "server/hardware_spec.hpp"

#include <sstream>
#include <stdexcept>
#include <vector>

#include "server/json_fields.hpp"

namespace phui::server {

namespace {

bool all_digits(const std::string& s) {
  return !s.empty() && s.size() <= 9 && s.find_first_not_of("0123456789") == std::string::npos;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string item;
  std::stringstream ss(s);
  while (std::getline(ss, item, sep)) out.push_back(item);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

}  // namespace

Result<HardwareSpec> parse_hardware_spec(const std::string& text) {
  using R = Result<HardwareSpec>;
  const std::string where = "--hardware " + text;
  const auto fail = [&](const std::string& why) { return R::failure(where + ": " + why); };
  const auto eq = text.find('=');
  if (eq == std::string::npos)
    return fail("expected NAME=udp:PORT[:HOST:PORT][,mocap=PORT,...] or NAME=serial:DEVICE[:BAUD][,...]");
  HardwareSpec s;
  s.vehicle = text.substr(0, eq);
  if (std::string e = check_name(s.vehicle); !e.empty()) return fail("vehicle name: " + e);
  const std::vector<std::string> parts = split(text.substr(eq + 1), ',');
  if (parts.empty() || parts[0].empty()) return fail("missing the transport (udp:PORT or serial:DEVICE)");

  // the transport
  const std::string& t = parts[0];
  std::string bind_host = "127.0.0.1";
  if (t.rfind("udp:", 0) == 0) {
    s.transport = HardwareTransport::Udp;
    const std::vector<std::string> f = split(t.substr(4), ':');
    if (f.size() != 1 && f.size() != 3) return fail("udp: expected udp:LISTEN_PORT or udp:LISTEN_PORT:HOST:PORT");
    if (!all_digits(f[0]) || std::stol(f[0]) > 65535) return fail("udp: LISTEN_PORT must be 0..65535, got '" + f[0] + "'");
    s.udp.bind.port = static_cast<uint16_t>(std::stol(f[0]));
    if (f.size() == 3) {
      auto peer = mavlink::parse_udp_endpoint(f[1] + ":" + f[2], "udp peer");
      if (!peer) return fail(peer.error());
      s.udp.peer = peer.value();
    }
  } else if (t.rfind("serial:", 0) == 0) {
    s.transport = HardwareTransport::Serial;
    std::string dev = t.substr(7);
    if (const auto colon = dev.rfind(':'); colon != std::string::npos && all_digits(dev.substr(colon + 1))) {
      s.serial.baud = static_cast<int>(std::stol(dev.substr(colon + 1)));
      dev.resize(colon);
    }
    if (dev.empty()) return fail("serial: expected serial:DEVICE[:BAUD] (e.g. serial:/dev/ttyACM0:921600)");
    s.serial.device = dev;
  } else {
    return fail("unknown transport '" + t + "' (udp:PORT[:HOST:PORT] or serial:DEVICE[:BAUD])");
  }

  // the options
  std::optional<uint16_t> mocap_port;
  std::optional<uint32_t> body;
  for (std::size_t i = 1; i < parts.size(); ++i) {
    const std::string& o = parts[i];
    const auto oeq = o.find('=');
    if (oeq == std::string::npos || oeq == 0) return fail("option '" + o + "': expected key=value");
    const std::string key = o.substr(0, oeq), value = o.substr(oeq + 1);
    if (key == "mocap") {
      if (!all_digits(value) || std::stol(value) > 65535) return fail("mocap: expected a UDP port 0..65535, got '" + value + "'");
      mocap_port = static_cast<uint16_t>(std::stol(value));
    } else if (key == "bind") {
      if (!mavlink::parse_udp_endpoint(value + ":1", "bind")) return fail("bind: expected a dotted IPv4 address, got '" + value + "'");
      bind_host = value;
    } else if (key == "body") {
      if (!all_digits(value)) return fail("body: expected a rigid-body id (an integer), got '" + value + "'");
      body = static_cast<uint32_t>(std::stoul(value));
    } else if (key == "autopilot") {
      if (value == "px4") s.backend.autopilot = mavlink::AutopilotFlavor::Px4;
      else if (value == "ardupilot") s.backend.autopilot = mavlink::AutopilotFlavor::ArduPilot;
      else return fail("autopilot: expected px4 or ardupilot, got '" + value + "'");
    } else if (key == "setpoints") {
      if (value == "attitude") s.backend.setpoint_mode = mavlink::SetpointMode::Attitude;
      else if (value == "direct") s.backend.setpoint_mode = mavlink::SetpointMode::Direct;
      else return fail("setpoints: expected attitude or direct, got '" + value + "'");
    } else if (key == "flow") {
      if (value != "on" && value != "off") return fail("flow: expected on or off, got '" + value + "'");
      s.serial.hardware_flow_control = value == "on";
    } else {
      return fail("unknown option '" + key + "' (mocap, bind, body, autopilot, setpoints, flow)");
    }
  }
  if (body && !mocap_port) return fail("body: only with mocap=PORT");
  if (s.transport == HardwareTransport::Serial && s.udp.peer) return fail("a serial link has no UDP peer");
  s.udp.bind.host = bind_host;
  if (mocap_port) {
    mavlink::MocapReceiverConfig mc;
    mc.bind = {bind_host, *mocap_port};
    mc.body_id = body;
    s.mocap = mc;
  }
  s.backend.name = s.vehicle;
  s.backend.pose_source = s.mocap ? mavlink::PoseSource::Mocap : mavlink::PoseSource::Autopilot;
  if (std::string e = mavlink::validate_mavlink_backend_config(s.backend); !e.empty()) return fail(e);
  return s;
}

Result<OpenedHardware> open_hardware(const HardwareSpec& spec, const VehicleParams& nominal) {
  using R = Result<OpenedHardware>;
  const std::string where = "hardware link of \"" + spec.vehicle + "\"";
  std::unique_ptr<mavlink::Transport> transport;
  if (spec.transport == HardwareTransport::Udp) {
    auto u = mavlink::UdpTransport::open(spec.udp);
    if (!u) return R::failure(where + ": " + u.error());
    transport = std::move(u).value();
  } else {
    auto sl = mavlink::SerialTransport::open(spec.serial);
    if (!sl) return R::failure(where + ": " + sl.error());
    transport = std::move(sl).value();
  }
  std::unique_ptr<mavlink::MocapUdpReceiver> mocap;
  if (spec.mocap) {
    auto m = mavlink::MocapUdpReceiver::open(*spec.mocap);
    if (!m) return R::failure(where + ": mocap: " + m.error());
    mocap = std::move(m).value();
  }
  OpenedHardware out;
  out.description.link = transport->describe();
  out.description.pose_source =
      mocap ? "mocap udp " + spec.mocap->bind.host + ":" + std::to_string(mocap->local_port()) : "autopilot";
  out.description.setpoints = mavlink::to_string(spec.backend.setpoint_mode);
  out.description.autopilot = spec.backend.autopilot == mavlink::AutopilotFlavor::Px4 ? "px4" : "ardupilot";
  try {
    auto backend = std::make_unique<mavlink::MavlinkBackend>(spec.backend, nominal, std::move(transport), std::move(mocap));
    out.link = std::make_unique<mavlink::HardwareLink>(spec.link, nominal, std::move(backend));
  } catch (const std::exception& e) {
    return R::failure(where + ": " + e.what());
  }
  return R(std::move(out));
}

}  // namespace phui::server
