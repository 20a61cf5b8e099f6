// Every request the page builds is valid against the server's JSON Schema of its op
// (server/schema/<op>.json), and the schemas do reject what the server would refuse.
import { describe, expect, it } from 'vitest';
import * as cmd from '../../src/protocol/commands';
import { patchFor, TUNABLES } from '../../src/state/tunables';
import { schemaErrors } from './fakes';

const valid = (m: { op: string; [k: string]: unknown }) => schemaErrors(m.op, { ...m, id: 'c1' });

describe('request builders match the server schemas', () => {
  const cases: [string, { op: string }][] = [
    ['push at an angle', cmd.push('alpha', 0.3, 2, 1.5)],
    ['push at a sensor', cmd.pushSensor('alpha', 3, 2, 1)],
    ['impact', cmd.impact('alpha', -1.2, 0.8)],
    ['release', cmd.release('hand')],
    ['retreat', cmd.retreat('hand')],
    ['clear one vehicle', cmd.clearDisturbances('alpha')],
    ['clear all', cmd.clearDisturbances()],
    ['get_params', cmd.getParams('alpha')],
    ['hover', cmd.hover('alpha', [1, 2, 1.5])],
    ['hover clamps z to the ground', cmd.hover('alpha', [1, 2, -0.2])],
    ['circle', cmd.circle('alpha', [0, 0, 1.2], 1.5, 0.3, true)],
    ['land', cmd.land('alpha')],
    ['wind on', cmd.wind(true, 3, 45)],
    ['wind off', cmd.wind(false, 3)],
    ['pause', cmd.world('pause')],
    ['resume', cmd.world('resume')],
    ['reset', cmd.world('reset')],
    ['step', cmd.world('step', 10)],
    ['speed', cmd.world('speed', 0.5)],
    ['load', cmd.world('load', 'paper-phui-sec9-1.json')],
    ['record start', cmd.record(true, 'demo')],
    ['record stop', cmd.record(false)],
  ];
  for (const [name, m] of cases) it(name, () => expect(valid(m)).toBeNull());

  for (const t of TUNABLES) {
    const value = t.kind === 'number' ? (t.min + t.max) / 2 : t.kind === 'choice' ? t.choices[1] : false;
    it(`set_params ${t.key}`, () => expect(valid(cmd.setParams('alpha', patchFor(t.key, value)))).toBeNull());
  }

  it('the schemas are really checked (what the server refuses fails validation)', () => {
    expect(valid({ ...cmd.push('alpha', 0, 2, 1), force_N: 0 } as { op: string })).toMatch(/force_N/);
    expect(valid({ op: 'push', vehicle: 'alpha', force_N: 1, duration_s: 1 })).not.toBeNull(); // no target
    expect(valid({ ...cmd.world('speed', 0.5), speed: 1000 } as { op: string })).toMatch(/speed/);
    expect(valid({ op: 'set_params', vehicle: 'alpha', params: { rotors: { layout: 'x' } } })).not.toBeNull();
    expect(valid({ ...cmd.land('alpha'), extra: 1 } as { op: string })).toMatch(/additional/);
  });

  it('wind blows along its heading with turbulence proportional to the mean', () => {
    const w = cmd.wind(true, 2, 90, 0.25) as unknown as { mean_W_mps: number[]; turbulence_mps: number };
    expect(w.mean_W_mps[0]).toBeCloseTo(0, 9);
    expect(w.mean_W_mps[1]).toBeCloseTo(2, 9);
    expect(w.turbulence_mps).toBeCloseTo(0.5, 9);
    const off = cmd.wind(false, 2) as unknown as { mean_W_mps: number[]; turbulence_mps: number };
    expect(off.mean_W_mps).toEqual([0, 0, 0]);
    expect(off.turbulence_mps).toBe(0);
  });
});
