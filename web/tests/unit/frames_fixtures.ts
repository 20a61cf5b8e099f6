// Schema-valid telemetry payloads for the state tests (checked against
// server/schema/vehicle_frame.json and world_frame.json in state.test.ts).
import type { BackendName, LinkFrame, QuatWxyz, Vec3, VehicleFrame, WorldFrame } from '../../src/protocol/messages';

const z3 = (): Vec3 => [0, 0, 0];

export function yawQuat(yaw: number): QuatWxyz {
  return [Math.cos(yaw / 2), 0, 0, Math.sin(yaw / 2)];
}

export function vehicleFrame(o: {
  name?: string;
  t_s: number;
  yaw?: number;
  p_W_m?: Vec3;
  F_int_hat_H?: Vec3;
  F_int_hat_W?: Vec3;
  F_dis_hat_W?: Vec3;
  F_int_true_W?: Vec3;
  F_dis_true_W?: Vec3;
  p_a_W_m?: Vec3;
  p_d_W_m?: Vec3;
  buttons?: boolean[];
  levels?: number[];
}): VehicleFrame {
  const yaw = o.yaw ?? 0;
  const q = yawQuat(yaw);
  const n = o.buttons?.length ?? 8;
  const p = o.p_W_m ?? [0, 0, 1];
  return {
    name: o.name ?? 'alpha',
    t_s: o.t_s,
    armed: true,
    backend: 'sim',
    measured: {
      t_s: o.t_s,
      p_W_m: p,
      v_W_mps: z3(),
      q_WB_wxyz: q,
      rpy_rad: [0, 0, yaw],
      omega_B_radps: z3(),
      pose_valid: true,
      buttons: o.buttons ?? Array(n).fill(false),
      levels: o.levels ?? Array(n).fill(0),
    },
    truth: {
      p_W_m: p,
      v_W_mps: z3(),
      q_WB_wxyz: q,
      rpy_rad: [0, 0, yaw],
      omega_B_radps: z3(),
      F_int_W_N: o.F_int_true_W ?? z3(),
      tau_int_B_Nm: z3(),
      F_dis_W_N: o.F_dis_true_W ?? z3(),
      tau_dis_B_Nm: z3(),
      sensor_force_N: Array(n).fill(0),
      in_contact: false,
    },
    stack: {
      t_s: o.t_s,
      flags: 0,
      flag_names: [],
      F_ext_H_N: z3(),
      tau_ext_B_Nm: z3(),
      split: {
        status: 'ok',
        active: [],
        F_int_B_N: [],
        tau_int_z_B_Nm: [],
        F_int_H_N: o.F_int_hat_H ?? z3(),
        tau_int_B_Nm: z3(),
        F_dis_B_N: z3(),
        tau_dis_B_Nm: [0.01, 0.02, 0.03],
        objective: 0,
        iterations: 1,
        solve_time_us: 3,
      },
      F_int_W_N: o.F_int_hat_W ?? z3(),
      F_dis_W_N: o.F_dis_hat_W ?? z3(),
      F_a_W_N: z3(),
      p_d_W_m: o.p_d_W_m ?? [0, 0, 1],
      v_d_W_mps: z3(),
      a_d_W_mps2: z3(),
      p_a_W_m: o.p_a_W_m ?? [0, 0, 1],
      v_a_W_mps: [0.1, 0.2, 0.3],
      a_a_W_mps2: [1, 2, 3],
      e_p_W_m: z3(),
      e_v_W_mps: z3(),
      e_R: z3(),
      e_omega_radps: z3(),
      f_d_W_N: [0, 0, 15.7],
      q_WB_desired_wxyz: [1, 0, 0, 0],
      thrust_cmd_N: 15.7,
      torque_cmd_B_Nm: z3(),
      rotor_speed_radps: [511, 511, 511, 511],
      thrust_mixed_N: 15.7,
      torque_mixed_B_Nm: z3(),
    },
  };
}

// A link block as the server sends it (server/schema/world_frame.json#/definitions/link).
export function linkFrame(o: Partial<LinkFrame> = {}): LinkFrame {
  return {
    t_s: 10,
    connected: true,
    healthy: true,
    reason: '',
    link_age_s: 0.004,
    heartbeat_age_s: 0.4,
    pose_age_s: 0.008,
    armed: false,
    offboard: false,
    custom_mode: 3 << 16,
    failsafe: 'nominal',
    button_mask: 0,
    frames_rx: 5000,
    rx_errors: 0,
    setpoints_tx: 1000,
    ...o,
  };
}

export function worldFrame(o: {
  t_s: number;
  epoch?: number;
  vehicles: { name: string; p: Vec3; p_a?: Vec3; buttons?: boolean[]; backend?: BackendName; link?: LinkFrame }[];
}): WorldFrame {
  return {
    t_s: o.t_s,
    seq: Math.round(o.t_s * 1000),
    epoch: o.epoch ?? 0,
    paused: false,
    speed: 1,
    realtime_factor: 1,
    behind: false,
    steps: Math.round(o.t_s * 1000),
    recording: false,
    vehicles: o.vehicles.map((v) => ({
      name: v.name,
      armed: true,
      p_W_m: v.p,
      q_WB_wxyz: [1, 0, 0, 0],
      v_W_mps: [0, 0, 0],
      buttons: v.buttons ?? Array(8).fill(false),
      in_contact: false,
      p_a_W_m: v.p_a ?? v.p,
      backend: v.backend ?? 'sim',
      ...(v.link ? { link: v.link } : {}),
    })),
    avatars: [{ name: 'hand', hand_p_W_m: [1, 0, 1], body_p_W_m: [1.5, 0, 0], action: 'none', target: '', in_contact: false, phase: 'idle' }],
  };
}
