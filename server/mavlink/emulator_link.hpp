#pragma once
// EmulatorLink: the MAVLink face of a VehicleEmulator (engine/vehicle_emulator.hpp) — it
// answers exactly as a PX4 flight controller plus the ring's companion computer would.
// (UDP datagrams, t) => emulator inputs ;  emulator state => telemetry datagrams
//
// Sends to `send_to` (the ground side's MAVLink port), from sysid 1:
//   compid 1 (autopilot): HEARTBEAT 1 Hz (MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4, base_mode
//     CUSTOM_MODE_ENABLED | SAFETY_ARMED when armed, custom_mode = PX4 main/sub mode),
//     ATTITUDE_QUATERNION, LOCAL_POSITION_NED, HIGHRES_IMU, ACTUATOR_OUTPUT_STATUS,
//     SERVO_OUTPUT_RAW (rates in EmulatorLinkConfig), COMMAND_ACK for every COMMAND_LONG
//   compid 192 (the ring's companion): BUTTON_CHANGE on every change and every
//     1/button_repeat_Hz (a lost datagram cannot leave a button stuck)
// and, playing the motion-capture system, the pose datagrams of mocap_udp.hpp to
// `mocap_to` at mocap_rate_Hz (capture time = sim time; optional latency).
// Receives on `listen`: SET_ATTITUDE_TARGET (→ on_attitude_setpoint), ACTUATOR_OUTPUT_STATUS
// from the companion (direct mode → on_rotor_setpoint), COMMAND_LONG: COMPONENT_ARM_DISARM
// (param2 21196 = force), DO_SET_MODE (param2 6 = offboard), NAV_LAND; anything else is
// answered UNSUPPORTED. ODOMETRY and HEARTBEATs are counted (stats).
// kill_mavlink() closes the MAVLink socket (a dead radio: the vehicle flies on, the mocap
// still streams); destroying the object stops everything.
// Not thread-safe.
#include <cstdint>
#include <memory>
#include <optional>

#include "engine/vehicle_emulator.hpp"
#include "server/mavlink/mavlink_codec.hpp"
#include "server/mavlink/mocap_udp.hpp"
#include "server/mavlink/udp_transport.hpp"
#include "vehicles/result.hpp"

namespace phui::mavlink {

struct EmulatorLinkConfig {
  UdpEndpoint send_to{"127.0.0.1", 14550};
  UdpEndpoint listen{"127.0.0.1", 0};      // port 0: ephemeral (see local_port())
  std::optional<UdpEndpoint> mocap_to;     // unset: no mocap stream
  uint32_t mocap_body_id = 1;
  double mocap_rate_Hz = 120.0;
  double heartbeat_rate_Hz = 1.0;
  double attitude_rate_Hz = 100.0;
  double local_position_rate_Hz = 50.0;
  double imu_rate_Hz = 200.0;
  double actuator_rate_Hz = 100.0;
  double servo_rate_Hz = 20.0;
  double button_repeat_Hz = 5.0;
  uint8_t sysid = 1;
  uint8_t compid = 1;
  uint8_t companion_compid = 192;
};

struct EmulatorLinkStats {
  uint64_t frames_rx = 0;
  uint64_t setpoints_rx = 0;
  uint64_t rotor_setpoints_rx = 0;
  uint64_t odometry_rx = 0;
  uint64_t heartbeats_rx = 0;
  uint64_t commands_rx = 0;
  uint64_t arm_commands_rx = 0;   // COMPONENT_ARM_DISARM with param1 = 1
  uint64_t mode_commands_rx = 0;  // DO_SET_MODE
  uint64_t frames_tx = 0;
  uint64_t heartbeats_tx = 0;
  uint64_t mocap_tx = 0;
  double first_heartbeat_rx_s = -1.0, last_heartbeat_rx_s = -1.0;
  double first_setpoint_rx_s = -1.0, last_setpoint_rx_s = -1.0;
  double first_odometry_rx_s = -1.0, last_odometry_rx_s = -1.0;
  Mat3 last_setpoint_R_WB = Mat3::Identity();  // as decoded (NWU/FLU)
  double last_setpoint_thrust = 0.0;
  Vec3 last_odometry_p_W_m = Vec3::Zero();
  Mat3 last_odometry_R_WB = Mat3::Identity();
};

class EmulatorLink {
 public:
  static Result<std::unique_ptr<EmulatorLink>> open(const EmulatorLinkConfig& config, VehicleEmulator& emulator);

  // Receives what is waiting, advances the emulator to t (its sim time), sends the
  // telemetry that fell due on the way (in onboard-loop steps).
  void step_to(double t_s);
  void kill_mavlink();

  uint16_t local_port() const { return udp_ ? udp_->local_port() : 0; }
  const EmulatorLinkStats& stats() const { return stats_; }
  const ParserStats& parser_stats() const { return parser_.stats(); }

 private:
  EmulatorLink(const EmulatorLinkConfig& c, VehicleEmulator& e) : config_(c), emu_(e) {}
  void receive();
  void handle(const Frame& f);
  void send_due(double t_s);
  template <class M>
  void send(const M& msg, uint8_t compid);

  EmulatorLinkConfig config_;
  VehicleEmulator& emu_;
  std::unique_ptr<UdpTransport> udp_;
  std::unique_ptr<MocapUdpSender> mocap_;
  Parser parser_;
  uint8_t seq_ = 0, companion_seq_ = 0;
  double next_hb_ = 0, next_att_ = 0, next_lpos_ = 0, next_imu_ = 0, next_act_ = 0, next_servo_ = 0,
         next_btn_ = 0, next_mocap_ = 0;
  uint8_t last_buttons_sent_ = 0;
  bool buttons_sent_ = false;
  EmulatorLinkStats stats_;
};

}  // namespace phui::mavlink
