#pragma once
// HardwareSpec: one `phui serve --hardware NAME=SPEC` — which vehicle gets a hardware link
// and how its flight controller (and motion capture) is reached.
//   (text) => HardwareSpec ;  (HardwareSpec, the vehicle's nominal params) => HardwareLink
//
//   SPEC = udp:LISTEN_PORT[:PEER_HOST:PEER_PORT] | serial:DEVICE[:BAUD]
//          then any of ",key=value":
//            mocap=PORT              motion-capture pose datagrams (docs/hardware.md) on this
//                                    UDP port: pose source Mocap; without it the autopilot's
//                                    own estimate (LOCAL_POSITION_NED + ATTITUDE_QUATERNION)
//            bind=HOST               local IPv4 address of the UDP sockets (default 127.0.0.1;
//                                    0.0.0.0 for a vehicle on the network)
//            body=N                  mocap rigid-body id (default: the first one heard)
//            autopilot=px4|ardupilot
//            setpoints=attitude|direct
//            flow=on|off             serial RTS/CTS
//   LISTEN_PORT 0 = an ephemeral port (the opened link's description names it). Without a
//   peer the UDP link answers whoever sends first (PX4, mavlink-router, the emulator).
//   e.g.  uav1=udp:14550,mocap=14560     uav1=serial:/dev/ttyACM0:921600,setpoints=direct
// Errors name the option and what was wrong ("--hardware uav1=udp:x: port ...").
#include <memory>
#include <optional>
#include <string>

#include "server/mavlink/hardware_link.hpp"
#include "server/mavlink/mavlink_backend.hpp"
#include "server/mavlink/mocap_udp.hpp"
#include "server/mavlink/serial_transport.hpp"
#include "server/mavlink/udp_transport.hpp"
#include "server/world_description.hpp"
#include "vehicles/result.hpp"

namespace phui::server {

enum class HardwareTransport { Udp, Serial };

struct HardwareSpec {
  std::string vehicle;
  HardwareTransport transport = HardwareTransport::Udp;
  mavlink::UdpConfig udp;        // Udp
  mavlink::SerialConfig serial;  // Serial
  std::optional<mavlink::MocapReceiverConfig> mocap;  // unset: pose from the autopilot
  mavlink::MavlinkBackendConfig backend;
  mavlink::HardwareLinkConfig link;
};

// "NAME=SPEC" => spec (nothing opened yet).
Result<HardwareSpec> parse_hardware_spec(const std::string& text);

struct OpenedHardware {
  std::unique_ptr<mavlink::HardwareLink> link;
  HardwareDescription description;  // with the ports actually bound
};

// Opens the transport (and the mocap receiver) and builds the vehicle's HardwareLink with
// its nominal parameters. Errors name the vehicle and the socket/device.
Result<OpenedHardware> open_hardware(const HardwareSpec& spec, const VehicleParams& nominal);

}  // namespace phui::server
