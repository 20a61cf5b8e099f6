// ReplayRun: a recorded run directory (`phui run --out DIR` or a server recording;
// engine/run_recorder.hpp) turned into what the live view shows, at any time t:
//   telemetry_<vehicle>.csv => vehicle visuals at t, plot rows in [t − window, t], trails
//   avatars.csv             => avatar hands at t
//   events.jsonl            => events up to t
//   scenario.json           => ring geometry and rotors of each vehicle (else the paper's ring)
//   summary.json            => shown as is (metrics, expectations)
import type { QuatWxyz, RingDescription, RotorDescription, Vec3, VehicleDescription, WorldEvent } from '../protocol/messages';
import { parseNumericCsv, parseRecordCsv, type NumericCsv } from './csv';
import { headingToWorld, quatFromRpy } from './frames';
import { csvColumnMap, PLOT_COLUMNS } from './plot_rows';
import { paperRing, rotorLayout } from './ring_geometry';
import type { PathBuffer, SeriesBuffer } from './ring_buffer';
import type { AvatarVisual, VehicleVisual } from './visuals';

export class ReplayError extends Error {}

const DEG = Math.PI / 180;

export interface ReplayVehicle {
  name: string;
  file: string;
  description: VehicleDescription;
  rows: number;
  t: Float64Array;
  csv: NumericCsv;
  plotMap: Int32Array; // PLOT_COLUMNS => csv column (-1 absent)
  col: (name: string) => Float64Array | null;
  n_sensors: number;
}

export interface ReplayAvatar {
  name: string;
  t: Float64Array;
  hand: Float64Array; // 3 per row
  in_contact: Uint8Array;
  action: string[];
}

// index of the last row with t[i] <= t_s (-1 if none)
export function rowAt(t: Float64Array, t_s: number): number {
  let lo = 0, hi = t.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (t[mid] <= t_s) lo = mid + 1;
    else hi = mid;
  }
  return lo - 1;
}

export class ReplayRun {
  readonly vehicles: ReplayVehicle[];
  readonly avatars: ReplayAvatar[];
  readonly events: WorldEvent[];
  readonly summary: unknown;
  readonly scenario: unknown;
  readonly t0: number;
  readonly t1: number;
  readonly warnings: string[];
  readonly name: string;

  private constructor(init: {
    vehicles: ReplayVehicle[];
    avatars: ReplayAvatar[];
    events: WorldEvent[];
    summary: unknown;
    scenario: unknown;
    warnings: string[];
    name: string;
  }) {
    this.vehicles = init.vehicles;
    this.avatars = init.avatars;
    this.events = init.events;
    this.summary = init.summary;
    this.scenario = init.scenario;
    this.warnings = init.warnings;
    this.name = init.name;
    let t0 = Infinity, t1 = -Infinity;
    for (const v of this.vehicles)
      if (v.rows > 0) {
        t0 = Math.min(t0, v.t[0]);
        t1 = Math.max(t1, v.t[v.rows - 1]);
      }
    this.t0 = Number.isFinite(t0) ? t0 : 0;
    this.t1 = Number.isFinite(t1) ? t1 : 0;
  }

  // files: base name => text (the picked directory; subfolders are ignored)
  static fromFiles(files: Map<string, string>, name = 'run'): ReplayRun {
    const warnings: string[] = [];
    const json = (file: string): unknown => {
      const text = files.get(file);
      if (text === undefined) return null;
      try {
        return JSON.parse(text);
      } catch (e) {
        warnings.push(`${file}: not valid JSON (${(e as Error).message})`);
        return null;
      }
    };
    const scenario = json('scenario.json');
    const summary = json('summary.json');
    const telemetry = [...files.keys()].filter((f) => /^telemetry_.+\.csv$/.test(f)).sort();
    if (telemetry.length === 0)
      throw new ReplayError(
        `${name}: no telemetry_<vehicle>.csv in this directory (found: ${[...files.keys()].sort().join(', ') || 'nothing'}); pick a run directory written by \`phui run --out\``,
      );
    const vehicles: ReplayVehicle[] = [];
    for (const file of telemetry) {
      let csv: NumericCsv;
      try {
        csv = parseNumericCsv(files.get(file)!, file);
      } catch (e) {
        warnings.push((e as Error).message);
        continue;
      }
      const tIdx = csv.header.indexOf('t_s');
      if (tIdx < 0) {
        warnings.push(`${file}: no t_s column`);
        continue;
      }
      if (csv.skipped.length) warnings.push(`${file}: skipped ${csv.skipped.length} malformed row(s) (first at line ${csv.skipped[0]})`);
      const vname = file.slice('telemetry_'.length, -'.csv'.length);
      const n_sensors = csv.header.filter((h) => /^button\.s\d+$/.test(h)).length;
      const index = new Map(csv.header.map((h, i) => [h, i]));
      vehicles.push({
        name: vname,
        file,
        description: describeVehicle(scenario, vname, n_sensors),
        rows: csv.rows,
        t: csv.columns[tIdx],
        csv,
        plotMap: csvColumnMap(csv.header),
        col: (c) => {
          const i = index.get(c);
          return i === undefined ? null : csv.columns[i];
        },
        n_sensors,
      });
    }
    if (vehicles.length === 0) throw new ReplayError(`${name}: no readable telemetry CSV: ${warnings.join('; ')}`);
    const avatars = parseAvatars(files.get('avatars.csv'), warnings);
    const events = parseEvents(files.get('events.jsonl'), warnings);
    return new ReplayRun({ vehicles, avatars, events, summary, scenario, warnings, name });
  }

  vehicle(name: string): ReplayVehicle | undefined {
    return this.vehicles.find((v) => v.name === name);
  }

  descriptions(): VehicleDescription[] {
    return this.vehicles.map((v) => v.description);
  }

  visualsAt(t_s: number): VehicleVisual[] {
    const out: VehicleVisual[] = [];
    for (const v of this.vehicles) {
      const i = rowAt(v.t, t_s);
      if (i < 0) continue;
      const g = (c: string) => v.col(c)?.[i] ?? NaN;
      const vec = (c: string): Vec3 => [g(`${c}.x`), g(`${c}.y`), g(`${c}.z`)];
      const finite = (x: Vec3) => x.every(Number.isFinite);
      const yaw_meas = g('meas.yaw_deg') * DEG;
      const yaw = g('yaw_deg') * DEG;
      const q: QuatWxyz = quatFromRpy(g('roll_deg') * DEG, g('pitch_deg') * DEG, yaw);
      const F_int_H = vec('F_int_H'), F_dis_H = vec('F_dis_H'), F_ext_true_H = vec('F_ext_true_H');
      const p_a = vec('p_a_W'), p_d = vec('p_d_W');
      const yaw_est = Number.isFinite(yaw_meas) ? yaw_meas : yaw;
      const buttons: boolean[] = [];
      for (let k = 1; k <= v.n_sensors; k++) buttons.push(g(`button.s${k}`) > 0);
      const rotors = [1, 2, 3, 4].map((k) => g(`rotor.${k}`));
      out.push({
        name: v.name,
        p_W_m: vec('p_W'),
        q_WB_wxyz: q.every(Number.isFinite) ? q : [1, 0, 0, 0],
        buttons,
        in_contact: g('contacts') > 0,
        p_a_W_m: finite(p_a) ? p_a : null,
        p_d_W_m: finite(p_d) ? p_d : null,
        F_int_W_N: finite(F_int_H) ? headingToWorld(yaw_est, F_int_H) : null,
        F_dis_W_N: finite(F_dis_H) ? headingToWorld(yaw_est, F_dis_H) : null,
        F_ext_true_W_N: finite(F_ext_true_H) ? headingToWorld(yaw, F_ext_true_H) : null,
        rotor_speed_radps: rotors.every(Number.isFinite) ? rotors : null,
        armed: true,
      });
    }
    return out.filter((x) => x.p_W_m.every(Number.isFinite));
  }

  avatarsAt(t_s: number): AvatarVisual[] {
    const out: AvatarVisual[] = [];
    for (const a of this.avatars) {
      const i = rowAt(a.t, t_s);
      if (i < 0) continue;
      out.push({
        name: a.name,
        hand_p_W_m: [a.hand[3 * i], a.hand[3 * i + 1], a.hand[3 * i + 2]],
        body_p_W_m: null,
        in_contact: a.in_contact[i] === 1,
        action: a.action[i],
      });
    }
    return out;
  }

  // Loads the plot rows of [t − window_s, t] into `series` (cleared first).
  fillSeries(name: string, t_s: number, window_s: number, series: SeriesBuffer): void {
    series.clear();
    const v = this.vehicle(name);
    if (!v) return;
    const last = rowAt(v.t, t_s);
    if (last < 0) return;
    let first = rowAt(v.t, t_s - window_s) + 1;
    first = Math.max(first, last + 1 - series.capacity);
    const row = new Float64Array(PLOT_COLUMNS.length);
    for (let i = first; i <= last; i++) {
      for (let c = 0; c < PLOT_COLUMNS.length; c++) {
        const k = v.plotMap[c];
        row[c] = k >= 0 ? v.csv.columns[k][i] : NaN;
      }
      series.push(row);
    }
  }

  // Loads the trails of [t − trail_s, t] (flown p, reference p_a, desired p_d).
  fillTrails(name: string, t_s: number, trail_s: number, trails: { flown: PathBuffer; reference: PathBuffer; desired: PathBuffer }): void {
    for (const p of [trails.flown, trails.reference, trails.desired]) p.clear();
    const v = this.vehicle(name);
    if (!v) return;
    const last = rowAt(v.t, t_s);
    const first = Math.max(rowAt(v.t, t_s - trail_s) + 1, last + 1 - trails.flown.capacity);
    const cols = (p: string) => [v.col(`${p}.x`), v.col(`${p}.y`), v.col(`${p}.z`)];
    const pairs: [PathBuffer, (Float64Array | null)[]][] = [
      [trails.flown, cols('p_W')],
      [trails.reference, cols('p_a_W')],
      [trails.desired, cols('p_d_W')],
    ];
    for (const [buf, [x, y, z]] of pairs) {
      if (!x || !y || !z) continue;
      for (let i = first; i <= last; i++) buf.push(x[i], y[i], z[i]);
    }
  }

  eventsUntil(t_s: number, max = 50): WorldEvent[] {
    let hi = 0;
    while (hi < this.events.length && this.events[hi].t_s <= t_s) hi++;
    return this.events.slice(Math.max(0, hi - max), hi);
  }
}

// Ring and rotors of a vehicle from scenario.json (scenario_to_json: vehicles[i].params is
// a full vehicle-params JSON), else the paper's ring with the CSV's sensor count.
export function describeVehicle(scenario: unknown, name: string, n_sensors: number): VehicleDescription {
  const list = (scenario as { vehicles?: unknown[] } | null)?.vehicles;
  const entry = Array.isArray(list)
    ? (list.find((v) => (v as { name?: string })?.name === name) as { params?: Record<string, unknown> } | undefined)
    : undefined;
  const params = entry?.params ?? {};
  const ringJ = params.ring as { radius_m?: number; tube_radius_m?: number; sensors?: unknown[] } | undefined;
  const rotorsJ = params.rotors as { layout?: string; arm_length_m?: number } | undefined;
  let ring: RingDescription = paperRing(n_sensors > 0 ? n_sensors : 8, num(ringJ?.radius_m, 0.34), num(ringJ?.tube_radius_m, 0.01));
  if (Array.isArray(ringJ?.sensors) && ringJ!.sensors.length > 0) {
    const sensors = ringJ!.sensors
      .map((s, i) => {
        const o = s as { position_B_m?: unknown; normal_B?: unknown; kind?: string; activation_N?: number; bits?: number };
        if (!isNum3(o.position_B_m) || !isNum3(o.normal_B)) return null;
        return {
          number: i + 1,
          position_B_m: o.position_B_m as Vec3,
          normal_B: o.normal_B as Vec3,
          kind: o.kind === 'force_sensor' ? ('force_sensor' as const) : ('push_button' as const),
          activation_N: num(o.activation_N, 0.5),
          bits: num(o.bits, 1),
        };
      })
      .filter((s): s is NonNullable<typeof s> => s !== null);
    if (sensors.length === ringJ!.sensors.length) ring = { radius_m: ring.radius_m, tube_radius_m: ring.tube_radius_m, sensors };
  }
  const arm = num(rotorsJ?.arm_length_m, num(params.arm_length_m as number | undefined, 0.25));
  const rotors: RotorDescription[] = rotorLayout(rotorsJ?.layout ?? 'x', arm);
  return { name, mass_kg: num(params.mass_kg as number | undefined, 1.6), arm_length_m: arm, control_rate_Hz: num(params.control_rate_Hz as number | undefined, 500), rotors, ring };
}

function num(v: number | undefined, fallback: number): number {
  return typeof v === 'number' && Number.isFinite(v) ? v : fallback;
}
function isNum3(v: unknown): boolean {
  return Array.isArray(v) && v.length === 3 && v.every((x) => typeof x === 'number' && Number.isFinite(x));
}

function parseAvatars(text: string | undefined, warnings: string[]): ReplayAvatar[] {
  if (text === undefined) return [];
  let csv;
  try {
    csv = parseRecordCsv(text, 'avatars.csv');
  } catch (e) {
    warnings.push((e as Error).message);
    return [];
  }
  const h = new Map(csv.header.map((x, i) => [x, i]));
  const need = ['t_s', 'avatar', 'hand_x', 'hand_y', 'hand_z'];
  const missing = need.filter((k) => !h.has(k));
  if (missing.length) {
    warnings.push(`avatars.csv: missing column(s) ${missing.join(', ')}`);
    return [];
  }
  const by = new Map<string, string[][]>();
  for (const r of csv.records) {
    const n = r[h.get('avatar')!];
    if (!by.has(n)) by.set(n, []);
    by.get(n)!.push(r);
  }
  const out: ReplayAvatar[] = [];
  for (const [name, rows] of by) {
    const t = Float64Array.from(rows, (r) => Number(r[h.get('t_s')!]));
    const hand = new Float64Array(3 * rows.length);
    rows.forEach((r, i) => {
      hand[3 * i] = Number(r[h.get('hand_x')!]);
      hand[3 * i + 1] = Number(r[h.get('hand_y')!]);
      hand[3 * i + 2] = Number(r[h.get('hand_z')!]);
    });
    const ic = h.get('in_contact');
    const ac = h.get('action');
    out.push({
      name,
      t,
      hand,
      in_contact: Uint8Array.from(rows, (r) => (ic !== undefined && r[ic] === '1' ? 1 : 0)),
      action: rows.map((r) => (ac !== undefined ? r[ac] : '')),
    });
  }
  return out;
}

// events.jsonl: one object per line, {"t_s", "step", "kind", ...}; shown like live events
// (kind => type).
function parseEvents(text: string | undefined, warnings: string[]): WorldEvent[] {
  if (text === undefined) return [];
  const out: WorldEvent[] = [];
  let bad = 0;
  for (const line of text.split('\n')) {
    if (line.trim() === '') continue;
    try {
      const o = JSON.parse(line) as Record<string, unknown>;
      const type = typeof o.type === 'string' ? o.type : typeof o.kind === 'string' ? o.kind : null;
      if (type === null || typeof o.t_s !== 'number') {
        bad++;
        continue;
      }
      out.push({ ...o, type, t_s: o.t_s } as WorldEvent);
    } catch {
      bad++;
    }
  }
  if (bad) warnings.push(`events.jsonl: skipped ${bad} malformed line(s)`);
  out.sort((a, b) => a.t_s - b.t_s);
  return out;
}
