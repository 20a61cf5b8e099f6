// Ring geometry (paper §2.2, §4): sensor s_i at p_si on a ring of radius L in the body's
// x-y plane, inward normal N_i. Click angles are measured in B from x_B toward y_B.
import type { RingDescription, RotorDescription, SensorDescription, Vec3 } from '../protocol/messages';

// ring angle of a point given in B (the ring lies in B's x-y plane)
export function angleOfBodyPoint(p_B: Vec3): number {
  return Math.atan2(p_B[1], p_B[0]);
}

export function sensorAngle(s: SensorDescription): number {
  return Math.atan2(s.position_B_m[1], s.position_B_m[0]);
}

// wrapped difference in (−π, π]
export function angleDiff(a: number, b: number): number {
  let d = (a - b) % (2 * Math.PI);
  if (d > Math.PI) d -= 2 * Math.PI;
  if (d <= -Math.PI) d += 2 * Math.PI;
  return d;
}

// The sensor nearest to a ring angle (its 1-based number), or null for an empty ring.
export function nearestSensor(ring: RingDescription, angle_rad: number): number | null {
  let best: number | null = null, bestD = Infinity;
  for (const s of ring.sensors) {
    const d = Math.abs(angleDiff(sensorAngle(s), angle_rad));
    if (d < bestD) {
      bestD = d;
      best = s.number;
    }
  }
  return best;
}

// The paper's ring: n push buttons at p_si = R_z(2π(i−1)/n)·L·e1, N_i = −R_z(2π(i−1)/n)·e1
// (n = 8: π(i−1)/4).
export function paperRing(n = 8, radius_m = 0.34, tube_radius_m = 0.01): RingDescription {
  const sensors: SensorDescription[] = [];
  for (let i = 0; i < n; i++) {
    const a = (2 * Math.PI * i) / n;
    const c = Math.cos(a), s = Math.sin(a);
    sensors.push({
      number: i + 1,
      position_B_m: [radius_m * c, radius_m * s, 0],
      normal_B: [-c, -s, 0],
      kind: 'push_button',
      activation_N: 0.5,
      bits: 1,
    });
  }
  return { radius_m, tube_radius_m, sensors };
}

// Rotor i at 45° + 90°·i ("x") or 90°·i ("plus"), rotor 0 counter-clockwise seen from
// above (+1), neighbours alternating (docs/vehicle-params.md, rotors).
export function rotorLayout(layout: string, arm_length_m: number): RotorDescription[] {
  const offset = layout === 'plus' ? 0 : Math.PI / 4;
  return [0, 1, 2, 3].map((i) => {
    const a = offset + (Math.PI / 2) * i;
    return { position_B_m: [arm_length_m * Math.cos(a), arm_length_m * Math.sin(a), 0] as Vec3, spin: (i % 2 === 0 ? 1 : -1) as 1 | -1 };
  });
}
