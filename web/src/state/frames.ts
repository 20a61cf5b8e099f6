// Frame helpers (paper §2): W world (North-West-Up), B body at the CoM, H heading frame
// (W turned by the yaw ψ of B only). Quaternions are [w, x, y, z] of R_B^W.
import type { QuatWxyz, Vec3 } from '../protocol/messages';

// v_W = R_B^W v_B
export function rotate(q: QuatWxyz, v: Vec3): Vec3 {
  const [w, x, y, z] = q;
  // t = 2 q_vec × v;  v' = v + w t + q_vec × t
  const tx = 2 * (y * v[2] - z * v[1]);
  const ty = 2 * (z * v[0] - x * v[2]);
  const tz = 2 * (x * v[1] - y * v[0]);
  return [
    v[0] + w * tx + (y * tz - z * ty),
    v[1] + w * ty + (z * tx - x * tz),
    v[2] + w * tz + (x * ty - y * tx),
  ];
}

// v_B = (R_B^W)ᵀ v_W
export function rotateInverse(q: QuatWxyz, v: Vec3): Vec3 {
  return rotate([q[0], -q[1], -q[2], -q[3]], v);
}

// yaw ψ of R_B^W = R_z(ψ) R_y(θ) R_x(φ) (paper eq. 2)
export function yawOf(q: QuatWxyz): number {
  const [w, x, y, z] = q;
  return Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z));
}

// R_B^W from Z-Y-X Euler angles (roll φ, pitch θ, yaw ψ), radians
export function quatFromRpy(roll: number, pitch: number, yaw: number): QuatWxyz {
  const cr = Math.cos(roll / 2), sr = Math.sin(roll / 2);
  const cp = Math.cos(pitch / 2), sp = Math.sin(pitch / 2);
  const cy = Math.cos(yaw / 2), sy = Math.sin(yaw / 2);
  const q: QuatWxyz = [
    cr * cp * cy + sr * sp * sy,
    sr * cp * cy - cr * sp * sy,
    cr * sp * cy + sr * cp * sy,
    cr * cp * sy - sr * sp * cy,
  ];
  return q[0] < 0 ? [-q[0], -q[1], -q[2], -q[3]] : q;
}

// v_H = R_z(ψ)ᵀ v_W
export function worldToHeading(yaw: number, v: Vec3): Vec3 {
  const c = Math.cos(yaw), s = Math.sin(yaw);
  return [c * v[0] + s * v[1], -s * v[0] + c * v[1], v[2]];
}

// v_W = R_z(ψ) v_H
export function headingToWorld(yaw: number, v: Vec3): Vec3 {
  const c = Math.cos(yaw), s = Math.sin(yaw);
  return [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]];
}

export function add(a: Vec3, b: Vec3): Vec3 {
  return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
}
export function sub(a: Vec3, b: Vec3): Vec3 {
  return [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
}
export function norm(a: Vec3): number {
  return Math.hypot(a[0], a[1], a[2]);
}

// finite numbers only (the page never shows NaN as a position)
export function isVec3(v: unknown): v is Vec3 {
  return Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number' && Number.isFinite(x));
}
export function isQuat(v: unknown): v is QuatWxyz {
  return Array.isArray(v) && v.length === 4 && v.every((x) => typeof x === 'number' && Number.isFinite(x));
}
