#pragma once
// Typed MAVLink v2 messages of this link (PROTOCOLS.md table), with pack/unpack.
// (struct) <=> (full-length little-endian payload)
//
// Each struct lists its fields once, in wire order, in `fields(self, visitor)`: base fields
// sorted by element size, largest first (arrays by their element size), then the
// extension fields in definition order (common.xml). Field names are the XML names.
// Everything else — packing, unpacking, the payload length, the CRC_EXTRA, the JSON of
// `phui mavlink` — is derived from that one list, and checked at compile time against
// the table in mavlink_codec.hpp: the computed CRC_EXTRA (which hashes the message name
// and every base field's type and name, as mavgen does) must equal the table's, the
// computed length must equal the full payload length, and base fields must be sorted.
//
// Values are in MAVLink's frames and units (NED / FRD, SI): convert with ned_nwu.hpp.
// Packing is endian-independent (std::bit_cast + shifts): no packed structs, no UB.
#include <array>
#include <bit>
#include <cstdint>
#include <optional>
#include <span>
#include <string_view>
#include <tuple>
#include <type_traits>

#include "server/mavlink/mavlink_codec.hpp"

namespace phui::mavlink {

// Marks the start of a message's extension fields in a field list.
struct ExtensionsBegin {};
inline constexpr ExtensionsBegin kExtensions{};

// ---- field types
template <class T>
struct FieldShape {
  using Element = T;
  static constexpr std::size_t kCount = 1;
  static constexpr bool kArray = false;
};
template <class T, std::size_t N>
struct FieldShape<std::array<T, N>> {
  using Element = T;
  static constexpr std::size_t kCount = N;
  static constexpr bool kArray = true;
};

// The C type name common.xml uses (part of the CRC_EXTRA).
template <class T>
constexpr std::string_view type_name() {
  if constexpr (std::is_same_v<T, uint8_t>) return "uint8_t";
  else if constexpr (std::is_same_v<T, int8_t>) return "int8_t";
  else if constexpr (std::is_same_v<T, uint16_t>) return "uint16_t";
  else if constexpr (std::is_same_v<T, int16_t>) return "int16_t";
  else if constexpr (std::is_same_v<T, uint32_t>) return "uint32_t";
  else if constexpr (std::is_same_v<T, int32_t>) return "int32_t";
  else if constexpr (std::is_same_v<T, uint64_t>) return "uint64_t";
  else if constexpr (std::is_same_v<T, int64_t>) return "int64_t";
  else if constexpr (std::is_same_v<T, float>) return "float";
  else if constexpr (std::is_same_v<T, double>) return "double";
  else static_assert(sizeof(T) == 0, "not a MAVLink field type");
}

// ---- messages (ids, CRC_EXTRA and lengths come from kKnownMessages)

struct Heartbeat {
  static constexpr uint32_t kId = 0;
  uint32_t custom_mode = 0;
  uint8_t type = 0;       // MAV_TYPE
  uint8_t autopilot = 0;  // MAV_AUTOPILOT
  uint8_t base_mode = 0;  // MAV_MODE_FLAG bits
  uint8_t system_status = 0;
  uint8_t mavlink_version = 3;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("custom_mode", s.custom_mode);
    v("type", s.type);
    v("autopilot", s.autopilot);
    v("base_mode", s.base_mode);
    v("system_status", s.system_status);
    v("mavlink_version", s.mavlink_version);
  }
};

struct SysStatus {
  static constexpr uint32_t kId = 1;
  uint32_t onboard_control_sensors_present = 0;
  uint32_t onboard_control_sensors_enabled = 0;
  uint32_t onboard_control_sensors_health = 0;
  uint16_t load = 0;             // d%
  uint16_t voltage_battery = 0;  // mV
  int16_t current_battery = 0;   // cA, -1: unknown
  uint16_t drop_rate_comm = 0;
  uint16_t errors_comm = 0;
  uint16_t errors_count1 = 0;
  uint16_t errors_count2 = 0;
  uint16_t errors_count3 = 0;
  uint16_t errors_count4 = 0;
  int8_t battery_remaining = 0;  // %, -1: unknown
  uint32_t onboard_control_sensors_present_extended = 0;
  uint32_t onboard_control_sensors_enabled_extended = 0;
  uint32_t onboard_control_sensors_health_extended = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("onboard_control_sensors_present", s.onboard_control_sensors_present);
    v("onboard_control_sensors_enabled", s.onboard_control_sensors_enabled);
    v("onboard_control_sensors_health", s.onboard_control_sensors_health);
    v("load", s.load);
    v("voltage_battery", s.voltage_battery);
    v("current_battery", s.current_battery);
    v("drop_rate_comm", s.drop_rate_comm);
    v("errors_comm", s.errors_comm);
    v("errors_count1", s.errors_count1);
    v("errors_count2", s.errors_count2);
    v("errors_count3", s.errors_count3);
    v("errors_count4", s.errors_count4);
    v("battery_remaining", s.battery_remaining);
    v(kExtensions);
    v("onboard_control_sensors_present_extended", s.onboard_control_sensors_present_extended);
    v("onboard_control_sensors_enabled_extended", s.onboard_control_sensors_enabled_extended);
    v("onboard_control_sensors_health_extended", s.onboard_control_sensors_health_extended);
  }
};

// Attitude of FRD in NED as quaternion (w, x, y, z) = (q1, q2, q3, q4); body rates in FRD.
struct AttitudeQuaternion {
  static constexpr uint32_t kId = 31;
  uint32_t time_boot_ms = 0;
  float q1 = 1.0f, q2 = 0.0f, q3 = 0.0f, q4 = 0.0f;
  float rollspeed = 0.0f, pitchspeed = 0.0f, yawspeed = 0.0f;  // rad/s
  std::array<float, 4> repr_offset_q{};

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("q1", s.q1);
    v("q2", s.q2);
    v("q3", s.q3);
    v("q4", s.q4);
    v("rollspeed", s.rollspeed);
    v("pitchspeed", s.pitchspeed);
    v("yawspeed", s.yawspeed);
    v(kExtensions);
    v("repr_offset_q", s.repr_offset_q);
  }
};

struct LocalPositionNed {
  static constexpr uint32_t kId = 32;
  uint32_t time_boot_ms = 0;
  float x = 0.0f, y = 0.0f, z = 0.0f;     // m, NED
  float vx = 0.0f, vy = 0.0f, vz = 0.0f;  // m/s, NED

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("x", s.x);
    v("y", s.y);
    v("z", s.z);
    v("vx", s.vx);
    v("vy", s.vy);
    v("vz", s.vz);
  }
};

// Rotor/servo outputs, µs (PWM). servo9..16 are extensions.
struct ServoOutputRaw {
  static constexpr uint32_t kId = 36;
  uint32_t time_usec = 0;
  std::array<uint16_t, 16> servo_raw{};  // servo1_raw .. servo16_raw
  uint8_t port = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_usec", s.time_usec);
    v("servo1_raw", s.servo_raw[0]);
    v("servo2_raw", s.servo_raw[1]);
    v("servo3_raw", s.servo_raw[2]);
    v("servo4_raw", s.servo_raw[3]);
    v("servo5_raw", s.servo_raw[4]);
    v("servo6_raw", s.servo_raw[5]);
    v("servo7_raw", s.servo_raw[6]);
    v("servo8_raw", s.servo_raw[7]);
    v("port", s.port);
    v(kExtensions);
    v("servo9_raw", s.servo_raw[8]);
    v("servo10_raw", s.servo_raw[9]);
    v("servo11_raw", s.servo_raw[10]);
    v("servo12_raw", s.servo_raw[11]);
    v("servo13_raw", s.servo_raw[12]);
    v("servo14_raw", s.servo_raw[13]);
    v("servo15_raw", s.servo_raw[14]);
    v("servo16_raw", s.servo_raw[15]);
  }
};

struct CommandLong {
  static constexpr uint32_t kId = 76;
  float param1 = 0.0f, param2 = 0.0f, param3 = 0.0f, param4 = 0.0f, param5 = 0.0f, param6 = 0.0f,
        param7 = 0.0f;
  uint16_t command = 0;  // MAV_CMD
  uint8_t target_system = 0;
  uint8_t target_component = 0;
  uint8_t confirmation = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("param1", s.param1);
    v("param2", s.param2);
    v("param3", s.param3);
    v("param4", s.param4);
    v("param5", s.param5);
    v("param6", s.param6);
    v("param7", s.param7);
    v("command", s.command);
    v("target_system", s.target_system);
    v("target_component", s.target_component);
    v("confirmation", s.confirmation);
  }
};

struct CommandAck {
  static constexpr uint32_t kId = 77;
  uint16_t command = 0;
  uint8_t result = 0;  // MAV_RESULT
  uint8_t progress = 0;
  int32_t result_param2 = 0;
  uint8_t target_system = 0;
  uint8_t target_component = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("command", s.command);
    v("result", s.result);
    v(kExtensions);
    v("progress", s.progress);
    v("result_param2", s.result_param2);
    v("target_system", s.target_system);
    v("target_component", s.target_component);
  }
};

// Attitude setpoint: q = FRD in NED (w, x, y, z), body rates FRD rad/s, thrust normalised.
struct SetAttitudeTarget {
  static constexpr uint32_t kId = 82;
  uint32_t time_boot_ms = 0;
  std::array<float, 4> q{1.0f, 0.0f, 0.0f, 0.0f};
  float body_roll_rate = 0.0f, body_pitch_rate = 0.0f, body_yaw_rate = 0.0f;
  float thrust = 0.0f;  // 0 .. 1 (PX4: negative for reverse where supported)
  uint8_t target_system = 0;
  uint8_t target_component = 0;
  uint8_t type_mask = 0;  // ATTITUDE_TARGET_TYPEMASK
  std::array<float, 3> thrust_body{};

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("q", s.q);
    v("body_roll_rate", s.body_roll_rate);
    v("body_pitch_rate", s.body_pitch_rate);
    v("body_yaw_rate", s.body_yaw_rate);
    v("thrust", s.thrust);
    v("target_system", s.target_system);
    v("target_component", s.target_component);
    v("type_mask", s.type_mask);
    v(kExtensions);
    v("thrust_body", s.thrust_body);
  }
};

struct AttitudeTarget {
  static constexpr uint32_t kId = 83;
  uint32_t time_boot_ms = 0;
  std::array<float, 4> q{1.0f, 0.0f, 0.0f, 0.0f};
  float body_roll_rate = 0.0f, body_pitch_rate = 0.0f, body_yaw_rate = 0.0f;
  float thrust = 0.0f;
  uint8_t type_mask = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("q", s.q);
    v("body_roll_rate", s.body_roll_rate);
    v("body_pitch_rate", s.body_pitch_rate);
    v("body_yaw_rate", s.body_yaw_rate);
    v("thrust", s.thrust);
    v("type_mask", s.type_mask);
  }
};

struct SetPositionTargetLocalNed {
  static constexpr uint32_t kId = 84;
  uint32_t time_boot_ms = 0;
  float x = 0.0f, y = 0.0f, z = 0.0f;
  float vx = 0.0f, vy = 0.0f, vz = 0.0f;
  float afx = 0.0f, afy = 0.0f, afz = 0.0f;
  float yaw = 0.0f, yaw_rate = 0.0f;
  uint16_t type_mask = 0;  // POSITION_TARGET_TYPEMASK
  uint8_t target_system = 0;
  uint8_t target_component = 0;
  uint8_t coordinate_frame = 1;  // MAV_FRAME_LOCAL_NED

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("x", s.x);
    v("y", s.y);
    v("z", s.z);
    v("vx", s.vx);
    v("vy", s.vy);
    v("vz", s.vz);
    v("afx", s.afx);
    v("afy", s.afy);
    v("afz", s.afz);
    v("yaw", s.yaw);
    v("yaw_rate", s.yaw_rate);
    v("type_mask", s.type_mask);
    v("target_system", s.target_system);
    v("target_component", s.target_component);
    v("coordinate_frame", s.coordinate_frame);
  }
};

// IMU in FRD: m/s², rad/s, gauss, hPa, m, °C.
struct HighresImu {
  static constexpr uint32_t kId = 105;
  uint64_t time_usec = 0;
  float xacc = 0.0f, yacc = 0.0f, zacc = 0.0f;
  float xgyro = 0.0f, ygyro = 0.0f, zgyro = 0.0f;
  float xmag = 0.0f, ymag = 0.0f, zmag = 0.0f;
  float abs_pressure = 0.0f, diff_pressure = 0.0f, pressure_alt = 0.0f, temperature = 0.0f;
  uint16_t fields_updated = 0;  // HIGHRES_IMU_UPDATED_FLAGS
  uint8_t id = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_usec", s.time_usec);
    v("xacc", s.xacc);
    v("yacc", s.yacc);
    v("zacc", s.zacc);
    v("xgyro", s.xgyro);
    v("ygyro", s.ygyro);
    v("zgyro", s.zgyro);
    v("xmag", s.xmag);
    v("ymag", s.ymag);
    v("zmag", s.zmag);
    v("abs_pressure", s.abs_pressure);
    v("diff_pressure", s.diff_pressure);
    v("pressure_alt", s.pressure_alt);
    v("temperature", s.temperature);
    v("fields_updated", s.fields_updated);
    v(kExtensions);
    v("id", s.id);
  }
};

struct AttPosMocap {
  static constexpr uint32_t kId = 138;
  uint64_t time_usec = 0;
  std::array<float, 4> q{1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z
  float x = 0.0f, y = 0.0f, z = 0.0f;              // m, NED
  std::array<float, 21> covariance{};               // upper triangle of 6x6; NaN first: unknown

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_usec", s.time_usec);
    v("q", s.q);
    v("x", s.x);
    v("y", s.y);
    v("z", s.z);
    v(kExtensions);
    v("covariance", s.covariance);
  }
};

// The ring's eight buttons, one bit each (bit i = sensor i+1), from the companion computer.
struct ButtonChange {
  static constexpr uint32_t kId = 257;
  uint32_t time_boot_ms = 0;
  uint32_t last_change_ms = 0;
  uint8_t state = 0;

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_boot_ms", s.time_boot_ms);
    v("last_change_ms", s.last_change_ms);
    v("state", s.state);
  }
};

// External pose/velocity for the autopilot's estimator (PX4: frame_id MAV_FRAME_LOCAL_FRD).
struct Odometry {
  static constexpr uint32_t kId = 331;
  uint64_t time_usec = 0;
  float x = 0.0f, y = 0.0f, z = 0.0f;
  std::array<float, 4> q{1.0f, 0.0f, 0.0f, 0.0f};  // w, x, y, z
  float vx = 0.0f, vy = 0.0f, vz = 0.0f;
  float rollspeed = 0.0f, pitchspeed = 0.0f, yawspeed = 0.0f;
  std::array<float, 21> pose_covariance{};
  std::array<float, 21> velocity_covariance{};
  uint8_t frame_id = 0;        // MAV_FRAME
  uint8_t child_frame_id = 0;  // MAV_FRAME
  uint8_t reset_counter = 0;
  uint8_t estimator_type = 0;  // MAV_ESTIMATOR_TYPE
  int8_t quality = 0;          // %, -1: failed, 0: unknown

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_usec", s.time_usec);
    v("x", s.x);
    v("y", s.y);
    v("z", s.z);
    v("q", s.q);
    v("vx", s.vx);
    v("vy", s.vy);
    v("vz", s.vz);
    v("rollspeed", s.rollspeed);
    v("pitchspeed", s.pitchspeed);
    v("yawspeed", s.yawspeed);
    v("pose_covariance", s.pose_covariance);
    v("velocity_covariance", s.velocity_covariance);
    v("frame_id", s.frame_id);
    v("child_frame_id", s.child_frame_id);
    v(kExtensions);
    v("reset_counter", s.reset_counter);
    v("estimator_type", s.estimator_type);
    v("quality", s.quality);
  }
};

// Normalised actuator outputs (PX4), `active` of them valid.
struct ActuatorOutputStatus {
  static constexpr uint32_t kId = 375;
  uint64_t time_usec = 0;
  uint32_t active = 0;
  std::array<float, 32> actuator{};

  template <class S, class V>
  static constexpr void fields(S& s, V&& v) {
    v("time_usec", s.time_usec);
    v("active", s.active);
    v("actuator", s.actuator);
  }
};

// Every message type of this link, in table order.
using AllMessages =
    std::tuple<Heartbeat, SysStatus, AttitudeQuaternion, LocalPositionNed, ServoOutputRaw, CommandLong,
               CommandAck, SetAttitudeTarget, AttitudeTarget, SetPositionTargetLocalNed, HighresImu,
               AttPosMocap, ButtonChange, Odometry, ActuatorOutputStatus>;

// Calls f(std::type_identity<M>{}) for every message type M.
template <class F>
constexpr void for_each_message_type(F&& f) {
  [&]<std::size_t... I>(std::index_sequence<I...>) {
    (f(std::type_identity<std::tuple_element_t<I, AllMessages>>{}), ...);
  }(std::make_index_sequence<std::tuple_size_v<AllMessages>>{});
}

template <class M>
concept Message = requires(M m) {
  { M::kId } -> std::convertible_to<uint32_t>;
  M::fields(m, [](auto&&...) {});
};

// The table entry of message M (a compile error if M's id is not in kKnownMessages).
template <class M>
constexpr const MessageInfo& info_of() {
  return *find_message(M::kId);
}

// ---- compile-time layout checks

namespace detail {

struct SizeVisitor {
  std::size_t size = 0;
  template <class T>
  constexpr void operator()(std::string_view, const T&) {
    size += sizeof(typename FieldShape<T>::Element) * FieldShape<T>::kCount;
  }
  constexpr void operator()(ExtensionsBegin) {}
};

// mavgen's CRC_EXTRA: X.25 over "NAME " then, per base field in wire order,
// "type " "name " and the array length byte for arrays; folded to 8 bits.
struct CrcExtraVisitor {
  uint16_t crc = kCrcInit;
  bool in_extensions = false;
  template <class T>
  constexpr void operator()(std::string_view name, const T&) {
    if (in_extensions) return;
    using Shape = FieldShape<T>;
    crc = crc_x25(type_name<typename Shape::Element>(), crc);
    crc = crc_accumulate(' ', crc);
    crc = crc_x25(name, crc);
    crc = crc_accumulate(' ', crc);
    if constexpr (Shape::kArray) crc = crc_accumulate(static_cast<uint8_t>(Shape::kCount), crc);
  }
  constexpr void operator()(ExtensionsBegin) { in_extensions = true; }
};

struct SortedVisitor {
  std::size_t last_size = 8;
  bool sorted = true;
  bool in_extensions = false;
  template <class T>
  constexpr void operator()(std::string_view, const T&) {
    if (in_extensions) return;
    const std::size_t s = sizeof(typename FieldShape<T>::Element);
    if (s > last_size) sorted = false;
    last_size = s;
  }
  constexpr void operator()(ExtensionsBegin) { in_extensions = true; }
};

}  // namespace detail

template <Message M>
constexpr std::size_t computed_payload_len() {
  const M m{};
  detail::SizeVisitor v;
  M::fields(m, v);
  return v.size;
}

template <Message M>
constexpr uint8_t computed_crc_extra() {
  const M m{};
  detail::CrcExtraVisitor v;
  v.crc = crc_x25(info_of<M>().name);
  v.crc = crc_accumulate(' ', v.crc);
  M::fields(m, v);
  return static_cast<uint8_t>((v.crc & 0xFF) ^ (v.crc >> 8));
}

template <Message M>
constexpr bool base_fields_sorted_by_size() {
  const M m{};
  detail::SortedVisitor v;
  M::fields(m, v);
  return v.sorted;
}

template <Message M>
constexpr bool layout_matches_table() {
  return computed_payload_len<M>() == info_of<M>().payload_len &&
         computed_crc_extra<M>() == info_of<M>().crc_extra && base_fields_sorted_by_size<M>();
}

static_assert(layout_matches_table<Heartbeat>(), "HEARTBEAT layout");
static_assert(layout_matches_table<SysStatus>(), "SYS_STATUS layout");
static_assert(layout_matches_table<AttitudeQuaternion>(), "ATTITUDE_QUATERNION layout");
static_assert(layout_matches_table<LocalPositionNed>(), "LOCAL_POSITION_NED layout");
static_assert(layout_matches_table<ServoOutputRaw>(), "SERVO_OUTPUT_RAW layout");
static_assert(layout_matches_table<CommandLong>(), "COMMAND_LONG layout");
static_assert(layout_matches_table<CommandAck>(), "COMMAND_ACK layout");
static_assert(layout_matches_table<SetAttitudeTarget>(), "SET_ATTITUDE_TARGET layout");
static_assert(layout_matches_table<AttitudeTarget>(), "ATTITUDE_TARGET layout");
static_assert(layout_matches_table<SetPositionTargetLocalNed>(), "SET_POSITION_TARGET_LOCAL_NED layout");
static_assert(layout_matches_table<HighresImu>(), "HIGHRES_IMU layout");
static_assert(layout_matches_table<AttPosMocap>(), "ATT_POS_MOCAP layout");
static_assert(layout_matches_table<ButtonChange>(), "BUTTON_CHANGE layout");
static_assert(layout_matches_table<Odometry>(), "ODOMETRY layout");
static_assert(layout_matches_table<ActuatorOutputStatus>(), "ACTUATOR_OUTPUT_STATUS layout");
static_assert(std::tuple_size_v<AllMessages> == kKnownMessages.size(), "a typed struct per table entry");

// ---- pack / unpack

namespace detail {

template <class T>
using UintOfSize = std::conditional_t<
    sizeof(T) == 1, uint8_t,
    std::conditional_t<sizeof(T) == 2, uint16_t, std::conditional_t<sizeof(T) == 4, uint32_t, uint64_t>>>;

template <class T>
void put_le(uint8_t* p, T value) {
  const auto u = std::bit_cast<UintOfSize<T>>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) p[i] = static_cast<uint8_t>(u >> (8 * i));
}

template <class T>
T get_le(const uint8_t* p) {
  UintOfSize<T> u = 0;
  for (std::size_t i = sizeof(T); i-- > 0;) u = static_cast<UintOfSize<T>>((u << 8) | p[i]);
  return std::bit_cast<T>(u);
}

struct PackVisitor {
  uint8_t* out;
  std::size_t offset = 0;
  template <class T>
  void operator()(std::string_view, const T& field) {
    if constexpr (FieldShape<T>::kArray) {
      for (const auto& e : field) put(e);
    } else {
      put(field);
    }
  }
  void operator()(ExtensionsBegin) {}
  template <class E>
  void put(E e) {
    put_le(out + offset, e);
    offset += sizeof(E);
  }
};

struct UnpackVisitor {
  const uint8_t* in;
  std::size_t offset = 0;
  template <class T>
  void operator()(std::string_view, T& field) {
    if constexpr (FieldShape<T>::kArray) {
      for (auto& e : field) get(e);
    } else {
      get(field);
    }
  }
  void operator()(ExtensionsBegin) {}
  template <class E>
  void get(E& e) {
    e = get_le<E>(in + offset);
    offset += sizeof(E);
  }
};

}  // namespace detail

template <Message M>
inline constexpr std::size_t kPayloadLen = info_of<M>().payload_len;

// (message) => (full-length payload, little-endian, fields in wire order)
template <Message M>
void pack(const M& msg, std::span<uint8_t, kPayloadLen<M>> out) {
  M::fields(msg, detail::PackVisitor{out.data()});
}

// (full-length payload) => (message)
template <Message M>
M unpack(std::span<const uint8_t, kPayloadLen<M>> in) {
  M msg{};
  M::fields(msg, detail::UnpackVisitor{in.data()});
  return msg;
}

// (message, ids, optional signing) => (one frame in out; kMaxPacketLen bytes always suffice)
template <Message M>
EncodeResult encode(const M& msg, const FrameIds& ids, std::span<uint8_t> out, const SignRequest* sign = nullptr) {
  std::array<uint8_t, kPayloadLen<M>> payload{};
  pack(msg, std::span<uint8_t, kPayloadLen<M>>(payload));
  return encode_frame(info_of<M>(), ids, payload, out, sign);
}

// (frame) => (message M, or nullopt when the frame carries another message)
template <Message M>
std::optional<M> decode(const Frame& frame) {
  if (frame.header.msgid != M::kId) return std::nullopt;
  return unpack<M>(std::span<const uint8_t, kPayloadLen<M>>(frame.payload.data(), kPayloadLen<M>));
}

// ---- field descriptions (for tools: `phui mavlink table`, JSON)
struct FieldInfo {
  std::string_view name;
  std::string_view type;         // element type, common.xml spelling
  std::size_t element_size = 0;  // bytes per element
  std::size_t array_length = 0;  // 0: not an array
  std::size_t offset = 0;        // byte offset in the full payload
  bool extension = false;
};

namespace detail {
template <class F>
struct FieldInfoVisitor {
  F& f;
  std::size_t offset = 0;
  bool ext = false;
  template <class T>
  constexpr void operator()(std::string_view name, const T&) {
    using Shape = FieldShape<T>;
    f(FieldInfo{name, type_name<typename Shape::Element>(), sizeof(typename Shape::Element),
                Shape::kArray ? Shape::kCount : 0, offset, ext});
    offset += sizeof(typename Shape::Element) * Shape::kCount;
  }
  constexpr void operator()(ExtensionsBegin) { ext = true; }
};
}  // namespace detail

// Calls f(const FieldInfo&) for each field of M in wire order.
template <Message M, class F>
constexpr void for_each_field_info(F&& f) {
  const M m{};
  M::fields(m, detail::FieldInfoVisitor<F>{f});
}

template <Message M>
constexpr std::size_t field_count() {
  std::size_t n = 0;
  for_each_field_info<M>([&](const FieldInfo&) { ++n; });
  return n;
}

// The fields of message M in wire order, built at compile time.
template <Message M>
inline constexpr auto kFieldInfos = [] {
  std::array<FieldInfo, field_count<M>()> out{};
  std::size_t i = 0;
  for_each_field_info<M>([&](const FieldInfo& f) { out[i++] = f; });
  return out;
}();

// The fields of the message with this id in wire order (empty for an unknown id).
std::span<const FieldInfo> field_infos(uint32_t msgid);

}  // namespace phui::mavlink
