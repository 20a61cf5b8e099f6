// Typed messages of the native protocol `phui.v1` (server/schema/*.json, docs/protocol.md).
// Frames: W world (North-West-Up), B body, H heading (yaw of B only); units in the names.

export type Vec3 = [number, number, number];
export type QuatWxyz = [number, number, number, number];
export type RequestId = string | number;

// ---- world description (world_description.json) ----

export interface SensorDescription {
  number: number; // 1-based (paper s_i)
  position_B_m: Vec3;
  normal_B: Vec3; // inward normal
  kind: 'push_button' | 'force_sensor';
  activation_N: number;
  bits: number;
}

export interface RingDescription {
  radius_m: number;
  tube_radius_m: number;
  sensors: SensorDescription[];
}

export interface RotorDescription {
  position_B_m: Vec3;
  spin: -1 | 1;
}

// The hardware link attached to a vehicle (phui serve --hardware, docs/hardware.md).
export interface HardwareDescription {
  link: string; // the transport, e.g. "udp 127.0.0.1:14550 <-> 127.0.0.1:40123"
  pose_source: string; // "mocap udp ..." | "autopilot"
  setpoints: 'attitude' | 'direct';
  autopilot: 'px4' | 'ardupilot';
}

export type BackendName = 'sim' | 'hardware';

export interface VehicleDescription {
  name: string;
  mass_kg: number;
  arm_length_m: number;
  control_rate_Hz: number;
  rotors: RotorDescription[];
  ring: RingDescription;
  backend?: BackendName; // what flies it now (absent in recorded runs: sim)
  hardware?: HardwareDescription; // absent: no hardware link
}

export interface WorldDescription {
  version: number;
  scenario: string;
  physics_rate_Hz: number;
  telemetry_rate_Hz: number;
  features: Record<string, boolean>;
  vehicles: VehicleDescription[];
  avatars: { name: string }[];
}

// ---- channel payloads ----

// Health of a vehicle's hardware link at the snapshot (times on the link's clock).
export interface LinkFrame {
  t_s: number;
  connected: boolean;
  healthy: boolean; // the precondition of the switch to hardware
  reason: string; // first failing check, '' when healthy
  link_age_s: number;
  heartbeat_age_s: number;
  pose_age_s: number;
  armed: boolean; // as the vehicle reports it
  offboard: boolean;
  custom_mode: number;
  failsafe: 'nominal' | 'hold' | 'land' | 'killed';
  button_mask: number;
  frames_rx: number;
  rx_errors: number;
  setpoints_tx: number;
}

export interface WorldFrameVehicle {
  name: string;
  armed: boolean;
  p_W_m: Vec3;
  q_WB_wxyz: QuatWxyz;
  v_W_mps: Vec3;
  buttons: boolean[];
  in_contact: boolean;
  p_a_W_m: Vec3;
  backend?: BackendName;
  link?: LinkFrame; // only for vehicles with a hardware link
}

export interface WorldFrameAvatar {
  name: string;
  hand_p_W_m: Vec3;
  body_p_W_m: Vec3;
  action: string;
  target: string;
  in_contact: boolean;
  phase?: string; // idle, reach, press, launch, grab, hold, back_off, return (engine/avatar.hpp)
}

export interface WorldFrame {
  t_s: number;
  seq: number;
  epoch: number;
  paused: boolean;
  speed: number;
  realtime_factor: number;
  behind: boolean;
  steps: number;
  recording: boolean;
  vehicles: WorldFrameVehicle[];
  avatars: WorldFrameAvatar[];
}

export interface SplitTelemetry {
  status: 'ok' | 'none_active' | 'degenerate' | 'solver_failure';
  active: number[]; // 0-based sensor indices
  F_int_B_N: Vec3[];
  tau_int_z_B_Nm: number[];
  F_int_H_N: Vec3;
  tau_int_B_Nm: Vec3;
  F_dis_B_N: Vec3;
  tau_dis_B_Nm: Vec3;
  objective: number;
  iterations: number;
  solve_time_us: number;
}

export interface StackTelemetry {
  t_s: number;
  flags: number;
  flag_names: string[];
  F_ext_H_N: Vec3;
  tau_ext_B_Nm: Vec3;
  split: SplitTelemetry;
  F_int_W_N: Vec3;
  F_dis_W_N: Vec3;
  F_a_W_N: Vec3;
  p_d_W_m: Vec3;
  v_d_W_mps: Vec3;
  a_d_W_mps2: Vec3;
  p_a_W_m: Vec3;
  v_a_W_mps: Vec3;
  a_a_W_mps2: Vec3;
  e_p_W_m: Vec3;
  e_v_W_mps: Vec3;
  e_R: Vec3;
  e_omega_radps: Vec3;
  f_d_W_N: Vec3;
  q_WB_desired_wxyz: QuatWxyz;
  thrust_cmd_N: number;
  torque_cmd_B_Nm: Vec3;
  rotor_speed_radps: number[];
  thrust_mixed_N: number;
  torque_mixed_B_Nm: Vec3;
}

export interface VehicleFrame {
  name: string;
  t_s: number;
  armed: boolean;
  backend?: BackendName; // hardware: measured/stack from the link, truth = measured state
  link?: LinkFrame;
  measured: {
    t_s: number;
    p_W_m: Vec3;
    v_W_mps: Vec3;
    q_WB_wxyz: QuatWxyz;
    rpy_rad: Vec3;
    omega_B_radps: Vec3;
    pose_valid: boolean;
    buttons: boolean[];
    levels: number[];
  };
  truth: {
    p_W_m: Vec3;
    v_W_mps: Vec3;
    q_WB_wxyz: QuatWxyz;
    rpy_rad: Vec3;
    omega_B_radps: Vec3;
    F_int_W_N: Vec3;
    tau_int_B_Nm: Vec3;
    F_dis_W_N: Vec3;
    tau_dis_B_Nm: Vec3;
    sensor_force_N: number[];
    in_contact: boolean;
  };
  stack: StackTelemetry;
}

// ---- server → client messages ----

export type ErrorCode =
  | 'parse_error'
  | 'number_out_of_range'
  | 'binary_not_supported'
  | 'invalid_request'
  | 'unknown_op'
  | 'missing_field'
  | 'unknown_field'
  | 'invalid_field'
  | 'unknown_channel'
  | 'unknown_vehicle'
  | 'unknown_sensor'
  | 'unknown_avatar'
  | 'already_exists'
  | 'not_subscribed'
  | 'unauthorized'
  | 'rate_limited'
  | 'busy'
  | 'not_available'
  | 'failed'
  | 'internal_error';

export interface ProtocolErrorBody {
  code: ErrorCode | string;
  message: string;
}

export interface OkReply {
  ok: true;
  op: string;
  id?: RequestId;
  [field: string]: unknown;
}

export interface ErrorReply {
  ok: false;
  op?: string;
  id?: RequestId;
  error: ProtocolErrorBody;
}

export interface HelloReply extends OkReply {
  op: 'hello';
  server: { name: string; version: string; protocol: 'phui.v1' };
  session: number;
  control: boolean;
  capabilities: { observe: string[]; control: string[] };
  channels: string[];
  limits: {
    max_message_bytes: number;
    requests_per_s: number;
    request_burst: number;
    max_clients: number;
    min_rate_Hz: number;
    max_rate_Hz: number;
  };
  world: WorldDescription;
  status: { t_s: number; seq: number; paused: boolean; speed: number; recording: boolean };
}

export interface TelemetryMessage {
  op: 'telemetry';
  channel: string;
  seq: number;
  t_s: number;
  data: unknown; // WorldFrame for "world", VehicleFrame for "vehicle/<name>"
}

export interface WorldEvent {
  type: string; // button, contact_begin, contact_end, failsafe, error, command_failed, world, ...
  t_s: number;
  vehicle?: string;
  sensor?: number;
  active?: boolean;
  level?: number;
  message?: string;
  op?: string;
  id?: RequestId;
  error?: ProtocolErrorBody;
  [field: string]: unknown;
}

export interface EventsMessage {
  op: 'events';
  events: WorldEvent[];
  dropped: number;
}

export interface WorldChangedMessage {
  op: 'world_changed';
  world: WorldDescription;
  unsubscribed: string[];
}

export type ServerMessage = OkReply | ErrorReply | TelemetryMessage | EventsMessage | WorldChangedMessage;

// ---- client → server requests ----
// Each request is a plain object {op, ...}; the client adds `id`. The builders in
// commands.ts produce them from UI values (tests validate them against the schemas).

export interface Request {
  op: string;
  [field: string]: unknown;
}

export const VEHICLE_CHANNEL_PREFIX = 'vehicle/';
export const vehicleChannel = (name: string): string => VEHICLE_CHANNEL_PREFIX + name;
