// `phui serve` against independent peers: the npm `ws` client speaking the native
// phui.v1 protocol, and @foxglove/ws-protocol's FoxgloveClient (what Foxglove's own apps
// use). Every native message recorded here — server replies, telemetry, events, and the
// well-formed requests we sent — is validated against the protocol's JSON Schemas in
// server/schema with ajv; Foxglove payloads against the schemas the server advertised.
// The phui binary is $PHUI_BIN (scripts/test sets it), else ../../build/phui.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { existsSync, readFileSync, readdirSync, mkdtempSync, writeFileSync } from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';
import Ajv from 'ajv';
import foxglove from '@foxglove/ws-protocol';
import { NativeClient } from './native_client.mjs';

const { FoxgloveClient } = foxglove;
const here = path.dirname(fileURLToPath(import.meta.url));
const PHUI_BIN = process.env.PHUI_BIN || path.resolve(here, '../../build/phui');
const SCHEMA_DIR = path.resolve(here, '../../server/schema');
const TOKEN = 'node-' + Math.random().toString(36).slice(2);

// ---- schemas ----------------------------------------------------------------------------------

// strict, except strictRequired: push.json says "exactly one of sensor | angle_rad | point_W_m"
// with oneOf [{required: [sensor]}, ...], which that lint does not understand
const ajv = new Ajv({ allErrors: true, strict: true, strictRequired: false });
const schemaNames = readdirSync(SCHEMA_DIR).filter((f) => f.endsWith('.json')).map((f) => f.slice(0, -5));
for (const name of schemaNames) ajv.addSchema(JSON.parse(readFileSync(path.join(SCHEMA_DIR, name + '.json'), 'utf8')));
const validator = (name) => ajv.getSchema(`https://phui.invalid/schema/${name}.json`);

// The schema a server message must satisfy.
function serverSchemaOf(msg) {
  if (msg.ok === false) return 'error';
  if (msg.ok === true) return msg.op === 'hello' ? 'hello_reply' : 'reply';
  return { telemetry: 'telemetry', events: 'events', world_changed: 'world_changed' }[msg.op];
}

const recorded = { server: [], client: [], pairs: [] };  // native traffic, validated at the end

// ---- the server process -----------------------------------------------------------------------

let proc;
let port;
let webDir;
let stdout = '';

before(async () => {
  assert.ok(existsSync(PHUI_BIN), `phui binary not found at ${PHUI_BIN} (build it, or set PHUI_BIN)`);
  webDir = mkdtempSync(path.join(os.tmpdir(), 'phui-web-'));
  writeFileSync(path.join(webDir, 'index.html'), '<!doctype html><title>phui web</title>');
  proc = spawn(PHUI_BIN, ['serve', '--port', '0', '--speed', '2', '--web', webDir], {
    env: { ...process.env, PHUI_TOKEN: TOKEN },
    stdio: ['ignore', 'pipe', 'inherit'],
  });
  port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('phui serve did not print its port: ' + stdout)), 15000);
    proc.stdout.on('data', (d) => {
      stdout += d.toString();
      const m = stdout.match(/listening on ws:\/\/127\.0\.0\.1:(\d+)/);
      if (m) {
        clearTimeout(timer);
        resolve(Number(m[1]));
      }
    });
    proc.on('exit', (code) => reject(new Error(`phui serve exited (${code}): ${stdout}`)));
  });
});

after(async () => {
  if (proc && proc.exitCode === null) proc.kill('SIGKILL');
});

// ---- a native client that records its traffic -----------------------------------------------

class Native extends NativeClient {
  constructor(query = '', protocols = undefined) {
    super(`ws://127.0.0.1:${port}/${query}`, { protocols, recorded });
  }
}

const telemetry = (c, channel) => c.messages.filter((m) => m.op === 'telemetry' && m.channel === channel);
const simRate = (frames) => (frames.length - 1) / (frames.at(-1).t_s - frames[0].t_s);
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// ---- native protocol ---------------------------------------------------------------------------

test('hello describes the world; observers are not allowed to control', async () => {
  const c = new Native();
  await c.opened;
  const hello = await c.request({ op: 'hello', client: 'node-test' });
  assert.equal(hello.ok, true);
  assert.equal(hello.server.protocol, 'phui.v1');
  assert.equal(hello.control, false);
  assert.deepEqual(hello.world.vehicles.map((v) => v.name), ['uav1', 'uav2']);
  assert.equal(hello.world.vehicles[0].ring.sensors.length, 8);
  assert.equal(hello.world.physics_rate_Hz, 1000);
  const refused = await c.request({ op: 'push', vehicle: 'uav1', sensor: 1, force_N: 1, duration_s: 1 });
  assert.equal(refused.ok, false);
  assert.equal(refused.error.code, 'unauthorized');
  const ok = await c.request({ op: 'hello', token: TOKEN });  // the token from PHUI_TOKEN
  assert.equal(ok.control, true);
  await c.close();
});

test('subscriptions arrive at their own rates in sim time (±10 %)', async () => {
  const c = new Native('', ['phui.v1']);
  await c.opened;
  assert.equal(c.ws.protocol, 'phui.v1');
  assert.equal((await c.request({ op: 'subscribe', channel: 'world', rate_Hz: 20 })).ok, true);
  assert.equal((await c.request({ op: 'subscribe', channel: 'vehicle/uav2', rate_Hz: 50 })).ok, true);
  await c.wait(() => telemetry(c, 'world').length >= 30, 20000, '30 world frames');
  const world = telemetry(c, 'world');
  const uav2 = telemetry(c, 'vehicle/uav2');
  assert.ok(Math.abs(simRate(world) - 20) <= 2, `world at ${simRate(world)} Hz`);
  assert.ok(Math.abs(simRate(uav2) - 50) <= 5, `uav2 at ${simRate(uav2)} Hz`);
  assert.ok(uav2.every((m) => m.data.name === 'uav2'));
  // hovering at (0, 2, 1)
  const last = uav2.at(-1).data.truth.p_W_m;
  assert.ok(Math.abs(last[1] - 2) < 0.1 && Math.abs(last[2] - 1) < 0.1, `uav2 at ${last}`);
  await c.close();
});

test('a push on s3 presses s3 and the estimate points along its normal within 100 ms', async () => {
  const obs = new Native();
  const op = new Native(`?token=${TOKEN}`);
  await Promise.all([obs.opened, op.opened]);
  const hello = await obs.request({ op: 'hello' });
  const N3 = hello.world.vehicles[0].ring.sensors[2].normal_B;
  await obs.request({ op: 'subscribe', channel: 'vehicle/uav1', rate_Hz: 100 });
  await obs.request({ op: 'subscribe', channel: 'events' });
  const r = await op.request({ op: 'push', vehicle: 'uav1', sensor: 3, force_N: 2, duration_s: 1 });
  assert.equal(r.ok, true, JSON.stringify(r));
  await obs.wait((m) => m.op === 'events' && m.events.some((e) => e.type === 'button' && e.sensor === 3 && e.active),
    15000, 'the s3 button event');
  const rotate = (q, v) => {  // q = [w, x, y, z]
    const [w, x, y, z] = q;
    const R = [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]];
    return R.map((row) => row[0] * v[0] + row[1] * v[1] + row[2] * v[2]);
  };
  const alongN3 = (m) => {
    const F = m.data.stack.F_int_W_N;
    const N = rotate(m.data.truth.q_WB_wxyz, N3);
    const n = Math.hypot(...F);
    return n > 0 && (F[0] * N[0] + F[1] * N[1] + F[2] * N[2]) / n > 0.99;
  };
  const aligned = await obs.wait((m) => m.op === 'telemetry' && m.data.measured.buttons[2] && alongN3(m), 15000,
    'F_int along N_3');
  const firstActive = telemetry(obs, 'vehicle/uav1').find((m) => m.data.measured.buttons[2]);
  assert.ok(aligned.t_s - firstActive.t_s <= 0.1 + 1e-9, `aligned ${aligned.t_s - firstActive.t_s} s after activation`);
  // only s3 is pressed
  assert.ok(telemetry(obs, 'vehicle/uav1').every((m) => m.data.measured.buttons.every((b, i) => !b || i === 2)));
  await Promise.all([obs.close(), op.close()]);
});

test('set_params changes the stack live and is announced', async () => {
  const c = new Native(`?token=${TOKEN}`);
  await c.opened;
  const r = await c.request({ op: 'set_params', vehicle: 'uav2', params: { admittance: { sigma_Npm: [0.5, 0.5, 0] } } });
  assert.equal(r.ok, true, JSON.stringify(r));
  await c.wait((m) => m.op === 'world_changed', 10000, 'world_changed');
  const p = await c.request({ op: 'get_params', vehicle: 'uav2' });
  assert.deepEqual(p.params.admittance.sigma_Npm, [0.5, 0.5, 0]);
  const bad = await c.request({ op: 'set_params', vehicle: 'uav2', params: { admittance: { sigma_Npm: -1 } } });
  assert.equal(bad.error.code, 'invalid_field');
  assert.match(bad.error.message, /set_params\.params\.admittance\.sigma_Npm/);
  await c.close();
});

test('malformed input gets precise errors; invalid UTF-8 closes with 1007', async () => {
  const c = new Native(`?token=${TOKEN}`);
  await c.opened;
  const before = c.messages.length;
  c.ws.send('definitely not json');
  const e1 = await c.wait((m, i) => m.ok === false && c.messages.indexOf(m) >= before, 5000, 'parse_error');
  assert.equal(e1.error.code, 'parse_error');
  assert.equal('id' in e1, false);
  const e2 = await c.request({ op: 'push', vehicle: 'uav1', sensor: 3, force_N: 'hard', duration_s: 1 });
  assert.equal(e2.error.code, 'invalid_field');
  assert.match(e2.error.message, /^push\.force_N: expected a finite number in \(0, 20\]/);
  const e3 = await c.request({ op: 'push', vehicle: 'uav1', sensor: 12, force_N: 1, duration_s: 1 });
  assert.equal(e3.error.code, 'unknown_sensor');
  const n = c.messages.length;
  c.ws.send(Buffer.from([1, 2, 3]), { binary: true });
  const e4 = await c.wait((m) => c.messages.indexOf(m) >= n && m.ok === false, 5000, 'binary_not_supported');
  assert.equal(e4.error.code, 'binary_not_supported');
  const m = c.messages.length;
  c.ws.send('{"op":"push","id":5,"vehicle":"uav1","sensor":3,"force_N":1e400,"duration_s":1}');
  const e5 = await c.wait((x) => c.messages.indexOf(x) >= m && x.ok === false, 5000, 'number_out_of_range');
  assert.equal(e5.error.code, 'number_out_of_range');

  const bad = new Native();
  await bad.opened;
  bad.ws.send(Buffer.from([0x7b, 0x22, 0xff, 0xfe, 0x22, 0x7d]), { binary: false });  // {"\xff\xfe"}
  assert.equal(await bad.closed, 1007);
  // the first client is still served
  assert.equal((await c.request({ op: 'ping' })).ok, true);
  await c.close();
});

test('plain HTTP on the same port serves the web client', async () => {
  const r = await fetch(`http://127.0.0.1:${port}/`);
  assert.equal(r.status, 200);
  assert.match(r.headers.get('content-type'), /^text\/html/);
  assert.match(await r.text(), /phui web/);
  assert.equal((await fetch(`http://127.0.0.1:${port}/nope.js`)).status, 404);
  assert.equal((await fetch(`http://127.0.0.1:${port}/%2e%2e/%2e%2e/etc/passwd`)).status, 404);
});

// ---- Foxglove ----------------------------------------------------------------------------------

function foxgloveClient(query = '') {
  const ws = new WebSocket(`ws://127.0.0.1:${port}/${query}`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
  const client = new FoxgloveClient({ ws });
  const state = { serverInfo: null, channels: [], messages: [], times: [], status: [], params: [] };
  client.on('serverInfo', (i) => { state.serverInfo = i; });
  client.on('advertise', (chs) => state.channels.push(...chs));
  client.on('message', (m) => state.messages.push(m));
  client.on('time', (t) => state.times.push(t));
  client.on('status', (s) => state.status.push(s));
  client.on('parameterValues', (p) => state.params.push(p));
  client.on('error', () => {});
  return { client, ws, state };
}
async function until(pred, ms = 10000, what = 'a condition') {
  const t0 = Date.now();
  while (!pred()) {
    if (Date.now() - t0 > ms) throw new Error(`timeout waiting for ${what}`);
    await sleep(10);
  }
}

test('FoxgloveClient: serverInfo, advertised JSON channels with JSON Schema, messages, time', async () => {
  const { client, ws, state } = foxgloveClient();
  await until(() => state.serverInfo && state.channels.length >= 4, 10000, 'serverInfo + advertise');
  assert.equal(ws.protocol, 'foxglove.websocket.v1');
  assert.equal(state.serverInfo.name, 'phui');
  for (const cap of ['clientPublish', 'parameters', 'parametersSubscribe', 'time'])
    assert.ok(state.serverInfo.capabilities.includes(cap), cap);
  assert.deepEqual(state.channels.map((c) => c.topic).sort(), ['/events', '/vehicle/uav1', '/vehicle/uav2', '/world']);
  const ch = state.channels.find((c) => c.topic === '/vehicle/uav1');
  assert.equal(ch.encoding, 'json');
  assert.equal(ch.schemaEncoding, 'jsonschema');
  // the advertised schema is a JSON Schema the payloads satisfy
  const validate = new Ajv({ strict: true }).compile(JSON.parse(ch.schema));
  const sub = client.subscribe(ch.id);
  await until(() => state.messages.length >= 10, 10000, '10 messages');
  const decoder = new TextDecoder();
  for (const m of state.messages) {
    assert.equal(m.subscriptionId, sub);
    const payload = JSON.parse(decoder.decode(m.data));
    assert.ok(validate(payload), JSON.stringify(validate.errors));
    assert.equal(payload.name, 'uav1');
    assert.equal(m.timestamp, BigInt(Math.round(payload.t_s * 1e9)));  // sim time in ns
  }
  assert.ok(state.times.length > 0, 'time messages (capability time)');
  client.unsubscribe(sub);
  client.close();
});

test('FoxgloveClient: parameters are the vehicles\' tunables; setting needs the token', async () => {
  const { client, state } = foxgloveClient();
  await until(() => state.serverInfo, 10000, 'serverInfo');
  client.getParameters([], 'all');
  await until(() => state.params.some((p) => p.id === 'all'), 10000, 'parameterValues');
  const all = state.params.find((p) => p.id === 'all').parameters;
  const names = all.map((p) => p.name);
  for (const n of ['uav1.admittance.sigma_Npm', 'uav1.admittance.t_f_s', 'uav1.observer.K_I', 'uav1.splitter.w',
    'uav1.splitter.solver', 'uav1.tracker.K_p', 'uav1.tracker.feedforward_force'])
    assert.ok(names.includes(n), n);
  client.setParameters([{ name: 'uav1.admittance.delta_Nspm', value: 2 }], 'nope');
  await until(() => state.status.length > 0, 10000, 'status');
  assert.equal(state.status[0].level, 2);
  assert.match(state.status[0].message, /unauthorized/);
  client.close();

  const ctl = foxgloveClient(`?token=${TOKEN}`);
  await until(() => ctl.state.serverInfo, 10000, 'serverInfo');
  ctl.client.subscribeParameterUpdates(['uav1.admittance.delta_Nspm']);
  ctl.client.setParameters([{ name: 'uav1.admittance.delta_Nspm', value: 2 }], 'set');
  await until(() => ctl.state.params.some((p) => p.id === 'set'), 10000, 'the setParameters reply');
  assert.deepEqual(ctl.state.params.find((p) => p.id === 'set').parameters[0].value, [2, 2, 2]);
  await until(() => ctl.state.params.some((p) => p.id === undefined), 10000, 'the parameter update');
  ctl.client.close();
});

test('FoxgloveClient: clientPublish on /push pushes the vehicle', async () => {
  const obs = new Native();
  await obs.opened;
  await obs.request({ op: 'subscribe', channel: 'events' });
  const { client, state } = foxgloveClient(`?token=${TOKEN}`);
  await until(() => state.serverInfo, 10000, 'serverInfo');
  const id = client.advertise({ topic: '/push', encoding: 'json', schemaName: 'phui.Push' });
  await sleep(100);
  client.sendMessage(id, new TextEncoder().encode(JSON.stringify({ vehicle: 'uav2', sensor: 5, force_N: 2, duration_s: 0.8 })));
  await obs.wait((m) => m.op === 'events' && m.events.some((e) => e.type === 'button' && e.vehicle === 'uav2' && e.sensor === 5 && e.active),
    15000, 's5 of uav2 pressed');
  // a bad publish is answered with a status error
  client.sendMessage(id, new TextEncoder().encode('{"vehicle":"uav2","sensor":5,"force_N":99,"duration_s":1}'));
  await until(() => state.status.some((s) => /force_N/.test(s.message)), 10000, 'status about force_N');
  client.close();
  await obs.close();
});

// ---- schemas and shutdown (last) ---------------------------------------------------------------

test('every recorded native message satisfies the protocol schemas', () => {
  assert.ok(recorded.server.length > 100, `only ${recorded.server.length} server messages recorded`);
  const seen = new Set();
  for (const msg of recorded.server) {
    const name = serverSchemaOf(msg);
    assert.ok(name, `no schema for server message ${JSON.stringify(msg).slice(0, 200)}`);
    const v = validator(name);
    assert.ok(v(msg), `${name}: ${JSON.stringify(v.errors)} in ${JSON.stringify(msg).slice(0, 300)}`);
    seen.add(name);
  }
  for (const name of ['hello_reply', 'reply', 'error', 'telemetry', 'events', 'world_changed']) assert.ok(seen.has(name), name);
  // the well-formed requests we sent satisfy their request schemas; the malformed ones
  // the server refused are refused by the schemas too
  for (const req of recorded.client) assert.ok(validator(req.op), `no schema for op ${req.op}`);
  assert.ok(recorded.pairs.length > 10);
  for (const { req, reply } of recorded.pairs) {
    const v = validator(req.op);
    if (reply.ok) assert.ok(v(req), `${req.op}: ${JSON.stringify(v.errors)} in ${JSON.stringify(req)}`);
    else if (['invalid_field', 'missing_field', 'unknown_field'].includes(reply.error.code))
      assert.equal(v(req), false, `the ${req.op} schema accepts what the server refused: ${JSON.stringify(req)}`);
  }
});

test('SIGTERM shuts the server down cleanly', async () => {
  const exited = new Promise((resolve) => proc.once('exit', (code, signal) => resolve({ code, signal })));
  proc.kill('SIGTERM');
  const { code } = await exited;
  assert.equal(code, 0);
  assert.match(stdout, /stopped/);
});
