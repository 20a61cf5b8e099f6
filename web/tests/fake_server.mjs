// A stand-in for `phui serve` for page development without the C++ build: serves web/dist
// over HTTP and speaks enough of phui.v1 (server/schema/*.json) on the same port — hello,
// auth, subscribe (world, vehicle/<name>, events), push/impact on a ring angle, set_params
// (admittance μ/δ/σ with the server's range checks), world pause/resume/step/speed/reset.
// The "physics" is a toy (a push moves the vehicle through an admittance); the real
// server is what the e2e test runs against.
//   node tests/fake_server.mjs [--port 8765] [--web dist] [--token T] [--vehicles 2]
import { createServer } from 'node:http';
import { readFile } from 'node:fs/promises';
import { extname, join, normalize } from 'node:path';
import { WebSocketServer } from 'ws';

const arg = (name, dflt) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : dflt;
};
const PORT = Number(arg('port', 8765));
const WEB = arg('web', 'dist');
const TOKEN = arg('token', 'T');
const N = Number(arg('vehicles', 2));
const DT = 0.01;

const ring = (R = 0.34) =>
  Array.from({ length: 8 }, (_, i) => ({
    number: i + 1,
    position_B_m: [R * Math.cos((i * Math.PI) / 4), R * Math.sin((i * Math.PI) / 4), 0],
    normal_B: [-Math.cos((i * Math.PI) / 4), -Math.sin((i * Math.PI) / 4), 0],
    kind: 'push_button',
    activation_N: 0.5,
    bits: 1,
  }));
const names = Array.from({ length: N }, (_, i) => `uav${i + 1}`);
let version = 1;
const description = () => ({
  version,
  scenario: 'fake',
  physics_rate_Hz: 100,
  telemetry_rate_Hz: 100,
  features: { avatars: true, disturbances: true, load_scenario: false, record: false, spawn_vehicle: false },
  vehicles: names.map((name) => ({
    name,
    mass_kg: 1.6,
    arm_length_m: 0.25,
    control_rate_Hz: 500,
    rotors: [0, 1, 2, 3].map((i) => ({ position_B_m: [0.25 * Math.cos(Math.PI / 4 + (i * Math.PI) / 2), 0.25 * Math.sin(Math.PI / 4 + (i * Math.PI) / 2), 0], spin: i % 2 ? -1 : 1 })),
    ring: { radius_m: 0.34, tube_radius_m: 0.01, sensors: ring() },
  })),
  avatars: [],
});

const state = { t: 0, seq: 0, epoch: 0, paused: false, speed: 1, steps: 0 };
const veh = new Map();
function resetWorld() {
  names.forEach((name, i) => {
    const home = [((i % 5) - 2) * 1.5, Math.floor(i / 5) * 1.5 - 0.75, 1.0];
    veh.set(name, { home, p: [...home], v: [0, 0, 0], pa: [...home], va: [0, 0, 0], aa: [0, 0, 0], Fhat: [0, 0, 0], push: null, mu: 1, delta: 1, sigma: 0, yaw: 0.3 * i });
  });
}
resetWorld();

function step() {
  state.t += DT;
  state.seq++;
  state.steps++;
  for (const v of veh.values()) {
    let F = [0, 0, 0];
    if (v.push && state.t < v.push.until) {
      const a = v.push.angle + v.yaw;
      F = [-Math.cos(a) * v.push.force, -Math.sin(a) * v.push.force, 0];
    } else v.push = null;
    v.F = F;
    for (let k = 0; k < 3; k++) {
      v.Fhat[k] += (F[k] - v.Fhat[k]) * Math.min(1, 5 * DT); // K_I = 5
      const acc = (v.Fhat[k] - v.delta * v.va[k] - v.sigma * (v.pa[k] - v.home[k])) / v.mu;
      v.aa[k] = acc;
      v.va[k] += acc * DT;
      v.pa[k] += v.va[k] * DT;
      v.v[k] = (v.pa[k] - v.p[k]) * 4;
      v.p[k] += v.v[k] * DT;
    }
  }
}

const quat = (yaw) => [Math.cos(yaw / 2), 0, 0, Math.sin(yaw / 2)];
const buttons = (v) =>
  ring().map((s) => {
    if (!v.push) return false;
    const d = Math.atan2(Math.sin(Math.atan2(s.position_B_m[1], s.position_B_m[0]) - v.push.angle), Math.cos(Math.atan2(s.position_B_m[1], s.position_B_m[0]) - v.push.angle));
    return Math.abs(d) < Math.PI / 8 + 1e-9;
  });
const worldFrame = () => ({
  t_s: state.t, seq: state.seq, epoch: state.epoch, paused: state.paused, speed: state.speed,
  realtime_factor: state.paused ? 0 : state.speed, behind: false, steps: state.steps, recording: false,
  vehicles: [...veh].map(([name, v]) => ({ name, armed: true, p_W_m: v.p, q_WB_wxyz: quat(v.yaw), v_W_mps: v.v, buttons: buttons(v), in_contact: !!v.push, p_a_W_m: v.pa })),
  avatars: [],
});
const z = [0, 0, 0];
function vehicleFrame(name) {
  const v = veh.get(name);
  const c = Math.cos(v.yaw), s = Math.sin(v.yaw);
  const toH = (f) => [c * f[0] + s * f[1], -s * f[0] + c * f[1], f[2]];
  const b = buttons(v);
  return {
    name, t_s: state.t, armed: true,
    measured: { t_s: state.t, p_W_m: v.p, v_W_mps: v.v, q_WB_wxyz: quat(v.yaw), rpy_rad: [0, 0, v.yaw], omega_B_radps: z, pose_valid: true, buttons: b, levels: b.map((x) => (x ? 1 : 0)) },
    truth: { p_W_m: v.p, v_W_mps: v.v, q_WB_wxyz: quat(v.yaw), rpy_rad: [0, 0, v.yaw], omega_B_radps: z, F_int_W_N: v.F ?? z, tau_int_B_Nm: z, F_dis_W_N: z, tau_dis_B_Nm: z, sensor_force_N: b.map((x) => (x ? 1 : 0)), in_contact: !!v.push },
    stack: {
      t_s: state.t, flags: 0, flag_names: [], F_ext_H_N: toH(v.Fhat), tau_ext_B_Nm: z,
      split: { status: v.push ? 'ok' : 'none_active', active: [], F_int_B_N: [], tau_int_z_B_Nm: [], F_int_H_N: toH(v.Fhat), tau_int_B_Nm: z, F_dis_B_N: z, tau_dis_B_Nm: z, objective: 0, iterations: 1, solve_time_us: 2 },
      F_int_W_N: v.Fhat, F_dis_W_N: z, F_a_W_N: v.Fhat, p_d_W_m: v.home, v_d_W_mps: z, a_d_W_mps2: z, p_a_W_m: v.pa, v_a_W_mps: v.va, a_a_W_mps2: v.aa,
      e_p_W_m: z, e_v_W_mps: z, e_R: z, e_omega_radps: z, f_d_W_N: [0, 0, 15.7], q_WB_desired_wxyz: quat(v.yaw), thrust_cmd_N: 15.7, torque_cmd_B_Nm: z,
      rotor_speed_radps: [511, 511, 511, 511], thrust_mixed_N: 15.7, torque_mixed_B_Nm: z,
    },
  };
}

const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.css': 'text/css', '.json': 'application/json', '.svg': 'image/svg+xml' };
const http = createServer(async (req, res) => {
  const path = normalize(decodeURIComponent(new URL(req.url, 'http://x').pathname)).replace(/^(\.\.[/\\])+/, '');
  try {
    const body = await readFile(join(WEB, path.endsWith('/') ? path + 'index.html' : path));
    res.writeHead(200, { 'content-type': MIME[extname(path) || '.html'] ?? 'application/octet-stream' });
    res.end(body);
  } catch {
    res.writeHead(404).end('not found');
  }
});
const wss = new WebSocketServer({ server: http, handleProtocols: (p) => (p.has('phui.v1') ? 'phui.v1' : false) });
const clients = new Set();
let pendingEvents = [];
wss.on('connection', (ws) => {
  const c = { ws, control: false, subs: new Map() };
  clients.add(c);
  ws.on('close', () => clients.delete(c));
  ws.on('message', (data) => {
    let m;
    const send = (o) => ws.send(JSON.stringify(o));
    try {
      m = JSON.parse(String(data));
    } catch {
      return send({ ok: false, error: { code: 'parse_error', message: 'request: not JSON' } });
    }
    const ok = (f = {}) => send({ ok: true, op: m.op, id: m.id, ...f });
    const err = (code, message) => send({ ok: false, op: m.op, id: m.id, error: { code, message } });
    const control = ['push', 'impact', 'avatar', 'set_params', 'trajectory', 'disturbance', 'world', 'record'];
    if (control.includes(m.op) && !c.control) return err('unauthorized', `${m.op}: control operations need the server's token (hello/auth)`);
    const v = m.vehicle !== undefined ? veh.get(m.vehicle) : null;
    if (m.vehicle !== undefined && !v) return err('unknown_vehicle', `${m.op}.vehicle: no vehicle "${m.vehicle}"`);
    switch (m.op) {
      case 'hello':
        return ok({ server: { name: 'phui-fake', version: '0.0.0', protocol: 'phui.v1' }, session: 1, control: c.control, capabilities: { observe: [], control }, channels: ['world', 'events', ...names.map((n) => `vehicle/${n}`)], limits: { max_message_bytes: 65536, requests_per_s: 50, request_burst: 100, max_clients: 64, min_rate_Hz: 0.1, max_rate_Hz: 100 }, world: description(), status: { t_s: state.t, seq: state.seq, paused: state.paused, speed: state.speed, recording: false } });
      case 'auth':
        if (m.token !== TOKEN) return err('unauthorized', 'auth.token: wrong token');
        c.control = true;
        return ok({ control: true });
      case 'subscribe':
        c.subs.set(m.channel, { rate: m.rate_Hz ?? 30, next: 0 });
        return ok({ channel: m.channel, rate_Hz: m.rate_Hz ?? 30 });
      case 'unsubscribe':
        c.subs.delete(m.channel);
        return ok({ channel: m.channel });
      case 'ping':
        return ok({ t_s: state.t, seq: state.seq });
      case 'get_params':
        return ok({ vehicle: m.vehicle, params: { observer: { K_I: [5, 5, 5, 5, 5, 5] }, splitter: { w: 50, solver: 'fast' }, admittance: { mu_kg: [v.mu, v.mu, v.mu], delta_Nspm: [v.delta, v.delta, v.delta], sigma_Npm: [v.sigma, v.sigma, v.sigma], t_f_s: 0.35 }, tracker: { feedforward_force: true, feedforward_torque: true } } });
      case 'push':
      case 'impact':
        v.push = { angle: m.angle_rad ?? 0, force: m.force_N ?? 3, until: state.t + (m.duration_s ?? 0.2) };
        pendingEvents.push({ type: 'button', t_s: state.t, vehicle: m.vehicle, active: true, sensor: 1 });
        return ok();
      case 'set_params': {
        const a = m.params?.admittance ?? {};
        if ('mu_kg' in a && !(a.mu_kg > 0)) return err('invalid_field', `set_params.params.admittance.mu_kg: expected > 0, got ${a.mu_kg}`);
        if ('sigma_Npm' in a && !(a.sigma_Npm >= 0)) return err('invalid_field', `set_params.params.admittance.sigma_Npm: expected >= 0, got ${a.sigma_Npm}`);
        if ('mu_kg' in a) v.mu = a.mu_kg;
        if ('delta_Nspm' in a) v.delta = a.delta_Nspm;
        if ('sigma_Npm' in a) v.sigma = a.sigma_Npm;
        return ok();
      }
      case 'world':
        if (m.action === 'pause') state.paused = true;
        else if (m.action === 'resume') state.paused = false;
        else if (m.action === 'speed') state.speed = m.speed;
        else if (m.action === 'step') for (let i = 0; i < (m.steps ?? 1); i++) step();
        else if (m.action === 'reset') {
          state.t = 0;
          state.epoch++;
          resetWorld();
        } else return err('not_available', `world.${m.action}: not available in this server`);
        return ok();
      default:
        return ok();
    }
  });
});

let acc = 0, last = performance.now();
setInterval(() => {
  const now = performance.now();
  if (!state.paused) acc += ((now - last) / 1000) * state.speed;
  last = now;
  while (acc >= DT) {
    step();
    acc -= DT;
  }
  const events = pendingEvents;
  pendingEvents = [];
  for (const c of clients) {
    for (const [ch, s] of c.subs) {
      if (ch === 'events') {
        if (events.length) c.ws.send(JSON.stringify({ op: 'events', events, dropped: 0 }));
        continue;
      }
      if (state.t + 1e-9 < s.next) continue;
      s.next = state.t + 1 / s.rate;
      const data = ch === 'world' ? worldFrame() : veh.has(ch.slice(8)) ? vehicleFrame(ch.slice(8)) : null;
      if (data) c.ws.send(JSON.stringify({ op: 'telemetry', channel: ch, seq: state.seq, t_s: state.t, data }));
    }
  }
}, 5);

http.listen(PORT, '127.0.0.1', () => console.log(`listening on http://127.0.0.1:${http.address().port}/ (fake phui, token ${TOKEN})`));
