// End-to-end: Debian's chromium (playwright-core) against a real `phui serve` serving
// web/dist. Loads the page, sees the vehicles, unlocks control with the token, clicks a
// ring point (screen position from the three.js camera via window.__phui) and checks the
// button lights, F̂_int is plotted and the vehicle yields; changes σ (checked through an
// independent protocol client); a refused value shows the server's error; replays a run
// directory written by `phui run`; measures the frame rate with ten vehicles (reported,
// not asserted); drives a vehicle's hardware link (`phui serve --hardware` + `phui
// emulate-vehicle`) from the Hardware panel; survives a server restart. Screenshots go to PHUI_E2E_OUT
// (default build/web-e2e/).
//
//   PHUI_BIN=build/phui node --test --test-concurrency=1 web/tests/e2e.test.mjs
// (PHUI_E2E_FAKE=1 runs it against tests/fake_server.mjs instead, for page development.)
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync } from 'node:fs';
import { cpus } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { after, before, describe, test } from 'node:test';
import { fileURLToPath } from 'node:url';
import WebSocket from 'ws';
import { CHROMIUM, launch } from './browser.mjs';

const here = dirname(fileURLToPath(import.meta.url));
const web = resolve(here, '..');
const repo = resolve(web, '..');
const dist = join(web, 'dist');
const FAKE = process.env.PHUI_E2E_FAKE === '1';
const BIN = resolve(repo, process.env.PHUI_BIN || 'build/phui');
const OUT = resolve(repo, process.env.PHUI_E2E_OUT || 'build/web-e2e');
const TOKEN = 'e2e-token-T';

// ---- a served world ----

async function startServer({ port = 0, scenario = null, extra = [] } = {}) {
  const args = FAKE
    ? [join(here, 'fake_server.mjs'), '--port', String(port), '--web', dist, '--token', TOKEN, '--vehicles', scenario ? '10' : '2']
    : ['serve', '--port', String(port), '--web', dist, '--token', TOKEN, ...(scenario ? ['--scenario', scenario] : []), ...extra];
  const proc = spawn(FAKE ? process.execPath : BIN, args, { cwd: repo, stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  const url = await new Promise((res, rej) => {
    const timer = setTimeout(() => rej(new Error(`server did not say "listening on ..." within 30 s:\n${log}`)), 30_000);
    const onData = (d) => {
      log += d;
      const m = /listening on \S*?:(\d+)/.exec(log);
      if (m) {
        clearTimeout(timer);
        res(`http://127.0.0.1:${m[1]}/`);
      }
    };
    proc.stdout.on('data', onData);
    proc.stderr.on('data', onData);
    proc.on('exit', (code) => {
      clearTimeout(timer);
      rej(new Error(`server exited (${code}) before listening:\n${log}`));
    });
  });
  const stop = () =>
    new Promise((res) => {
      if (proc.exitCode !== null || proc.signalCode !== null) return res();
      proc.once('exit', () => res());
      proc.kill('SIGTERM');
      setTimeout(() => proc.kill('SIGKILL'), 5000).unref();
    });
  return { proc, url, port: Number(new URL(url).port), stop, log: () => log };
}

// An independent protocol client (the `ws` package), to check what the page did.
async function protocolClient(url) {
  const ws = new WebSocket(url.replace(/^http/, 'ws'), ['phui.v1']);
  await new Promise((res, rej) => {
    ws.once('open', res);
    ws.once('error', rej);
  });
  let n = 0;
  const pending = new Map();
  ws.on('message', (d) => {
    const m = JSON.parse(String(d));
    if (m.id !== undefined && pending.has(m.id)) {
      pending.get(m.id)(m);
      pending.delete(m.id);
    }
  });
  const request = (req) =>
    new Promise((res, rej) => {
      const id = `t${++n}`;
      pending.set(id, res);
      ws.send(JSON.stringify({ ...req, id }));
      setTimeout(() => pending.has(id) && rej(new Error(`${req.op}: no reply`)), 5000).unref();
    });
  await request({ op: 'hello', client: 'e2e-check' });
  return { request, close: () => ws.close() };
}

const hook = (page, expr, arg) => page.evaluate(expr, arg);
const waitHook = (page, fn, arg, timeout = 15_000) => page.waitForFunction(fn, arg, { timeout, polling: 100 });

async function shot(page, name) {
  const file = join(OUT, name);
  await page.screenshot({ path: file });
  return file;
}

async function fps(page, ms) {
  const a = await hook(page, () => window.__phui.frames());
  await page.waitForTimeout(ms);
  const b = await hook(page, () => window.__phui.frames());
  return ((b.frames - a.frames) * 1000) / (b.now_ms - a.now_ms);
}

// ---- the tests ----

describe('web client end-to-end', { timeout: 300_000 }, () => {
  let server, browser, page;
  const pageErrors = [];

  before(async () => {
    assert.ok(existsSync(join(dist, 'index.html')), `no ${dist}/index.html: run \`npm run build\` in web/ first`);
    assert.ok(existsSync(CHROMIUM), `no browser at ${CHROMIUM}: scripts/install-deps installs Debian's chromium`);
    if (!FAKE) assert.ok(existsSync(BIN), `no phui binary at ${BIN} (set PHUI_BIN)`);
    rmSync(OUT, { recursive: true, force: true });
    mkdirSync(OUT, { recursive: true });
    server = await startServer();
    browser = await launch({ width: 1440, height: 900 });
    page = await browser.context.newPage();
    page.on('pageerror', (e) => pageErrors.push(e.message));
    await page.goto(server.url);
  });

  after(async () => {
    await browser?.close();
    await server?.stop();
  });

  test('the page connects and shows every vehicle of the world', async () => {
    await waitHook(page, () => window.__phui?.connection().state === 'open');
    const d = await hook(page, () => window.__phui.description());
    assert.ok(d && d.vehicles.length >= 1, 'the world has vehicles');
    await waitHook(page, (n) => window.__phui.scene().vehicles.filter((v) => v.visible).length === n, d.vehicles.length);
    const s = await hook(page, () => window.__phui.scene());
    assert.deepEqual(s.vehicles.map((v) => v.name).sort(), d.vehicles.map((v) => v.name).sort());
    for (const v of s.vehicles) {
      assert.ok(v.position.every(Number.isFinite), `${v.name} has a finite position`);
      assert.equal(v.buttonsLit.length, d.vehicles.find((x) => x.name === v.name).ring.sensors.length, `${v.name}: one marker per sensor`);
    }
    // the status bar shows sim time advancing
    const t0 = (await hook(page, () => window.__phui.status())).t_s;
    await waitHook(page, (x) => window.__phui.status().t_s > x + 0.2, t0, 10_000);
    await shot(page, '01-loaded.png');
  });

  test('without the token the page is a read-only viewer', async () => {
    assert.equal((await hook(page, () => window.__phui.control())).control, false);
    assert.equal(await page.$eval('fieldset[data-section=push]', (el) => el.disabled), true);
    assert.equal(await page.$eval('fieldset[data-section=tuning]', (el) => el.disabled), true);
    assert.equal(await page.locator('[data-action=push]').isDisabled(), true);
    assert.equal(await page.locator('input[name=param_sigma]').isDisabled(), true);
    assert.match(await page.locator('[data-status=access]').innerText(), /read-only/);
  });

  test('the token unlocks control; a wrong one is refused with the server message', async () => {
    await page.fill('input[name=token]', 'not-the-token');
    await page.click('[data-action=unlock]');
    await waitHook(page, () => window.__phui.feedback('token')?.error === true);
    assert.match((await hook(page, () => window.__phui.feedback('token'))).text, /token/i);
    await page.fill('input[name=token]', TOKEN);
    await page.click('[data-action=unlock]');
    await waitHook(page, () => window.__phui.control().control === true);
    assert.equal(await page.$eval('fieldset[data-section=push]', (el) => el.disabled), false);
    assert.equal(await page.locator('[data-action=push]').isDisabled(), false);
  });

  test('clicking a ring point pushes there: the button lights, F̂_int is plotted, the vehicle yields', async () => {
    const d = await hook(page, () => window.__phui.description());
    const name = d.vehicles[0].name;
    await page.selectOption('select[name=vehicle]', name);
    await page.getByRole('button', { name: 'Frame', exact: true }).click();
    await page.waitForTimeout(400);
    // the sensor nearest to the camera (front of the ring: nothing in between)
    const sensors = d.vehicles[0].ring.sensors;
    const pts = await hook(page, ([v, list]) => list.map((s) => ({ n: s.number, p: window.__phui.sensorScreenPoint(v, s.number) })), [name, sensors]);
    const front = pts.filter((x) => x.p).sort((a, b) => a.p.depth_m - b.p.depth_m)[0];
    const sensor = sensors.find((s) => s.number === front.n);
    const before = (await hook(page, () => window.__phui.scene())).vehicles.find((v) => v.name === name);
    await page.fill('input[name=force_N]', '3');
    await page.dispatchEvent('input[name=force_N]', 'change');
    await page.fill('input[name=duration_s]', '1.5');
    await page.dispatchEvent('input[name=duration_s]', 'change');
    await page.mouse.click(front.p.x, front.p.y);
    await waitHook(page, () => window.__phui.feedback('push')?.text.length > 0);  // a server round trip: 15 s under load
    assert.equal((await hook(page, () => window.__phui.feedback('push'))).error, false, 'the push was accepted');
    // the clicked button lights in the 3D scene
    await waitHook(page, ([v, k]) => window.__phui.scene().vehicles.find((x) => x.name === v).buttonsLit[k - 1] === true, [name, front.n], 10_000);
    // the red F̂_int arrow points along the pushed sensor's inward normal (in W: R_WB N_i;
    // cos 45° between neighbouring normals, so > 0.7 also when a neighbour shares the push)
    await waitHook(page, (v) => window.__phui.scene().vehicles.find((x) => x.name === v).arrows.F_int.length_m > 0.1, name, 10_000);
    const st = (await hook(page, () => window.__phui.scene())).vehicles.find((v) => v.name === name);
    const nW = rotate(st.q_WB_wxyz, sensor.normal_B);
    assert.ok(dot(st.arrows.F_int.dir, nW) > 0.7, `F̂_int arrow ${st.arrows.F_int.dir} along the inward normal ${nW}`);
    await shot(page, '02-push-button-lit.png');
    // F̂_int in the plot: more than half the 3 N push (observer K_I = 5/s reaches 92 % in 0.5 s)
    await waitHook(page, () => {
      const p = window.__phui.plots().find((x) => x.id === 'F_int');
      return p && Math.max(...p.series.slice(0, 3).map((s) => s.max_abs)) > 1.5;
    }, undefined, 10_000);
    // the compliant vehicle (σ = 0) yields along the push
    await page.waitForTimeout(2500);
    const afterPush = (await hook(page, () => window.__phui.scene())).vehicles.find((v) => v.name === name);
    const moved = afterPush.position.map((x, i) => x - before.position[i]);
    assert.ok(Math.hypot(moved[0], moved[1]) > 0.1, `the vehicle moved ${moved.map((x) => x.toFixed(3))} m`);
    assert.ok(dot(moved, nW) > 0.05, `the vehicle moved along the push (${moved.map((x) => x.toFixed(3))} · ${nW.map((x) => x.toFixed(2))})`);
    await shot(page, '03-after-push.png');
  });

  test('press and hold pushes for as long as the button is held, and stops on release', async () => {
    const d = await hook(page, () => window.__phui.description());
    const v = d.vehicles[d.vehicles.length - 1];
    await page.selectOption('select[name=vehicle]', v.name);
    await page.getByRole('button', { name: 'Frame', exact: true }).click();
    await page.waitForTimeout(400);
    const pts = await hook(page, ([n, list]) => list.map((s) => ({ n: s.number, p: window.__phui.sensorScreenPoint(n, s.number) })), [v.name, v.ring.sensors]);
    const front = pts.filter((x) => x.p).sort((a, b) => a.p.depth_m - b.p.depth_m)[0];
    const lit = (k) => hook(page, ([n, i]) => window.__phui.scene().vehicles.find((x) => x.name === n).buttonsLit[i - 1], [v.name, k]);
    await page.mouse.move(front.p.x, front.p.y);
    await page.mouse.down();
    await waitHook(page, ([n, i]) => window.__phui.scene().vehicles.find((x) => x.name === n).buttonsLit[i - 1] === true, [v.name, front.n], 10_000);
    // held longer than a click's push (duration 1.5 s): still pressed
    await page.waitForTimeout(2500);
    assert.equal(await lit(front.n), true, `s${front.n} still pressed while the mouse button is held`);
    await shot(page, '04a-hold.png');
    await page.mouse.up();
    // the hand lets go: the button opens (the world may run slower than real time here)
    await waitHook(page, ([n, i]) => window.__phui.scene().vehicles.find((x) => x.name === n).buttonsLit[i - 1] === false, [v.name, front.n], 15_000).catch(async (e) => {
      const s = await hook(page, () => ({ t: window.__phui.status(), scene: window.__phui.scene(), errors: window.__phui.errors() }));
      throw new Error(`${e.message}\n${JSON.stringify(s).slice(0, 3000)}`);
    });
    assert.equal((await hook(page, () => window.__phui.feedback('push'))).error, false, 'hold and release accepted');
  });

  test('changing σ applies it to the vehicle (read back by an independent client)', async () => {
    const name = await hook(page, () => window.__phui.selected());
    await page.fill('input[name=param_sigma]', '0.5');
    await page.dispatchEvent('input[name=param_sigma]', 'change');
    await waitHook(page, () => window.__phui.feedback('param:sigma')?.text.length > 0);  // a server round trip: 15 s under load
    assert.equal((await hook(page, () => window.__phui.feedback('param:sigma'))).error, false, 'σ accepted');
    const c = await protocolClient(server.url);
    try {
      // applied at the next step boundary
      let sigma;
      for (let i = 0; i < 20; i++) {
        const r = await c.request({ op: 'get_params', vehicle: name });
        sigma = [r.params.admittance.sigma_Npm].flat();
        if (sigma.every((x) => Math.abs(x - 0.5) < 1e-12)) break;
        await new Promise((r2) => setTimeout(r2, 100));
      }
      assert.deepEqual(sigma.map((x) => Math.round(x * 1e9) / 1e9), sigma.map(() => 0.5));
    } finally {
      c.close();
    }
  });

  test('a refused value shows the server’s error next to the control and in the status bar', async () => {
    const errorsBefore = (await hook(page, () => window.__phui.errors())).length;
    await page.fill('input[name=param_mu]', '0');
    await page.dispatchEvent('input[name=param_mu]', 'change');
    await waitHook(page, () => window.__phui.feedback('param:mu')?.error === true);  // a server round trip: 15 s under load
    const fb = await hook(page, () => window.__phui.feedback('param:mu'));
    assert.match(fb.text, /mu_kg/, `the message names the parameter: ${fb.text}`);
    assert.equal(await page.locator('[data-feedback="param:mu"]').isVisible(), true);
    assert.ok((await hook(page, () => window.__phui.errors())).length > errorsBefore);
    // the status bar refreshes at 4 Hz (on animation frames): wait for its next refresh
    await page
      .waitForFunction(() => /mu_kg/.test(document.querySelector('[data-status=error]')?.textContent ?? ''), undefined, { timeout: 5000, polling: 100 })
      .catch(() => {});
    assert.match(await page.locator('[data-status=error]').innerText(), /mu_kg/);
    await page.locator('[data-feedback="param:mu"]').scrollIntoViewIfNeeded();
    await shot(page, '04-refused.png');
  });

  test('replay: a run directory from `phui run` scrubs through the same view and plots', async (t) => {
    const runDir = join(OUT, 'run-replay-push');
    if (!existsSync(BIN)) return t.skip(`needs the phui binary (${BIN}) for \`phui run\``);
    const r = spawnSync(BIN, ['run', join(here, 'fixtures', 'replay-push.json'), '--out', runDir, '--quiet'], { cwd: repo, encoding: 'utf8' });
    assert.equal(r.status, 0, `phui run failed: ${r.stderr}`);
    await page.setInputFiles('input[name=run_dir]', runDir);
    await waitHook(page, () => window.__phui.replay() !== null && window.__phui.mode() === 'replay');
    const info = await hook(page, () => window.__phui.replay());
    assert.deepEqual(info.vehicles, ['uav']);
    assert.ok(info.t1 > 4, `the run lasts ${info.t1} s`);
    // find when s3 is pressed in the recording, scrub there
    const seek = (t_s) =>
      page.evaluate((x) => {
        const el = document.querySelector('input[name=replay_t]');
        el.value = String(x);
        el.dispatchEvent(new Event('input'));
      }, t_s);
    let lit = null;
    for (let t_s = 0.5; t_s < 4 && lit === null; t_s += 0.1) {
      await seek(t_s);
      await page.waitForTimeout(60);
      const s = await hook(page, () => window.__phui.scene());
      if (s.vehicles[0].buttonsLit[2]) lit = t_s;
    }
    assert.ok(lit !== null, 'button s3 lights in the replayed scene');
    await seek(lit + 0.4);
    await page.waitForTimeout(200);
    const p = await hook(page, () => window.__phui.plots().find((x) => x.id === 'F_int'));
    assert.ok(p.points > 10, `the F̂_int plot has the window's rows (${p.points})`);
    assert.ok(Math.max(...p.series.slice(0, 3).map((s) => s.max_abs)) > 0.5, 'F̂_int non-zero in the replayed plot');
    const hand = (await hook(page, () => window.__phui.scene())).avatars.find((a) => a.name === 'west');
    assert.ok(hand && hand.hand.every(Number.isFinite), 'the avatar is shown');
    await shot(page, '05-replay.png');
    await page.click('[data-action=live]');
    await waitHook(page, () => window.__phui.mode() === 'live');
  });

  test('ten vehicles: frame rate (reported, not asserted)', async (t) => {
    const ten = await startServer({ scenario: join(here, 'fixtures', 'ten-vehicles.json') });
    // a browser of its own: the other test page would otherwise render in the same
    // (software) compositor and halve the count
    const own = await launch({ width: 1440, height: 900 });
    const p2 = await own.context.newPage();
    // and the other page frozen meanwhile (no frames, no timers) for the same reason
    const cdp = await page.context().newCDPSession(page);
    await cdp.send('Page.setWebLifecycleState', { state: 'frozen' });
    try {
      p2.on('pageerror', (e) => pageErrors.push(e.message));
      await p2.goto(ten.url);
      await waitHook(p2, () => window.__phui?.scene().vehicles.filter((v) => v.visible).length === 10, undefined, 20_000);
      await p2.waitForTimeout(1500); // shaders compiled, plots filled
      const f = await fps(p2, 5000);
      const size = await p2.evaluate(() => [innerWidth, innerHeight, devicePixelRatio]);
      const load = readFileSync('/proc/loadavg', 'utf8').split(' ').slice(0, 3).join(' ');
      const tm = await hook(p2, () => window.__phui.frames());
      const msg =
        `fps with 10 vehicles: ${f.toFixed(1)} (requestAnimationFrame count over 5 s, ${size[0]}x${size[1]} px, ${CHROMIUM} headless, ` +
        `software WebGL; ${tm.draw_calls} draw calls/frame, pixel ratio ${tm.pixel_ratio.toFixed(2)}, main thread per frame: render ${tm.render_ms.toFixed(1)} ms, ` +
        `scene update ${tm.update_ms.toFixed(1)} ms, plots ${tm.plots_ms.toFixed(1)} ms per redraw at 10 Hz; load average ${load} on ${cpus().length} cores)`;
      t.diagnostic(msg);
      console.log(msg);
      await shot(p2, '06-ten-vehicles.png');
    } finally {
      await cdp.send('Page.setWebLifecycleState', { state: 'active' });
      await cdp.detach();
      await own.close();
      await ten.stop();
    }
  });

  test('loading a shipped scenario from the World panel replaces the served world', async (t) => {
    const options = await page.$$eval('select[name=scenario] option', (o) => o.map((x) => x.value));
    const file = 'paper-phui-sec9-1.json';
    if (!options.includes(file)) return t.skip(`${file} is not among the shipped scenarios (${options.join(', ')})`);
    await page.selectOption('select[name=scenario]', file);
    await page.click('[data-action=load]');
    await waitHook(page, () => window.__phui.description()?.scenario === 'paper-phui-sec9-1', undefined, 20_000);
    assert.equal((await hook(page, () => window.__phui.feedback('world'))).error, false);
    const d = await hook(page, () => window.__phui.description());
    await waitHook(page, (names) => {
      const v = window.__phui.scene().vehicles.filter((x) => x.visible).map((x) => x.name).sort();
      return JSON.stringify(v) === JSON.stringify(names);
    }, d.vehicles.map((v) => v.name).sort(), 15_000);
    await page.waitForTimeout(500);
    await shot(page, '06b-scenario-loaded.png');
  });

  test('hardware link: backend and link health in the status bar, switch, arm, failsafes or a refusal, kill from the Hardware panel', async (t) => {
    if (FAKE) return t.skip('needs phui serve --hardware and phui emulate-vehicle');
    const hw = await startServer({ extra: ['--hardware', 'uav1=udp:0,mocap=0'] });
    const ports = /hardware uav1: MAVLink udp 127\.0\.0\.1:(\d+) .*pose mocap udp 127\.0\.0\.1:(\d+)/.exec(hw.log());
    assert.ok(ports, `no hardware line in: ${hw.log()}`);
    const p3 = await browser.context.newPage();
    await p3.setViewportSize({ width: 1100, height: 700 }); // less software rendering: the link runs in real time
    p3.on('pageerror', (e) => pageErrors.push(e.message));
    p3.on('dialog', (d) => d.accept()); // "Arm the real vehicle?"
    let emu = null;
    const UAV1 = '[data-status=backends] [data-vehicle=uav1]';
    const text = (sel) => p3.locator(sel).innerText();
    const waitText = (sel, re, timeout = 20_000) =>
      p3.waitForFunction(([s, r]) => new RegExp(r).test(document.querySelector(s)?.textContent ?? ''), [sel, re.source], { timeout, polling: 100 });
    const enabled = (action, timeout = 20_000) =>
      p3.waitForFunction((a) => document.querySelector(`[data-action=${a}]`)?.disabled === false, action, { timeout, polling: 100 });
    const click = async (action) => {
      await enabled(action);
      await p3.click(`[data-action=${action}]`);
    };
    // a switch the page offered may still be refused if the link stalls in between (the
    // refusal is shown next to the buttons): the operator tries again
    const switchTo = async (action, re) => {
      for (let i = 0; i < 5; i++) {
        await click(action);
        try {
          return await waitText(UAV1, re, 5000);
        } catch {
          t.diagnostic(`${action} not taken (${(await hook(p3, () => window.__phui.feedback('hardware'))).text}): ${await text(UAV1)}`);
        }
      }
      assert.fail(`${action} never taken: ${await text(UAV1)}`);
    };
    try {
      await p3.goto(`${hw.url}?token=${TOKEN}`);
      await waitHook(p3, () => window.__phui?.control().control === true);
      await p3.selectOption('select[name=vehicle]', 'uav1');
      // nothing answers the link yet: shown unhealthy, the switch is not offered, kill is
      await waitText(UAV1, /^uav1: sim · ✗/);
      assert.equal(await text('[data-status=backends] [data-vehicle=uav2]'), 'uav2: sim');
      assert.equal(await p3.locator('fieldset[data-section=hardware]').isVisible(), true);
      assert.equal(await p3.locator('[data-action=backend_hardware]').isDisabled(), true);
      assert.equal(await p3.locator('[data-action=arm]').isDisabled(), true);
      assert.equal(await p3.locator('[data-action=kill]').isDisabled(), false);
      assert.match(await text('[data-status=hardware_why]'), /link not healthy/);
      await shot(p3, '09-hardware-unhealthy.png');

      emu = spawn(BIN, ['emulate-vehicle', '--udp', `127.0.0.1:${ports[1]}`, '--mocap', `127.0.0.1:${ports[2]}`, '--listen', '0', '--quiet'], { stdio: 'ignore' });
      await waitText(UAV1, /^uav1: sim · ok · hb/);
      await switchTo('backend_hardware', /^uav1: hardware/);
      assert.equal((await hook(p3, () => window.__phui.description())).vehicles.find((v) => v.name === 'uav1').backend, 'hardware');
      // Wall-clock processes on a loaded machine: a stall of the emulator (> 0.2 s without
      // a pose) is a real pose loss, and the link lands the vehicle. Either way the page
      // must show what the link reports; a failsafe latched before the arm is recovered
      // from as an operator would (kill, to sim, to hardware).
      const outcomeOf = async () =>
        (
          await p3.waitForFunction(
            (sel) => {
              const s = document.querySelector(sel)?.textContent ?? '';
              if (window.__phui.feedback('hardware')?.error) return 'refused';
              if (/ · (LAND|HOLD)/.test(s)) return 'failsafe';
              if (/armed · offboard/.test(s) && window.__phui.scene().vehicles.find((v) => v.name === 'uav1')?.position[2] > 0.3) return 'flying';
              return false;
            },
            UAV1,
            { timeout: 20_000, polling: 100 },
          )
        ).jsonValue();
      let outcome = null;
      for (let attempt = 0; attempt < 4 && !outcome; attempt++) {
        if (attempt > 0) {
          t.diagnostic(`arm not offered (attempt ${attempt}): ${await text(UAV1)}`);
          await click('kill');
          await switchTo('backend_sim', /^uav1: sim/);
          await switchTo('backend_hardware', /^uav1: hardware/);
        }
        try {
          await enabled('arm', 5000);
          await p3.click('[data-action=arm]', { timeout: 2000 });
        } catch {
          continue;
        }
        outcome = await outcomeOf().catch(() => null);
      }
      assert.ok(outcome, `no outcome of arm: ${await text(UAV1)}`);
      if (outcome === 'flying') {
        assert.equal(await p3.locator('[data-action=backend_sim]').isDisabled(), true); // armed: land or kill first
        await shot(p3, '10-hardware-flying.png');
        // the autopilot refuses to disarm in flight: the refusal is shown
        await click('disarm');
        await waitText('[data-status=error]', /uav1 command_rejected component_arm_disarm/);
      } else if (outcome === 'refused') {
        const fb = await hook(p3, () => window.__phui.feedback('hardware'));
        t.diagnostic(`arm refused (the link stalled on this loaded machine): ${fb.text}`);
        assert.match(fb.text, /^failed: arm: refused \(/); // shown next to the buttons
      } else {
        t.diagnostic(`a link failsafe interrupted the flight (real-time stall on this machine): ${await text(UAV1)}`);
        await waitText('[data-status=error]', /uav1 (pose_lost|link_lost|hold_entered|land_entered)/);
      }
      await click('kill');
      await waitText(UAV1, /^uav1: hardware .*KILLED/);
      assert.equal(await p3.locator('[data-action=arm]').isDisabled(), true);
      await switchTo('backend_sim', /^uav1: sim/);
      await shot(p3, '11-hardware-back-to-sim.png');
    } finally {
      emu?.kill('SIGKILL');
      await p3.close();
      await hw.stop();
    }
  });

  test('the page reconnects by itself when the server restarts, control included', async () => {
    const port = server.port;
    await server.stop();
    await waitHook(page, () => window.__phui.connection().state !== 'open', undefined, 10_000);
    assert.equal((await hook(page, () => window.__phui.control())).control, false);
    await page.waitForTimeout(1200);
    await shot(page, '07-disconnected.png');
    server = await startServer({ port });
    await waitHook(page, () => window.__phui.connection().state === 'open', undefined, 20_000);
    await waitHook(page, () => window.__phui.control().control === true, undefined, 10_000);
    const d = await hook(page, () => window.__phui.description());
    await waitHook(page, (n) => window.__phui.scene().vehicles.filter((v) => v.visible).length === n, d.vehicles.length);
    await shot(page, '08-reconnected.png');
    assert.deepEqual(pageErrors, [], 'no uncaught errors in the page');
  });
});

function rotate([w, x, y, z], v) {
  const tx = 2 * (y * v[2] - z * v[1]), ty = 2 * (z * v[0] - x * v[2]), tz = 2 * (x * v[1] - y * v[0]);
  return [v[0] + w * tx + (y * tz - z * ty), v[1] + w * ty + (z * tx - x * tz), v[2] + w * tz + (x * ty - y * tx)];
}
function dot(a, b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
