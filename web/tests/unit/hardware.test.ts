// Hardware links in the page: backend and link health per vehicle from the description and
// the world frames, the hardware buttons' rules (the server's, docs/hardware.md), link
// events that go to the error log, and the hardware requests against the server schemas.
// Every fixture is checked against the server's JSON Schemas first, so the state code is
// tested on messages the server can really send.
import { describe, expect, it } from 'vitest';
import * as cmd from '../../src/protocol/commands';
import type { WorldDescription, WorldEvent } from '../../src/protocol/messages';
import { describeLinkEvent, hardwareButtons, isLinkWarning, linkSummary, vehicleBackends, type BackendStatus } from '../../src/state/hardware';
import { LiveModel } from '../../src/state/world_model';
import { DESCRIPTION, schemaErrors } from './fakes';
import { linkFrame, worldFrame } from './frames_fixtures';

// alpha has a hardware link, beta has none
function description(alphaBackend: 'sim' | 'hardware' = 'sim'): WorldDescription {
  const alpha = DESCRIPTION.vehicles[0];
  return {
    ...DESCRIPTION,
    vehicles: [
      { ...alpha, backend: alphaBackend, hardware: { link: 'udp 127.0.0.1:14550 <-> 127.0.0.1:40000', pose_source: 'mocap udp 127.0.0.1:14560', setpoints: 'attitude', autopilot: 'px4' } },
      { ...alpha, name: 'beta', backend: 'sim' },
    ],
  } as unknown as WorldDescription;
}

function status(o: { backend?: 'sim' | 'hardware'; link?: Parameters<typeof linkFrame>[0] | null }): BackendStatus {
  const backend = o.backend ?? 'sim';
  const d = description(backend);
  const w = worldFrame({
    t_s: 1,
    vehicles: [
      { name: 'alpha', p: [0, 0, 1], backend, ...(o.link === null ? {} : { link: linkFrame(o.link ?? {}) }) },
      { name: 'beta', p: [0, 2, 1] },
    ],
  });
  expect(schemaErrors('world_description', d)).toBeNull();
  expect(schemaErrors('world_frame', w)).toBeNull();
  return vehicleBackends(d, w)[0];
}

describe('backend and link health per vehicle', () => {
  it('reads the backend from the description and the link from the world frame', () => {
    const d = description('hardware');
    const w = worldFrame({
      t_s: 3,
      vehicles: [
        { name: 'alpha', p: [0, 0, 1], backend: 'hardware', link: linkFrame({ armed: true, offboard: true, heartbeat_age_s: 0.25, pose_age_s: 0.008 }) },
        { name: 'beta', p: [0, 2, 1] },
      ],
    });
    expect(schemaErrors('world_description', d)).toBeNull();
    expect(schemaErrors('world_frame', w)).toBeNull();
    const [a, b] = vehicleBackends(d, w);
    expect(a).toMatchObject({ name: 'alpha', backend: 'hardware', hasLink: true, healthy: true });
    expect(a.text).toBe('alpha: hardware · ok · hb 250 ms · pose 8 ms · armed · offboard');
    expect(b).toMatchObject({ name: 'beta', backend: 'sim', hasLink: false, link: null, healthy: null });
    expect(b.text).toBe('beta: sim');
  });

  it('an unhealthy link says why; a silent one how long; failsafes and masks are named', () => {
    expect(linkSummary(linkFrame({ healthy: false, reason: 'no pose for 0.5 s' }))).toMatch(/^✗ no pose for 0\.5 s · /);
    expect(linkSummary(linkFrame({ connected: false, healthy: false, reason: 'link silent', link_age_s: 2.5 }))).toBe('✗ link silent · silent 2.5 s');
    expect(linkSummary(linkFrame({ connected: false, healthy: false, reason: 'x', link_age_s: 1e9 }))).toContain('silent never');
    expect(linkSummary(linkFrame({ failsafe: 'hold', button_mask: 0b100 }))).toContain('HOLD · masked 0x4');
    const s = status({ link: { healthy: false, reason: 'no HEARTBEAT' } });
    expect(s.healthy).toBe(false);
    expect(s.text).toMatch(/^alpha: sim · ✗ · hb /); // the status bar: short, the reason in the panel
    expect(linkSummary(s.link!)).toMatch(/^✗ no HEARTBEAT · /);
  });

  it('before the first world frame a linked vehicle shows that its status is pending; replay shows replay', () => {
    const [a] = vehicleBackends(description(), null);
    expect(a).toMatchObject({ hasLink: true, link: null, healthy: null, text: 'alpha: sim · link …' });
    const r = vehicleBackends(description('hardware'), null, true);
    expect(r.map((x) => [x.backend, x.hasLink])).toEqual([['replay', false], ['replay', false]]);
  });

  it('recorded descriptions without backend are sim', () => {
    const old = { vehicles: [{ ...DESCRIPTION.vehicles[0], backend: undefined }] } as unknown as WorldDescription;
    expect(vehicleBackends(old, null)[0].backend).toBe('sim');
  });
});

describe('hardware buttons follow the server rules', () => {
  const enabled = (s: BackendStatus, control = true) =>
    Object.entries(hardwareButtons(s, control))
      .filter(([k, v]) => k !== 'why' && v === true)
      .map(([k]) => k)
      .sort();

  it('on sim with a healthy link: switch to hardware (arm and land need hardware); kill always', () => {
    expect(enabled(status({}))).toEqual(['disarm', 'kill', 'toHardware']);
  });
  it('on sim with an unhealthy link: no switch, and the reason', () => {
    const s = status({ link: { healthy: false, connected: false, reason: 'no frames for 3.0 s' } });
    expect(enabled(s)).toEqual(['kill']);
    expect(hardwareButtons(s, true).why).toBe('link not healthy: no frames for 3.0 s');
  });
  it('on hardware, disarmed: arm, land, back to sim', () => {
    expect(enabled(status({ backend: 'hardware' }))).toEqual(['arm', 'disarm', 'kill', 'land', 'toSim']);
  });
  it('on hardware, armed: no switch back (land or kill first), no second arm', () => {
    const s = status({ backend: 'hardware', link: { armed: true, offboard: true } });
    expect(enabled(s)).toEqual(['disarm', 'kill', 'land']);
    expect(hardwareButtons(s, true).why).toMatch(/land \(or kill\) before switching/);
  });
  it('landing: no second land, no arm', () => {
    expect(enabled(status({ backend: 'hardware', link: { armed: true, failsafe: 'land' } }))).toEqual(['disarm', 'kill']);
  });
  it('killed: back to sim is allowed, arming is not', () => {
    const s = status({ backend: 'hardware', link: { armed: true, failsafe: 'killed' } });
    expect(enabled(s)).toEqual(['disarm', 'kill', 'toSim']);
    expect(hardwareButtons(s, true).why).toMatch(/^killed/);
  });
  it('no token, no link, no status yet', () => {
    expect(enabled(status({}), false)).toEqual([]);
    expect(hardwareButtons(status({}), false).why).toBe('read-only viewer');
    const beta = vehicleBackends(description(), null)[1];
    expect(enabled(beta)).toEqual([]);
    expect(enabled(status({ link: null }))).toEqual(['kill']);
  });
});

describe('link events', () => {
  const ev = (o: Partial<WorldEvent>): WorldEvent => ({ type: 'link', t_s: 4.2, vehicle: 'alpha', link_t_s: 12.5, ...o }) as WorldEvent;

  it('failsafes and refusals are warnings; arming, ACKs and an operator land are news', () => {
    for (const kind of ['link_lost', 'pose_lost', 'hold_entered', 'killed', 'request_refused', 'command_rejected', 'button_masked'])
      expect(isLinkWarning(ev({ kind })), kind).toBe(true);
    for (const kind of ['link_up', 'vehicle_armed', 'command_sent', 'command_accepted', 'backend_switched', 'mode_changed'])
      expect(isLinkWarning(ev({ kind })), kind).toBe(false);
    expect(isLinkWarning(ev({ kind: 'land_entered', detail: 'operator' }))).toBe(false);
    expect(isLinkWarning(ev({ kind: 'land_entered', detail: 'pose lost' }))).toBe(true);
    expect(isLinkWarning({ type: 'failsafe', t_s: 1, kind: 'link_lost' } as WorldEvent)).toBe(false);
  });

  it('are valid events and land in the model: warnings in the error log, all in the event log', () => {
    const events = [
      ev({ kind: 'backend_switched', detail: 'sim -> hardware', backend: 'hardware' }),
      ev({ kind: 'command_rejected', command: 400, command_name: 'component_arm_disarm', result: 2 }),
      ev({ kind: 'vehicle_armed' }),
      ev({ kind: 'link_lost' }),
    ];
    for (const e of events) expect(schemaErrors('event', e)).toBeNull();
    expect(schemaErrors('events', { op: 'events', events, dropped: 0 })).toBeNull();
    const m = new LiveModel();
    m.applyEvents(events);
    expect(m.events.total).toBe(4);
    expect(m.errors.list().map((e) => [e.source, e.code, e.message])).toEqual([
      ['link', 'command_rejected', 'alpha command_rejected component_arm_disarm (result 2)'],
      ['link', 'link_lost', 'alpha link_lost'],
    ]);
    expect(describeLinkEvent(ev({ kind: 'request_refused', detail: 'arm: killed' }))).toBe('alpha request_refused: arm: killed');
    expect(describeLinkEvent(ev({ kind: 'button_masked', sensor: 3 }))).toBe('alpha button_masked s3');
  });
});

describe('hardware requests match the server schemas', () => {
  const valid = (m: { op: string; [k: string]: unknown }) => schemaErrors(m.op, { ...m, id: 7 });
  it('backend, arm, disarm, land, kill', () => {
    expect(valid(cmd.backend('alpha', 'hardware'))).toBeNull();
    expect(valid(cmd.backend('alpha', 'sim'))).toBeNull();
    for (const op of ['arm', 'disarm', 'land', 'kill'] as const) expect(valid(cmd.hardware(op, 'alpha'))).toBeNull();
    expect(cmd.HARDWARE_OPS).toEqual(['backend', 'arm', 'disarm', 'land', 'kill']);
  });
  it('and the schemas refuse what the server refuses', () => {
    expect(valid({ op: 'backend', vehicle: 'alpha', to: 'mars' })).toMatch(/to/);
    expect(valid({ op: 'backend', vehicle: 'alpha' })).toMatch(/to/);
    expect(valid({ op: 'arm', vehicle: 'alpha', to: 'hardware' })).toMatch(/additional/);
    expect(valid({ op: 'kill' })).toMatch(/vehicle/);
  });
});
