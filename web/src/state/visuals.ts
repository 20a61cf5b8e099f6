// What the 3D view draws of a vehicle or an avatar at one instant — built from live
// frames (world channel + vehicle channel) or from a replayed run, so that the scene
// does not care where the data came from. All in W.
import type { QuatWxyz, Vec3, VehicleFrame, WorldFrameAvatar, WorldFrameVehicle } from '../protocol/messages';
import { add, isVec3 } from './frames';

export interface VehicleVisual {
  name: string;
  p_W_m: Vec3;
  q_WB_wxyz: QuatWxyz;
  buttons: boolean[]; // sensor s_(i+1) at index i, as the stack read it
  in_contact: boolean;
  p_a_W_m: Vec3 | null; // admittance reference
  p_d_W_m: Vec3 | null; // desired trajectory point (vehicle channel only)
  F_int_W_N: Vec3 | null; // F̂_int
  F_dis_W_N: Vec3 | null; // F̂_dis
  F_ext_true_W_N: Vec3 | null; // true external force = true F_int + true F_dis
  rotor_speed_radps: number[] | null;
  armed: boolean;
}

export interface AvatarVisual {
  name: string;
  hand_p_W_m: Vec3;
  body_p_W_m: Vec3 | null; // feet; null: not drawn (not recorded in a replay, or the
  // server's operator hand, which has no body of its own)
  in_contact: boolean;
  action: string;
}

// The world channel gives poses of every vehicle; the (possibly older) vehicle frame adds
// the forces and the desired point.
export function vehicleVisual(w: WorldFrameVehicle, f: VehicleFrame | null): VehicleVisual {
  return {
    name: w.name,
    p_W_m: w.p_W_m,
    q_WB_wxyz: w.q_WB_wxyz,
    buttons: w.buttons,
    in_contact: w.in_contact,
    p_a_W_m: w.p_a_W_m,
    p_d_W_m: f ? f.stack.p_d_W_m : null,
    F_int_W_N: f ? f.stack.F_int_W_N : null,
    F_dis_W_N: f ? f.stack.F_dis_W_N : null,
    F_ext_true_W_N: f ? add(f.truth.F_int_W_N, f.truth.F_dis_W_N) : null,
    rotor_speed_radps: f ? f.stack.rotor_speed_radps : null,
    armed: w.armed,
  };
}

// `listed`: the avatar is in the world description (the server's operator hands
// "op-<vehicle>" are not: they are drawn as a hand only)
export function avatarVisual(a: WorldFrameAvatar, listed = true): AvatarVisual {
  return { name: a.name, hand_p_W_m: a.hand_p_W_m, body_p_W_m: listed && isVec3(a.body_p_W_m) ? a.body_p_W_m : null, in_contact: a.in_contact, action: a.action };
}
