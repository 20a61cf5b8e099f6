// Replay of a run directory (engine/run_recorder.hpp format) and the CSV parser.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { describe, expect, it } from 'vitest';
import { parseNumericCsv } from '../../src/state/csv';
import { COL, PLOT_COLUMNS } from '../../src/state/plot_rows';
import { ReplayError, ReplayRun, rowAt } from '../../src/state/replay';
import { PathBuffer, SeriesBuffer } from '../../src/state/ring_buffer';

// The columns the replay reads, named as in engine/telemetry_signals.cpp (8 sensors).
const xyz = (n: string) => [`${n}.x`, `${n}.y`, `${n}.z`];
const HEADER = [
  't_s', ...xyz('p_W'), 'roll_deg', 'pitch_deg', 'yaw_deg', 'meas.yaw_deg',
  ...Array.from({ length: 8 }, (_, i) => `button.s${i + 1}`),
  ...xyz('F_int_H'), ...xyz('F_dis_H'), ...xyz('F_ext_true_H'), ...xyz('F_int_true_H'), ...xyz('F_dis_true_H'),
  ...xyz('p_a_W'), ...xyz('v_a_W'), ...xyz('a_a_W'), ...xyz('p_d_W'), ...xyz('err_p_a'), ...xyz('tau_dis_B'),
  'rotor.1', 'rotor.2', 'rotor.3', 'rotor.4', 'contacts',
];

function csvRow(t: number, o: Partial<Record<string, number>>): string {
  return HEADER.map((h) => (h === 't_s' ? t : (o[h] ?? 0))).join(',');
}

function run(): Map<string, string> {
  const rows: string[] = [HEADER.join(',')];
  for (let k = 0; k <= 100; k++) {
    const t = k * 0.01;
    rows.push(
      csvRow(t, {
        'p_W.x': t, 'p_W.z': 1, yaw_deg: 90, 'meas.yaw_deg': 90,
        'button.s3': t >= 0.5 ? 1 : 0,
        'F_int_H.x': t >= 0.5 ? 2 : 0, 'F_ext_true_H.y': 1,
        'p_a_W.x': t * 0.5, 'p_d_W.z': 1, 'rotor.1': 500, 'rotor.2': 500, 'rotor.3': 500, 'rotor.4': 500,
        contacts: t >= 0.5 ? 1 : 0,
      }),
    );
  }
  rows.push('1.01,0.5,0'); // cut short: the run stopped while writing
  const scenario = {
    name: 'demo',
    vehicles: [
      {
        name: 'alpha',
        params: {
          mass_kg: 1.6,
          rotors: { layout: 'plus', arm_length_m: 0.3 },
          ring: {
            radius_m: 0.4,
            tube_radius_m: 0.02,
            sensors: Array.from({ length: 8 }, (_, i) => ({
              position_B_m: [0.4 * Math.cos((i * Math.PI) / 4), 0.4 * Math.sin((i * Math.PI) / 4), 0],
              normal_B: [-Math.cos((i * Math.PI) / 4), -Math.sin((i * Math.PI) / 4), 0],
              kind: 'push_button',
            })),
          },
        },
      },
    ],
  };
  return new Map([
    ['telemetry_alpha.csv', rows.join('\n') + '\n'],
    ['avatars.csv', 't_s,avatar,hand_x,hand_y,hand_z,target_x,target_y,target_z,phase,in_contact,F_x,F_y,F_z,action\n0,hand,1,0,1,0,0,0,idle,0,0,0,0,none\n0.5,hand,0.4,0,1,0,0,0,press,1,-2,0,0,push_angle\n'],
    ['events.jsonl', '{"t_s":0.5,"step":500,"kind":"button","vehicle":"alpha","sensor":3,"active":true,"level":1}\nnot json\n{"t_s":0.2,"step":200,"kind":"action_started","avatar":"hand","action":"push_angle"}\n'],
    ['scenario.json', JSON.stringify(scenario)],
    ['summary.json', '{"ok": true}'],
  ]);
}

describe('ReplayRun', () => {
  it('reads a run directory: vehicles, geometry from scenario.json, events, avatars, warnings', () => {
    const r = ReplayRun.fromFiles(run(), 'demo');
    expect(r.vehicles.map((v) => v.name)).toEqual(['alpha']);
    expect(r.vehicles[0].rows).toBe(101);
    expect(r.t0).toBe(0);
    expect(r.t1).toBeCloseTo(1, 12);
    const d = r.vehicles[0].description;
    expect(d.ring.radius_m).toBe(0.4);
    expect(d.ring.sensors).toHaveLength(8);
    expect(d.ring.sensors[2].position_B_m[1]).toBeCloseTo(0.4, 12);
    expect(d.rotors[1].position_B_m[1]).toBeCloseTo(0.3, 12); // plus layout
    expect(r.events.map((e) => e.type)).toEqual(['action_started', 'button']); // sorted by time, kind => type
    expect(r.warnings.join('\n')).toMatch(/telemetry_alpha.csv: skipped 1 malformed row/);
    expect(r.warnings.join('\n')).toMatch(/events.jsonl: skipped 1 malformed line/);
    expect(r.summary).toEqual({ ok: true });
  });

  it('gives the state at t (last row at or before t) in W', () => {
    const r = ReplayRun.fromFiles(run());
    const before = r.visualsAt(0.499)[0];
    expect(before.buttons[2]).toBe(false);
    expect(before.F_int_W_N![0]).toBeCloseTo(0, 12);
    const v = r.visualsAt(0.505)[0];
    expect(v.p_W_m[0]).toBeCloseTo(0.5, 12);
    expect(v.buttons[2]).toBe(true);
    expect(v.in_contact).toBe(true);
    // ψ = 90°: x_H = y_W, y_H = −x_W
    expect(v.F_int_W_N![0]).toBeCloseTo(0, 12);
    expect(v.F_int_W_N![1]).toBeCloseTo(2, 12);
    expect(v.F_ext_true_W_N![0]).toBeCloseTo(-1, 12);
    expect(v.q_WB_wxyz[0]).toBeCloseTo(Math.SQRT1_2, 12);
    expect(v.q_WB_wxyz[3]).toBeCloseTo(Math.SQRT1_2, 12);
    expect(r.visualsAt(-1)).toEqual([]);
    const a = r.avatarsAt(0.6)[0];
    expect(a).toMatchObject({ name: 'hand', in_contact: true, action: 'push_angle' });
    expect(r.eventsUntil(0.3).map((e) => e.type)).toEqual(['action_started']);
  });

  it('fills plot rows and trails for a window ending at t', () => {
    const r = ReplayRun.fromFiles(run());
    const s = new SeriesBuffer(PLOT_COLUMNS, 1000);
    r.fillSeries('alpha', 0.8, 0.2, s);
    const t = s.ordered(0);
    expect(t[0]).toBeCloseTo(0.61, 9); // rows strictly after t − window
    expect(t[t.length - 1]).toBeCloseTo(0.8, 9);
    expect(s.ordered(COL['F_int_H.x'])[t.length - 1]).toBe(2);
    expect(s.ordered(COL['button.s3'])[0]).toBe(1);
    expect(Number.isNaN(s.ordered(COL['button.s9'])[0])).toBe(true);
    const trails = { flown: new PathBuffer(500, 0), reference: new PathBuffer(500, 0), desired: new PathBuffer(500, 0) };
    r.fillTrails('alpha', 1, 10, trails);
    expect(trails.flown.length).toBe(101);
  });

  it('names what is missing when the directory is not a run', () => {
    expect(() => ReplayRun.fromFiles(new Map([['notes.txt', 'x']]), 'mydir')).toThrow(ReplayError);
    expect(() => ReplayRun.fromFiles(new Map([['notes.txt', 'x']]), 'mydir')).toThrow(/mydir: no telemetry_<vehicle>.csv .*found: notes.txt/);
  });

  it('rowAt is a binary search for the last row at or before t', () => {
    const t = Float64Array.from([0, 0.1, 0.2, 0.3]);
    expect([rowAt(t, -0.1), rowAt(t, 0), rowAt(t, 0.15), rowAt(t, 0.3), rowAt(t, 9)]).toEqual([-1, 0, 1, 3, 3]);
  });
});

describe('CSV', () => {
  it('parses numbers, keeps NaN cells, skips malformed rows with their line numbers', () => {
    const c = parseNumericCsv('t_s,a,b\n0,1,2\n0.1,nan,3\n0.2,x,4\n0.3,5\n', 'f.csv');
    expect(c.rows).toBe(2);
    expect(Number.isNaN(c.columns[1][1])).toBe(true);
    expect(c.skipped).toEqual([4, 5]);
    expect(() => parseNumericCsv('', 'f.csv')).toThrow(/f.csv: empty/);
  });
});

describe('the replay reads the recorder’s real column names', () => {
  it('every column used is a signal of engine/telemetry_signals.cpp', () => {
    const src = readFileSync(fileURLToPath(new URL('../../../engine/telemetry_signals.cpp', import.meta.url)), 'utf8');
    const names = new Set([...src.matchAll(/t\.(?:vec|scalar)\("([^"]+)"/g)].map((m) => m[1]));
    const used = new Set<string>();
    for (const h of [...HEADER, ...PLOT_COLUMNS]) {
      if (h === 't') continue;
      used.add(h.replace(/\.(x|y|z)$/, '').replace(/^button\.s\d+$/, 'button.s').replace(/^rotor\.\d$/, 'rotor.'));
    }
    const missing = [...used].filter((u) => !names.has(u) && !src.includes(`"${u}" + std::to_string`));
    expect(missing).toEqual([]);
  });
});
