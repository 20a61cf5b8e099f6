// State handling: frame conversions, plot rows, the live model, ring geometry, tunables.
import { describe, expect, it } from 'vitest';
import type { Vec3 } from '../../src/protocol/messages';
import { headingToWorld, quatFromRpy, rotate, rotateInverse, worldToHeading, yawOf } from '../../src/state/frames';
import { COL, PLOT_COLUMNS, rowFromVehicleFrame } from '../../src/state/plot_rows';
import { angleDiff, angleOfBodyPoint, nearestSensor, paperRing, rotorLayout } from '../../src/state/ring_geometry';
import { patchFor, valueIn } from '../../src/state/tunables';
import { LiveModel } from '../../src/state/world_model';
import { DESCRIPTION, schemaErrors } from './fakes';
import { vehicleFrame, worldFrame, yawQuat } from './frames_fixtures';

const close3 = (a: Vec3, b: Vec3, eps = 1e-12) => a.forEach((x, i) => expect(x).toBeCloseTo(b[i], -Math.log10(eps)));

describe('frames', () => {
  it('a yaw of +90° turns x_B into y_W (NWU, counter-clockwise seen from above)', () => {
    const q = yawQuat(Math.PI / 2);
    close3(rotate(q, [1, 0, 0]), [0, 1, 0]);
    close3(rotateInverse(q, [0, 1, 0]), [1, 0, 0]);
    expect(yawOf(q)).toBeCloseTo(Math.PI / 2, 12);
  });

  it('quatFromRpy is R_z(ψ) R_y(θ) R_x(φ) (paper eq. 2)', () => {
    const [r, p, y] = [0.3, -0.2, 1.1];
    const q = quatFromRpy(r, p, y);
    const v: Vec3 = [0.4, -0.7, 0.25];
    // apply x, then y, then z rotations one after another
    const qx: [number, number, number, number] = [Math.cos(r / 2), Math.sin(r / 2), 0, 0];
    const qy: [number, number, number, number] = [Math.cos(p / 2), 0, Math.sin(p / 2), 0];
    const expected = rotate(yawQuat(y), rotate(qy, rotate(qx, v)));
    close3(rotate(q, v), expected);
    expect(Math.hypot(...q)).toBeCloseTo(1, 12);
    expect(yawOf(q)).toBeCloseTo(y, 12);
  });

  it('heading frame: W → H → W is the identity, H is W turned by the yaw only', () => {
    const v: Vec3 = [1, 2, 3];
    close3(headingToWorld(0.7, worldToHeading(0.7, v)), v);
    close3(worldToHeading(Math.PI / 2, [1, 0, 5]), [0, -1, 5]);
  });
});

describe('plot rows (same frames as the run CSV)', () => {
  it('a frame is valid against the server schema, and maps forces to H with the yaw', () => {
    const f = vehicleFrame({
      t_s: 2.5,
      yaw: Math.PI / 2,
      F_int_hat_H: [1.5, 0, 0],
      F_int_true_W: [0, 2, 0], // along y_W = x_H at ψ = 90°
      F_dis_hat_W: [1, 0, 0], // along x_W = −y_H
      F_dis_true_W: [0, 0, -3],
      p_W_m: [1, 1, 1],
      p_a_W_m: [0.8, 1.1, 1],
      buttons: [false, true, false, false, false, false, false, false],
    });
    expect(schemaErrors('vehicle_frame', f)).toBeNull();
    const row = new Float64Array(PLOT_COLUMNS.length);
    rowFromVehicleFrame(f, row);
    expect(row[0]).toBe(2.5);
    const v = (name: string): Vec3 => [row[COL[`${name}.x`]], row[COL[`${name}.y`]], row[COL[`${name}.z`]]];
    close3(v('F_int_H'), [1.5, 0, 0]);
    close3(v('F_int_true_H'), [2, 0, 0]);
    close3(v('F_dis_H'), [0, -1, 0]);
    close3(v('F_dis_true_H'), [0, 0, -3]);
    close3(v('err_p_a'), [0.2, -0.1, 0]);
    close3(v('v_a_W'), [0.1, 0.2, 0.3]);
    close3(v('a_a_W'), [1, 2, 3]);
    close3(v('tau_dis_B'), [0.01, 0.02, 0.03]);
    expect(row[COL['button.s1']]).toBe(0);
    expect(row[COL['button.s2']]).toBe(1);
    expect(row[COL['button.s9']]).toBeNaN(); // the vehicle has 8 sensors
  });

  it('force sensors plot their level', () => {
    const f = vehicleFrame({ t_s: 0, buttons: [true, true], levels: [0, 5] });
    const row = new Float64Array(PLOT_COLUMNS.length);
    rowFromVehicleFrame(f, row);
    expect([row[COL['button.s1']], row[COL['button.s2']]]).toEqual([1, 5]);
  });
});

describe('LiveModel', () => {
  it('selects the first vehicle, keeps trails and plot rows, and bounds them', () => {
    const m = new LiveModel({ series_capacity: 50, path_capacity: 20 });
    m.setDescription(DESCRIPTION as never);
    expect(m.selected).toBe('alpha');
    for (let k = 0; k < 200; k++) {
      const w = worldFrame({ t_s: k * 0.02, vehicles: [{ name: 'alpha', p: [k * 0.01, 0, 1] }] });
      if (k === 0) expect(schemaErrors('world_frame', w)).toBeNull();
      expect(m.applyWorld(w)).toBe(true);
      expect(m.applyVehicle(vehicleFrame({ t_s: k * 0.02, p_d_W_m: [k * 0.01, 0, 1] }))).toBe(true);
    }
    expect(m.seriesOf('alpha').length).toBe(50);
    expect(m.trailsOf('alpha').flown.length).toBe(20);
    expect(m.trailsOf('alpha').desired.length).toBe(20);
    expect(m.status?.t_s).toBeCloseTo(199 * 0.02, 12);
    const vis = m.visuals();
    expect(vis).toHaveLength(1);
    expect(vis[0].p_d_W_m).toEqual([1.99, 0, 1]);
    expect(vis[0].F_ext_true_W_N).toEqual([0, 0, 0]);
    // the listed avatar has a body; the server's operator hand (not listed) is a hand only
    const w = worldFrame({ t_s: 5, vehicles: [{ name: 'alpha', p: [0, 0, 1] }] });
    w.avatars.push({ ...w.avatars[0], name: 'op-alpha' });
    m.applyWorld(w);
    expect(m.avatarVisuals().map((a) => [a.name, a.body_p_W_m !== null])).toEqual([
      ['hand', true],
      ['op-alpha', false],
    ]);
  });

  it('an hour of telemetry at 50 Hz (and events) leaves every buffer at its fixed size', () => {
    const m = new LiveModel({ series_capacity: 3000, path_capacity: 1500, event_capacity: 300, error_capacity: 100 });
    m.setDescription(DESCRIPTION as never);
    const w = worldFrame({ t_s: 0, vehicles: [{ name: 'alpha', p: [0, 0, 1] }] });
    const f = vehicleFrame({ t_s: 0 });
    const s = m.seriesOf('alpha');
    const bytes = s.bytes;
    for (let k = 0; k < 3600 * 50; k++) {
      const t = k / 50;
      w.t_s = f.t_s = t;
      w.vehicles[0].p_W_m = [Math.cos(t), Math.sin(t), 1]; // a circle: every point is new
      w.vehicles[0].p_a_W_m = [Math.cos(t), Math.sin(t), 1.1];
      m.applyWorld(w);
      m.applyVehicle(f);
      if (k % 50 === 0) m.applyEvents([{ type: 'button', t_s: t, vehicle: 'alpha', sensor: 1, active: k % 100 === 0 }, { type: 'error', t_s: t, message: 'x' }]);
    }
    expect(m.seriesOf('alpha')).toBe(s);
    expect(s.length).toBe(3000);
    expect(s.bytes).toBe(bytes);
    expect(s.lastTime()).toBeCloseTo(3600 - 0.02, 9);
    const tr = m.trailsOf('alpha');
    expect([tr.flown.length, tr.reference.length, tr.desired.length]).toEqual([1500, 1500, 1]);
    expect(m.events.length).toBe(300);
    expect(m.events.total).toBe(3600 * 2);
    expect(m.errors.length).toBe(100);
    expect(m.series.size).toBe(1);
    expect(m.trails.size).toBe(1);
  });

  it('a new epoch (reset) clears the history', () => {
    const m = new LiveModel();
    m.setDescription(DESCRIPTION as never);
    m.applyWorld(worldFrame({ t_s: 5, epoch: 0, vehicles: [{ name: 'alpha', p: [0, 0, 1] }] }));
    m.applyVehicle(vehicleFrame({ t_s: 5 }));
    m.applyWorld(worldFrame({ t_s: 0, epoch: 1, vehicles: [{ name: 'alpha', p: [3, 0, 1] }] }));
    expect(m.seriesOf('alpha').length).toBe(0);
    expect(m.trailsOf('alpha').flown.length).toBe(1);
  });

  it('ignores malformed frames instead of drawing NaN', () => {
    const m = new LiveModel();
    m.setDescription(DESCRIPTION as never);
    expect(m.applyWorld({ t_s: NaN } as never)).toBe(false);
    const w = worldFrame({ t_s: 1, vehicles: [{ name: 'alpha', p: [NaN, 0, 1] }, { name: 'beta', p: [0, 0, 1] }] });
    expect(m.applyWorld(w)).toBe(true);
    expect(m.world?.vehicles.map((v) => v.name)).toEqual(['beta']);
    const bad = vehicleFrame({ t_s: 1 });
    (bad.stack as unknown as Record<string, unknown>).F_int_W_N = [1, 2];
    expect(m.applyVehicle(bad)).toBe(false);
    expect(m.rejectedFrames).toBe(2);
  });

  it('turns failure events into error entries and drops vehicles that vanished', () => {
    const m = new LiveModel();
    m.setDescription(DESCRIPTION as never);
    m.applyEvents([
      { type: 'button', t_s: 1, vehicle: 'alpha', sensor: 2, active: true },
      { type: 'command_failed', t_s: 2, op: 'push', error: { code: 'failed', message: 'push: vehicle "alpha" is gone' } },
      { type: 'failsafe', t_s: 3, vehicle: 'alpha', message: 'tilt limit' },
    ], 4);
    expect(m.events.length).toBe(3);
    expect(m.errors.list().map((e) => [e.source, e.code])).toEqual([
      ['push', 'failed'],
      ['event:failsafe', 'failsafe'],
      ['events', 'dropped'],
    ]);
    m.applyVehicle(vehicleFrame({ t_s: 1 }));
    m.setDescription({ ...DESCRIPTION, vehicles: [] } as never);
    expect(m.selected).toBeNull();
    expect(m.series.size).toBe(0);
    expect(m.select('alpha')).toBe(false);
  });
});

describe('ring geometry', () => {
  const ring = paperRing(8, 0.34);
  it('the paper ring: s_i at R_z(π(i−1)/4)·L·e1 with inward normals', () => {
    close3(ring.sensors[2].position_B_m, [0, 0.34, 0]);
    close3(ring.sensors[2].normal_B, [-0, -1, 0]);
    close3(ring.sensors[4].position_B_m, [-0.34, 0, 0]);
  });
  it('maps a click angle to the nearest sensor, across ±π', () => {
    expect(nearestSensor(ring, 0.1)).toBe(1);
    expect(nearestSensor(ring, Math.PI / 4 - 0.3)).toBe(2);
    expect(nearestSensor(ring, Math.PI - 0.01)).toBe(5);
    expect(nearestSensor(ring, -Math.PI + 0.01)).toBe(5);
    expect(nearestSensor(ring, -Math.PI / 2)).toBe(7);
    expect(nearestSensor({ ...ring, sensors: [] }, 0)).toBeNull();
    expect(angleOfBodyPoint([0, -0.34, 0])).toBeCloseTo(-Math.PI / 2, 12);
    expect(angleDiff(Math.PI - 0.1, -Math.PI + 0.1)).toBeCloseTo(-0.2, 12);
  });
  it('rotor layouts', () => {
    const x = rotorLayout('x', 0.25);
    close3(x[0].position_B_m, [0.25 / Math.SQRT2, 0.25 / Math.SQRT2, 0]);
    expect(x.map((r) => r.spin)).toEqual([1, -1, 1, -1]);
    close3(rotorLayout('plus', 0.25)[1].position_B_m, [0, 0.25, 0]);
  });
});

describe('tunables', () => {
  it('builds patches in the vehicle-params format', () => {
    expect(patchFor('sigma', 0.5)).toEqual({ admittance: { sigma_Npm: 0.5 } });
    expect(patchFor('K_I', 8)).toEqual({ observer: { K_I: 8 } });
    expect(patchFor('solver', 'cgal')).toEqual({ splitter: { solver: 'cgal' } });
    expect(patchFor('feedforward', false)).toEqual({ tracker: { feedforward_force: false, feedforward_torque: false } });
    expect(() => patchFor('sigma', 'x')).toThrow(/number/);
    expect(() => patchFor('nope', 1)).toThrow(/unknown/);
  });
  it('reads current values from get_params, per-axis values as their first axis', () => {
    const params = {
      admittance: { sigma_Npm: [0.1, 0.1, 0.2], mu_kg: 1 },
      observer: { K_I: [5, 5, 5, 5, 5, 5] },
      splitter: { solver: 'fast', w: 50 },
      tracker: { feedforward_force: true, feedforward_torque: false },
    };
    expect(valueIn(params, 'sigma')).toEqual({ value: 0.1, uniform: false });
    expect(valueIn(params, 'K_I')).toEqual({ value: 5, uniform: true });
    expect(valueIn(params, 'solver')).toEqual({ value: 'fast', uniform: true });
    expect(valueIn(params, 'feedforward')).toEqual({ value: false, uniform: false });
    expect(valueIn(params, 'delta')).toBeNull();
    expect(valueIn(null, 'mu')).toBeNull();
  });
});
