#pragma once
// MavlinkBackend: the Backend (vehicles/backend.hpp) of a real vehicle behind a MAVLink
// flight controller (PX4 offboard, ArduPilot guided) or a custom firmware (direct mode).
// (link frames, mocap poses, t) => Measurement ;  (Command, t) => setpoint stream
//
// Toward the vehicle (this end plays the onboard/companion computer):
//   HEARTBEAT              1 Hz, MAV_TYPE_ONBOARD_CONTROLLER, MAV_AUTOPILOT_INVALID
//   SET_ATTITUDE_TARGET    Attitude mode, at setpoint_rate_Hz (>= 50): q = R_Bd^W of the
//                          tracker converted NWU/FLU → NED/FRD (ned_nwu), thrust =
//                          ThrustCurve::thrust_norm_from_rho(ρ), type_mask = ignore the
//                          three body rates (PX4 then runs its attitude and rate loops)
//   ACTUATOR_OUTPUT_STATUS Direct mode (docs/hardware.md: a custom use): actuator[0..3]
//                          = normalised rotor outputs of the mixer's ω (ThrustCurve,
//                          autopilot output order), actuator[4] = ρ (N), [5..7] = τ in
//                          FRD (N·m), active = 8; for a firmware that runs no attitude loop
//   ODOMETRY               every motion-capture pose, rate-limited to odometry_rate_Hz
//                          (>= 30): frame_id MAV_FRAME_LOCAL_FRD, child MAV_FRAME_BODY_FRD,
//                          position NED, q of FRD in NED, velocity NaN (mocap measures pose)
//   COMMAND_LONG           ONLY from arm(), disarm(), set_offboard(), land(), kill():
//                          resent every command_timeout_s until a final COMMAND_ACK, at
//                          most command_retries times (confirmation counts up)
// From the vehicle (frames of target_sysid, any component):
//   HEARTBEAT (link health, armed = base_mode & SAFETY_ARMED, custom_mode → offboard),
//   ATTITUDE_QUATERNION, LOCAL_POSITION_NED, HIGHRES_IMU (→ StateEstimator::on_imu),
//   SERVO_OUTPUT_RAW / ACTUATOR_OUTPUT_STATUS (→ rotor speeds → Measurement::applied via
//   the mixer's allocation, wrench_from_rotor_speeds), BUTTON_CHANGE (bit i → sensor i+1),
//   COMMAND_ACK.
// Pose: PoseSource::Mocap fuses the mocap stream (MocapUdpReceiver, or on_pose()) with
// HIGHRES_IMU in a StateEstimator; PoseSource::Autopilot uses LOCAL_POSITION_NED +
// ATTITUDE_QUATERNION as they come (the autopilot's EKF, already fused).
// Time: every method takes the caller's t (backend.hpp); the vehicle's time_boot_ms /
// time_usec are mapped to it by a one-way offset estimate (smallest arrival − send).
// Not thread-safe; allocation-free per tick except for events.
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/mavlink/link_event.hpp"
#include "server/mavlink/mavlink_codec.hpp"
#include "server/mavlink/mocap_udp.hpp"
#include "server/mavlink/transport.hpp"
#include "vehicles/backend.hpp"
#include "vehicles/mixer.hpp"
#include "vehicles/state_estimator.hpp"
#include "vehicles/thrust_curve.hpp"
#include "vehicles/vehicle_params.hpp"

namespace phui::mavlink {

enum class SetpointMode : uint8_t {
  Attitude,  // SET_ATTITUDE_TARGET (PX4 offboard / ArduPilot guided_nogps)
  Direct     // rotor setpoints + thrust/torques (custom firmware, the paper's own)
};
enum class PoseSource : uint8_t {
  Mocap,     // motion-capture stream + HIGHRES_IMU, fused here
  Autopilot  // LOCAL_POSITION_NED + ATTITUDE_QUATERNION from the autopilot's estimator
};
enum class AutopilotFlavor : uint8_t { Px4, ArduPilot };

const char* to_string(SetpointMode m);
const char* to_string(PoseSource s);

struct MavlinkBackendConfig {
  std::string name = "hardware";
  uint8_t sysid = 1;                       // ours: the vehicle's system id,
  uint8_t compid = mav::kCompOnboardComputer;  // the onboard-computer component
  uint8_t target_sysid = 1;                // the flight controller
  uint8_t target_compid = mav::kCompAutopilot;
  AutopilotFlavor autopilot = AutopilotFlavor::Px4;
  SetpointMode setpoint_mode = SetpointMode::Attitude;
  PoseSource pose_source = PoseSource::Mocap;
  double setpoint_rate_Hz = 100.0;         // >= 50 (PX4 needs > 2; the loop wants more)
  double odometry_rate_Hz = 50.0;          // >= 30 (EKF2: 30-50 Hz)
  double heartbeat_rate_Hz = 1.0;
  bool forward_odometry = true;            // mocap → ODOMETRY for the autopilot's EKF
  ThrustCurveParams thrust_curve;
  double link_timeout_s = 0.5;             // no frame for this long → not connected
  double heartbeat_timeout_s = 3.0;        // no HEARTBEAT for this long → HeartbeatLost
  double pose_timeout_s = 0.2;             // no pose sample → pose not valid (Autopilot)
  double actuator_timeout_s = 0.2;         // outputs older than this → applied not valid
  double button_timeout_s = 1.0;           // BUTTON_CHANGE older → ring reads inactive
  double command_timeout_s = 0.3;          // wait for COMMAND_ACK before a retry
  int command_retries = 3;                 // resends after the first attempt
  double command_in_progress_timeout_s = 5.0;  // after MAV_RESULT_IN_PROGRESS: wait this long
  StateEstimatorParams estimator;          // PoseSource::Mocap fusion
  double odometry_position_sigma_m = 0.001;  // ODOMETRY pose covariance (diagonal)
  double odometry_attitude_sigma_rad = 0.005;
};

// "" or what is wrong ("mavlink.setpoint_rate_Hz: must be >= 50 (got 20)").
std::string validate_mavlink_backend_config(const MavlinkBackendConfig& c);

// A COMMAND_LONG in flight.
struct PendingCommand {
  uint16_t command = 0;
  std::array<float, 7> params{};
  int attempts = 0;           // sends so far
  double last_send_s = 0.0;
  bool in_progress = false;   // MAV_RESULT_IN_PROGRESS seen: keep waiting
};

class MavlinkBackend final : public Backend {
 public:
  // `link` is the transport to the flight controller; `mocap` (optional) the pose stream.
  // Throws std::invalid_argument when the config or the thrust curve is invalid.
  MavlinkBackend(const MavlinkBackendConfig& config, const VehicleParams& vehicle, std::unique_ptr<Transport> link,
                 std::unique_ptr<MocapUdpReceiver> mocap = nullptr);
  ~MavlinkBackend() override;

  BackendKind kind() const override { return BackendKind::Mavlink; }
  std::string name() const override { return config_.name; }
  void poll(double t_s) override;
  const Measurement& measurement(double t_s) override;
  void apply(const Command& cmd, double t_s) override;
  LinkStatus status(double t_s) const override;

  // A pose sample from another source than the owned receiver (on the caller's clock).
  void on_pose(const PoseSample& s, double t_arrival_s);

  // ---- operator calls: the only way this backend sends mode/arming commands ----
  void arm(double t_s);           // MAV_CMD_COMPONENT_ARM_DISARM param1 = 1
  void disarm(double t_s);        //   param1 = 0
  void kill(double t_s);          //   param1 = 0, param2 = 21196 (force, even in flight)
  void set_offboard(double t_s);  // MAV_CMD_DO_SET_MODE param1 = 1 (custom), param2 = 6
                                  // (PX4 offboard) / ArduCopter GUIDED_NOGPS (20)
  void land(double t_s);          // MAV_CMD_NAV_LAND (the autopilot lands by itself)
  bool command_pending(uint16_t command) const;

  // Events since the last drain (appended), in time order.
  void drain_events(std::vector<LinkEvent>& out);

  const MavlinkBackendConfig& config() const { return config_; }
  const ThrustCurve& thrust_curve() const { return curve_; }
  const ParserStats& parser_stats() const { return parser_.stats(); }
  const Transport& transport() const { return *link_; }
  const MocapUdpReceiver* mocap() const { return mocap_.get(); }
  const StateEstimator& estimator() const { return estimator_; }
  // last values as received (NWU/FLU), for tests and telemetry
  uint8_t button_state() const { return buttons_; }
  const std::array<double, kNumRotors>& rotor_speeds_radps() const { return rotor_speed_; }
  uint64_t commands_sent() const { return commands_sent_; }

 private:
  void handle(const Frame& f, double t_s);
  void send_heartbeat(double t_s);
  void send_setpoint(const Command& cmd, double t_s);
  void send_odometry(const PoseSample& s, double t_s);
  void send_command(PendingCommand& pc, double t_s);
  void request_command(uint16_t command, const std::array<float, 7>& params, double t_s);
  void service_commands(double t_s);
  void update_link_events(double t_s);
  void emit(double t_s, LinkEventKind kind, std::string detail = {}, uint16_t command = 0, uint8_t result = 0);
  template <class M>
  bool send(const M& msg);
  uint32_t time_boot_ms(double t_s) const;
  double local_from_vehicle(double t_vehicle_s, double t_arrival_s);
  bool is_offboard_mode(uint32_t custom_mode) const;

  MavlinkBackendConfig config_;
  VehicleParams vehicle_;
  ThrustCurve curve_;
  MixerModel mixer_;
  std::unique_ptr<Transport> link_;
  std::unique_ptr<MocapUdpReceiver> mocap_;
  Parser parser_;
  StateEstimator estimator_;
  uint8_t seq_ = 0;
  double t_start_s_ = -1.0;

  // schedule
  double next_heartbeat_s_ = -1e300;
  double next_setpoint_s_ = -1e300;
  double next_odometry_s_ = -1e300;

  // what we heard (times on the caller's clock; -1e300 = never)
  double last_rx_s_ = -1e300, last_heartbeat_s_ = -1e300;
  double last_att_s_ = -1e300, last_lpos_s_ = -1e300, last_imu_s_ = -1e300;
  double last_outputs_s_ = -1e300, last_buttons_s_ = -1e300, last_pose_s_ = -1e300;
  bool armed_ = false, offboard_ = false, have_heartbeat_ = false;
  uint32_t custom_mode_ = 0;
  uint8_t system_status_ = 0;
  Mat3 att_R_WB_ = Mat3::Identity();
  Vec3 att_omega_B_ = Vec3::Zero();
  Vec3 lpos_p_W_ = Vec3::Zero(), lpos_v_W_ = Vec3::Zero();
  std::array<double, kNumRotors> rotor_speed_{};
  uint8_t buttons_ = 0;
  bool have_offset_ = false;
  double offset_s_ = 0.0;   // local − vehicle clock
  double last_imu_t_ = -1e300;

  // link-state edges
  bool connected_ = false, heartbeat_ok_ = false, pose_ok_ = false;
  double link_up_s_ = 0.0;  // time of the last LinkUp edge (valid while connected_)

  Measurement m_;
  Command last_cmd_;
  std::vector<PendingCommand> pending_;
  std::vector<LinkEvent> events_;
  uint64_t frames_rx_ = 0, frames_tx_ = 0, setpoints_tx_ = 0, odometry_tx_ = 0, commands_sent_ = 0;
  uint64_t rx_transport_errors_ = 0;
};

}  // namespace phui::mavlink
