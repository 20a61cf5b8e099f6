// The plotted signals of one vehicle, one row per telemetry frame, in the same frames as
// the run CSV (engine/telemetry_signals.hpp) so live and replayed plots are the same:
//   forces in H (heading frame), torques in B, positions in W.
// (VehicleFrame) => row;  (CSV columns of telemetry_<name>.csv) => rows
import type { Vec3, VehicleFrame } from '../protocol/messages';
import { worldToHeading } from './frames';

export const MAX_SENSORS = 16;

const xyz = (name: string) => [`${name}.x`, `${name}.y`, `${name}.z`];

export const PLOT_COLUMNS: readonly string[] = [
  't',
  ...xyz('F_int_H'), // F̂_int (split)
  ...xyz('F_int_true_H'),
  ...xyz('F_dis_H'), // F̂_dis
  ...xyz('F_dis_true_H'),
  ...xyz('p_a_W'), // admittance reference p_a, ṗ_a, p̈_a
  ...xyz('v_a_W'),
  ...xyz('a_a_W'),
  ...xyz('err_p_a'), // tracking error: true p − p_a
  ...xyz('tau_dis_B'), // τ̂_dis
  ...Array.from({ length: MAX_SENSORS }, (_, i) => `button.s${i + 1}`),
];

export const COL: Readonly<Record<string, number>> = Object.fromEntries(PLOT_COLUMNS.map((c, i) => [c, i]));

function put(out: Float64Array, name: string, v: Vec3 | undefined): void {
  const c = COL[`${name}.x`];
  out[c] = v ? v[0] : NaN;
  out[c + 1] = v ? v[1] : NaN;
  out[c + 2] = v ? v[2] : NaN;
}

// Fills `out` (length PLOT_COLUMNS.length) from a live vehicle frame.
export function rowFromVehicleFrame(f: VehicleFrame, out: Float64Array): void {
  const st = f.stack, tr = f.truth, me = f.measured;
  out[0] = f.t_s;
  const yaw_meas = me.rpy_rad[2]; // the attitude the stack used (F_dis_H of the CSV)
  const yaw_true = tr.rpy_rad[2];
  put(out, 'F_int_H', st.split.F_int_H_N);
  put(out, 'F_int_true_H', worldToHeading(yaw_true, tr.F_int_W_N));
  put(out, 'F_dis_H', worldToHeading(yaw_meas, st.F_dis_W_N));
  put(out, 'F_dis_true_H', worldToHeading(yaw_true, tr.F_dis_W_N));
  put(out, 'p_a_W', st.p_a_W_m);
  put(out, 'v_a_W', st.v_a_W_mps);
  put(out, 'a_a_W', st.a_a_W_mps2);
  put(out, 'err_p_a', [tr.p_W_m[0] - st.p_a_W_m[0], tr.p_W_m[1] - st.p_a_W_m[1], tr.p_W_m[2] - st.p_a_W_m[2]]);
  put(out, 'tau_dis_B', st.split.tau_dis_B_Nm);
  const b0 = COL['button.s1'];
  for (let i = 0; i < MAX_SENSORS; i++) {
    // force sensors report a level, push buttons 0/1 (the CSV's button.sK)
    const level = me.levels[i];
    out[b0 + i] = i < me.buttons.length ? (level > 0 ? level : me.buttons[i] ? 1 : 0) : NaN;
  }
}

// Maps PLOT_COLUMNS to the columns of a run CSV header: index per plot column (-1: the
// CSV has no such column; the plot shows a gap).
export function csvColumnMap(header: readonly string[]): Int32Array {
  const index = new Map(header.map((h, i) => [h.trim(), i]));
  const map = new Int32Array(PLOT_COLUMNS.length).fill(-1);
  PLOT_COLUMNS.forEach((c, i) => {
    map[i] = index.get(c === 't' ? 't_s' : c) ?? -1;
  });
  return map;
}
