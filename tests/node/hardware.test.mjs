// The hardware path with the real processes: `phui serve --hardware uav1=udp:0,mocap=0` and
// `phui emulate-vehicle` (a PX4-like vehicle over MAVLink/UDP on loopback), driven by the
// npm `ws` client over the native protocol: the link's health in the telemetry, the switch
// refused while nothing answers, switch, arm (the vehicle climbs), kill, and SIGKILL of the
// emulator → the link-loss events. Wall-clock processes: only orders and outcomes are
// asserted here (the timing windows are asserted in lockstep by
// tests/server/test_server_hardware.cpp). Every native message is validated against the
// protocol schemas (server/schema) with ajv.
// The phui binary is $PHUI_BIN (scripts/test sets it), else ../../build/phui.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, readFileSync, readdirSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import Ajv from 'ajv';
import { NativeClient } from './native_client.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));
const PHUI_BIN = process.env.PHUI_BIN || path.resolve(here, '../../build/phui');
const SCHEMA_DIR = path.resolve(here, '../../server/schema');
const TOKEN = 'hw-' + Math.random().toString(36).slice(2);

const ajv = new Ajv({ allErrors: true, strict: true, strictRequired: false });
for (const f of readdirSync(SCHEMA_DIR).filter((x) => x.endsWith('.json')))
  ajv.addSchema(JSON.parse(readFileSync(path.join(SCHEMA_DIR, f), 'utf8')));
const validator = (name) => ajv.getSchema(`https://phui.invalid/schema/${name}.json`);
const serverSchemaOf = (msg) =>
  msg.ok === false ? 'error' : msg.ok === true ? (msg.op === 'hello' ? 'hello_reply' : 'reply')
    : { telemetry: 'telemetry', events: 'events', world_changed: 'world_changed' }[msg.op];

const recorded = { server: [], client: [] };
let serve, emulator, port, mavlinkPort, mocapPort, stdout = '';

function startProcess(args, env = {}) {
  const p = spawn(PHUI_BIN, args, { env: { ...process.env, ...env }, stdio: ['ignore', 'pipe', 'pipe'] });
  p.out = '';
  p.stdout.on('data', (d) => (p.out += d.toString()));
  p.stderr.on('data', (d) => (p.out += d.toString()));
  return p;
}

before(async () => {
  assert.ok(existsSync(PHUI_BIN), `phui binary not found at ${PHUI_BIN} (build it, or set PHUI_BIN)`);
  serve = startProcess(['serve', '--port', '0', '--hardware', 'uav1=udp:0,mocap=0'], { PHUI_TOKEN: TOKEN });
  await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('phui serve did not start: ' + serve.out)), 15000);
    serve.stdout.on('data', (d) => {
      stdout += d.toString();
      const m = stdout.match(/listening on ws:\/\/127\.0\.0\.1:(\d+)/);
      const h = stdout.match(/hardware uav1: MAVLink udp 127\.0\.0\.1:(\d+) .*pose mocap udp 127\.0\.0\.1:(\d+)/);
      if (m && h) {
        clearTimeout(timer);
        [port, mavlinkPort, mocapPort] = [Number(m[1]), Number(h[1]), Number(h[2])];
        resolve();
      }
    });
    serve.on('exit', (code) => reject(new Error(`phui serve exited (${code}): ${serve.out}`)));
  });
});

after(() => {
  for (const p of [emulator, serve]) if (p && p.exitCode === null && p.signalCode === null) p.kill('SIGKILL');
});

class Native extends NativeClient {
  constructor(query = '') {
    super(`ws://127.0.0.1:${port}/${query}`, { recorded });
  }
  // a timeout alone does not tell a refusal from a hang: say what the link did meanwhile
  timeoutContext() {
    const seen = this.linkEvents().map((e) => `${e.kind}${e.command_name ? ':' + e.command_name : ''}${e.result !== undefined ? ' result ' + e.result : ''}${e.detail ? ' (' + e.detail + ')' : ''}`);
    return `; link events so far: ${seen.join(', ') || 'none'}`;
  }
  linkEvents(kind) {
    return this.messages.filter((m) => m.op === 'events').flatMap((m) => m.events)
      .filter((e) => e.type === 'link' && e.vehicle === 'uav1' && (!kind || e.kind === kind));
  }
  waitLink(kind, ms = 15000) {
    return this.wait((m) => m.op === 'events' && m.events.some((e) => e.type === 'link' && e.kind === kind), ms, `link ${kind}`);
  }
}

const uav1 = (m) => m.op === 'telemetry' && m.channel === 'world' && m.data.vehicles.find((v) => v.name === 'uav1');

test('phui serve --hardware: refused while silent, then switch, arm, climb, kill, and the link loss', async () => {
  const c = new Native(`?token=${TOKEN}`);
  await c.opened;
  const hello = await c.request({ op: 'hello' });
  const [v1, v2] = hello.world.vehicles;
  assert.equal(v1.name, 'uav1');
  assert.equal(v1.backend, 'sim');
  assert.match(v1.hardware.link, /^udp 127\.0\.0\.1:\d+/);
  assert.equal(v1.hardware.autopilot, 'px4');
  assert.equal(v2.hardware, undefined);
  assert.ok((await c.request({ op: 'subscribe', channel: 'world', rate_Hz: 20 })).ok);
  assert.ok((await c.request({ op: 'subscribe', channel: 'events' })).ok);
  assert.ok((await c.request({ op: 'subscribe', channel: 'vehicle/uav1', rate_Hz: 20 })).ok);

  // nothing answers on the link yet: the telemetry says so, the switch is refused
  const silent = await c.wait((m) => uav1(m)?.link && !uav1(m).link.connected, 10000, 'a silent link');
  assert.equal(uav1(silent).link.healthy, false);
  const refused = await c.request({ op: 'backend', vehicle: 'uav1', to: 'hardware' });
  assert.equal(refused.ok, false);
  assert.equal(refused.error.code, 'failed');
  assert.match(refused.error.message, /link_unhealthy/);
  assert.equal((await c.request({ op: 'arm', vehicle: 'uav2' })).error.code, 'not_available');

  // the emulated vehicle: landed at the origin, MAVLink and motion capture to the server
  emulator = startProcess(['emulate-vehicle', '--udp', `127.0.0.1:${mavlinkPort}`, '--mocap', `127.0.0.1:${mocapPort}`,
    '--listen', '0', '--quiet']);
  await c.wait((m) => uav1(m)?.link?.healthy, 20000, 'a healthy link');
  assert.equal((await c.request({ op: 'backend', vehicle: 'uav1', to: 'hardware' })).ok, true);
  await c.waitLink('backend_switched');
  const changed = await c.wait((m) => m.op === 'world_changed' && m.world.vehicles.some((v) => v.name === 'uav1' && v.backend === 'hardware'),
    10000, 'world_changed with uav1 on hardware');
  assert.equal(changed.world.vehicles.find((v) => v.name === 'uav1').backend, 'hardware');
  assert.equal((await c.request({ op: 'world', action: 'pause' })).error.code, 'not_available');

  // arm: offboard, then arm, then the vehicle reports armed and climbs
  assert.equal((await c.request({ op: 'arm', vehicle: 'uav1' })).ok, true);
  await c.waitLink('vehicle_armed');
  const kinds = c.linkEvents().map((e) => `${e.kind}${e.command ? ':' + e.command_name : ''}`);
  const at = (k) => kinds.indexOf(k);
  assert.ok(at('command_accepted:do_set_mode') >= 0 && at('command_accepted:do_set_mode') < at('command_sent:component_arm_disarm'), kinds.join(' '));
  assert.ok(at('command_accepted:component_arm_disarm') < at('vehicle_armed'), kinds.join(' '));
  const climbing = await c.wait((m) => m.op === 'telemetry' && m.channel === 'vehicle/uav1' && m.data.backend === 'hardware' &&
    m.data.measured.p_W_m[2] > 0.5, 20000, 'uav1 above 0.5 m');
  assert.equal(climbing.data.link.armed, true);

  // kill: force disarm, acknowledged, the vehicle reports disarmed
  assert.equal((await c.request({ op: 'kill', vehicle: 'uav1' })).ok, true);
  await c.waitLink('killed');
  await c.waitLink('vehicle_disarmed');

  // the emulator dies (MAVLink and motion capture): pose lost first (0.2 s), link lost (0.5 s)
  emulator.kill('SIGKILL');
  await c.waitLink('link_lost');
  const pose = c.linkEvents('pose_lost').at(-1);
  const lost = c.linkEvents('link_lost').at(-1);
  assert.ok(pose && pose.link_t_s <= lost.link_t_s, JSON.stringify({ pose, lost }));
  await c.wait((m) => uav1(m)?.link && !uav1(m).link.connected && !uav1(m).link.healthy, 10000, 'the link shown lost');

  // killed and silent: back to sim is allowed, the twin flies again
  assert.equal((await c.request({ op: 'backend', vehicle: 'uav1', to: 'sim' })).ok, true);
  await c.wait((m) => m.op === 'world_changed' && m.world.vehicles.some((v) => v.name === 'uav1' && v.backend === 'sim'), 10000,
    'world_changed with uav1 back on sim');
  c.close();
});

test('every recorded native message (and request) satisfies the protocol schemas', () => {
  assert.ok(recorded.server.length > 20, `only ${recorded.server.length} messages`);
  for (const msg of recorded.server) {
    const name = serverSchemaOf(msg);
    assert.ok(name, `no schema for ${JSON.stringify(msg).slice(0, 200)}`);
    const v = validator(name);
    assert.ok(v(msg), `${name}: ${JSON.stringify(v.errors)} in ${JSON.stringify(msg).slice(0, 400)}`);
  }
  const linkEvents = recorded.server.filter((m) => m.op === 'events').flatMap((m) => m.events).filter((e) => e.type === 'link');
  assert.ok(linkEvents.length > 5);
  for (const e of linkEvents) assert.ok(validator('event')(e), JSON.stringify(e));
  const frames = recorded.server.filter((m) => m.op === 'telemetry' && m.channel === 'vehicle/uav1');
  assert.ok(frames.some((m) => m.data.backend === 'hardware') && frames.some((m) => m.data.backend === 'sim'));
  for (const req of recorded.client) {
    const v = validator(req.op);
    assert.ok(v, `no schema for op ${req.op}`);
    assert.ok(v(req), `${req.op}: ${JSON.stringify(v.errors)}`);
  }
});

test('SIGTERM stops the server with its hardware link', async () => {
  const exited = new Promise((resolve) => serve.once('exit', (code) => resolve(code)));
  serve.kill('SIGTERM');
  assert.equal(await exited, 0);
});
