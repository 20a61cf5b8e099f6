// App: wires the protocol client, the live model, the 3D view, the plots and the panels.
//   (server messages) => model => (each animation frame) scene + plots + status
//   (pointer on the 3D view) => select / push at the clicked ring point / hold to push
//   (replay panel) => the same scene and plots from a recorded run
import * as cmd from '../protocol/commands';
import { PhuiClient, ProtocolRefusal } from '../protocol/client';
import { vehicleChannel, type OkReply, type Request, type VehicleDescription, type WorldDescription } from '../protocol/messages';
import { PlotPanel } from '../plots/plot_panel';
import { SceneView } from '../scene/scene_view';
import { PLOT_COLUMNS } from '../state/plot_rows';
import { describeLinkEvent, vehicleBackends } from '../state/hardware';
import type { ReplayRun } from '../state/replay';
import { PathBuffer, SeriesBuffer } from '../state/ring_buffer';
import type { AvatarVisual, VehicleVisual } from '../state/visuals';
import { LiveModel, type Trails } from '../state/world_model';
import type { AppApi, PushSettings } from './app_api';
import { ControlPanel } from './control_panel';
import { installDebugHook } from './debug_hook';
import { Feedback, h } from './dom';
import { ReplayPanel } from './replay_panel';
import { StatusBar } from './status_bar';

const SELECTED_RATE_HZ = 50; // vehicle channel of the selected vehicle (plots)
const OTHER_RATE_HZ = 10; // other vehicles (force arrows, desired point)
const WORLD_RATE_HZ = 30;
const PLOT_PERIOD_MS = 100; // plots redraw at most 10 times a second
const HOLD_MS = 300; // a press on a ring longer than this is a continuous push
const HOLD_DURATION_S = 60; // the longest push the server accepts; ended on release
const RELEASE_FORCE_N = 0.05; // below any button's activation force (0.5 N default)
const SERIES_CAPACITY = 3000; // 60 s at 50 Hz
const TRAIL_CAPACITY = 1500;

interface Press {
  vehicle: string;
  angle_rad: number;
  x: number;
  y: number;
  ring: boolean;
  timer: ReturnType<typeof setTimeout> | null;
  holding: boolean;
  avatar: string | null;
}

export class App implements AppApi {
  readonly client: PhuiClient;
  readonly model = new LiveModel({ series_capacity: SERIES_CAPACITY, path_capacity: TRAIL_CAPACITY });
  readonly scene: SceneView;
  readonly push: PushSettings = { force_N: 2, duration_s: 1.5, impact_speed_mps: 1, angle_rad: 0, follow: true };
  private readonly plots: PlotPanel;
  private readonly status: StatusBar;
  private readonly controls: ControlPanel;
  private readonly replayPanel: ReplayPanel;
  private readonly eventsEl: HTMLElement;
  private mode_: 'live' | 'replay' = 'live';
  private replaySelected: string | null = null;
  private readonly replaySeries = new SeriesBuffer(PLOT_COLUMNS, SERIES_CAPACITY);
  private readonly replayTrails = new Map<string, Trails>();
  private replayVersionDrawn = -1;
  private replayVisuals: VehicleVisual[] = [];
  private replayAvatars: AvatarVisual[] = [];
  private replayFramePending = false;
  private press: Press | null = null;
  private frames = 0;
  private fpsWindow: number[] = [];
  private lastFrame = 0;
  private lastPlot = 0;
  private lastStatus = 0;
  private lastEventsShown = -1;
  private liveVisuals: VehicleVisual[] = [];
  private liveVersions = [-1, -1];
  private framedEpoch: string | null = null; // camera framed for this world (scenario + epoch)
  private readonly timing = { update_ms: 0, render_ms: 0, plots_ms: 0 }; // moving averages

  constructor(root: HTMLElement, wsUrl: string) {
    const statusEl = h('header', { class: 'statusbar' });
    const side = h('aside', { class: 'sidebar' });
    const view = h('main', { class: 'view' });
    const plotsEl = h('div', { class: 'plots', 'data-region': 'plots' });
    this.eventsEl = h('div', { class: 'events-list', 'data-status': 'events' });
    const right = h('section', { class: 'right' }, plotsEl, h('div', { class: 'panel events' }, h('h3', {}, 'Events'), this.eventsEl));
    root.append(statusEl, h('div', { class: 'body' }, side, view, right));

    this.client = new PhuiClient({ url: wsUrl });
    this.scene = new SceneView(view, TRAIL_CAPACITY);
    this.plots = new PlotPanel(plotsEl, SERIES_CAPACITY);
    this.status = new StatusBar(statusEl);
    this.controls = new ControlPanel(side, this);
    this.replayPanel = new ReplayPanel(side, this);
    view.append(h('div', { class: 'view-hint' }, 'drag: orbit · right-drag: pan · wheel: zoom · click a vehicle: select · click its ring: push'));

    this.wireClient();
    this.wirePointer();
    this.installHook();
  }

  start(token: string | null): void {
    this.client.start();
    void this.controls.restoreToken(token);
    const loop = (now: number) => {
      this.frame(now);
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  // ---- AppApi ----

  async send(source: string, req: Request, fb: Feedback | null): Promise<OkReply | null> {
    try {
      const r = await this.client.request(req);
      fb?.ok();
      return r;
    } catch (e) {
      const err = e instanceof ProtocolRefusal ? e : new ProtocolRefusal(String(req.op), { code: 'failed', message: String(e) });
      fb?.error(`${err.code}: ${err.message}`);
      this.model.addError(source, err.code, err.message);
      return null;
    }
  }

  select(name: string | null): void {
    if (this.mode_ === 'replay') {
      if (name) this.selectReplayVehicle(name);
      return;
    }
    if (!this.model.select(name)) return;
    this.scene.setSelected(name);
    const v = name ? this.model.vehicle(name) : undefined;
    this.plots.setSensorCount(v ? v.ring.sensors.length : 0);
    this.updateSubscriptions();
    this.plots.update(name ? this.model.seriesOf(name) : null, this.model.seriesVersion, true);
    this.controls.refresh();
  }

  selected(): string | null {
    return this.mode_ === 'replay' ? this.replaySelected : this.model.selected;
  }

  vehicles(): VehicleDescription[] {
    return this.mode_ === 'replay' ? (this.replayPanel.run?.descriptions() ?? []) : (this.model.description?.vehicles ?? []);
  }

  setPlotWindow(s: number): void {
    this.plots.window_s = s;
    this.replayVersionDrawn = -1;
    this.plots.update(this.currentSeries(), -1, true);
  }

  mode(): 'live' | 'replay' {
    return this.mode_;
  }

  canControl(): boolean {
    return this.client.control.control && this.client.status.state === 'open';
  }

  // ---- replay host ----

  startReplay(run: ReplayRun): void {
    this.mode_ = 'replay';
    this.endPress();
    this.scene.setVehicles(run.descriptions());
    this.replayTrails.clear();
    for (const v of run.vehicles)
      this.replayTrails.set(v.name, { flown: new PathBuffer(TRAIL_CAPACITY, 0.005), reference: new PathBuffer(TRAIL_CAPACITY, 0.005), desired: new PathBuffer(TRAIL_CAPACITY, 0.005) });
    this.selectReplayVehicle(run.vehicles[0].name);
    this.replayFramePending = true; // once the first replayed frame is drawn
    this.controls.refresh();
  }

  stopReplay(): void {
    this.mode_ = 'live';
    this.framedEpoch = null; // show the live world again
    this.scene.setVehicles(this.model.description?.vehicles ?? []);
    this.scene.setSelected(this.model.selected);
    const v = this.model.selected ? this.model.vehicle(this.model.selected) : undefined;
    this.plots.setSensorCount(v ? v.ring.sensors.length : 8);
    this.liveVersions = [-1, -1];
    this.plots.update(this.currentSeries(), -1, true);
    this.controls.refresh();
  }

  selectReplayVehicle(name: string): void {
    const run = this.replayPanel.run;
    const v = run?.vehicle(name);
    if (!run || !v) return;
    this.replaySelected = name;
    this.scene.setSelected(name);
    this.controls.refresh();
    this.plots.setSensorCount(v.description.ring.sensors.length);
    this.replayVersionDrawn = -1;
  }

  // ---- wiring ----

  private wireClient(): void {
    const c = this.client;
    c.on('status', (s) => {
      this.status.setConnection(s, this.mode_);
      if (s.state !== 'open') this.endPress();
      this.controls.refresh();
    });
    c.on('hello', (hello) => {
      this.status.setServer(`${hello.server.name} ${hello.server.version} · ${hello.world.scenario || 'no scenario'}`);
      this.applyDescription(hello.world);
      if (!this.model.status)
        this.model.status = { ...hello.status, epoch: -1, realtime_factor: NaN, behind: false };
      void c.subscribe('world', Math.min(WORLD_RATE_HZ, hello.limits.max_rate_Hz));
      void c.subscribe('events', 100);
      this.updateSubscriptions();
      this.controls.invalidateParams();
    });
    c.on('world_changed', (m) => {
      const h = c.hello;
      if (h) this.status.setServer(`${h.server.name} ${h.server.version} · ${m.world.scenario || 'no scenario'}`);
      this.applyDescription(m.world);
      this.updateSubscriptions();
      this.controls.invalidateParams();
    });
    c.on('telemetry', (m) => {
      if (m.channel === 'world') this.model.applyWorld(m.data as never);
      else if (m.channel.startsWith('vehicle/')) this.model.applyVehicle(m.data as never);
    });
    c.on('events', (m) => {
      this.model.applyEvents(m.events, m.dropped);
      // a hardware op refused on the world thread: next to the hardware buttons too
      for (const e of m.events)
        if (e.type === 'command_failed' && typeof e.op === 'string' && cmd.HARDWARE_OPS.includes(e.op) && e.error) this.controls.hardwareRefused(`${e.error.code}: ${e.error.message}`);
    });
    c.on('server_error', (e) => this.model.addError(e.op ? `server (${e.op})` : 'server', e.error.code, e.error.message));
    c.on('control', () => this.controls.refresh());
  }

  private applyDescription(d: WorldDescription): void {
    this.model.setDescription(d);
    if (this.mode_ === 'live') {
      this.scene.setVehicles(d.vehicles);
      this.scene.setSelected(this.model.selected);
      const v: VehicleDescription | undefined = this.model.selected ? this.model.vehicle(this.model.selected) : undefined;
      this.plots.setSensorCount(v ? v.ring.sensors.length : 0);
    }
    this.controls.refresh();
  }

  // the selected vehicle at the plot rate, the others slower; vanished ones dropped
  private updateSubscriptions(): void {
    const h = this.client.hello;
    if (!h) return;
    const max = h.limits.max_rate_Hz;
    const want = new Map<string, number>();
    for (const v of this.model.description?.vehicles ?? [])
      want.set(vehicleChannel(v.name), Math.min(max, v.name === this.model.selected ? SELECTED_RATE_HZ : OTHER_RATE_HZ));
    for (const [ch, rate] of want) if (this.client.subscriptions.get(ch) !== rate) void this.client.subscribe(ch, rate);
    for (const ch of [...this.client.subscriptions.keys()]) if (ch.startsWith('vehicle/') && !want.has(ch)) void this.client.unsubscribe(ch);
  }

  private wirePointer(): void {
    const canvas = this.scene.canvas;
    canvas.addEventListener('pointerdown', (ev) => {
      if (ev.button !== 0) return;
      const hit = this.scene.pick(ev.clientX, ev.clientY);
      if (!hit) return;
      const onRing = hit.kind === 'ring' && this.mode_ === 'live' && this.canControl();
      this.press = { vehicle: hit.vehicle, angle_rad: hit.angle_rad, x: ev.clientX, y: ev.clientY, ring: onRing, timer: null, holding: false, avatar: null };
      if (onRing) {
        this.scene.controls.enabled = false; // pushing, not orbiting
        this.select(hit.vehicle);
        this.push.angle_rad = hit.angle_rad;
        this.controls.showPushAngle(hit.sensor);
        const p = this.press;
        p.timer = setTimeout(() => this.startHold(p), HOLD_MS);
      }
    });
    window.addEventListener('pointerup', (ev) => {
      const p = this.press;
      if (!p) return;
      this.press = null;
      this.scene.controls.enabled = true;
      if (p.timer) clearTimeout(p.timer);
      if (p.ring) {
        if (p.holding) this.stopHold(p);
        else void this.send('push', cmd.push(p.vehicle, p.angle_rad, this.push.force_N, this.push.duration_s, this.push.follow), this.controls.feedback.get('push') ?? null);
      } else if (Math.hypot(ev.clientX - p.x, ev.clientY - p.y) < 5) {
        this.select(p.vehicle); // a click (not an orbit drag) on a vehicle
      }
    });
  }

  private startHold(p: Press): void {
    if (this.press !== p) return;
    p.holding = true;
    p.timer = null;
    void this.send('push', cmd.push(p.vehicle, p.angle_rad, this.push.force_N, HOLD_DURATION_S, true), this.controls.feedback.get('push') ?? null).then((r) => {
      if (r && typeof r.avatar === 'string') p.avatar = r.avatar;
    });
  }

  // ends a continuous push: the hand that pushes this vehicle lets go
  private stopHold(p: Press): void {
    void this.letGo(p.vehicle, p.angle_rad, this.controls.feedback.get('push') ?? null, true);
  }

  // Every hand busy with `vehicle` lets go. Scenario avatars are released by name; the
  // server's operator hand ("op-<vehicle>") is not addressable by the protocol, so its
  // press is interrupted by a new push below the activation force lasting 50 ms (the
  // server replaces the operator hand's action with each push).
  // `ours`: this page just started a press (interrupt the operator hand even if no frame
  // has shown it yet).
  async letGo(vehicle: string, angle_rad: number, fb: Feedback | null, ours = false): Promise<void> {
    const named = new Set((this.model.description?.avatars ?? []).map((a) => a.name));
    const busy = (this.model.world?.avatars ?? []).filter(
      (a) => a.target === vehicle && (a.phase ? a.phase !== 'idle' && a.phase !== 'return' : a.action !== 'none'),
    );
    let operator = ours;
    for (const a of busy) {
      if (named.has(a.name)) await this.send('release', cmd.release(a.name), fb);
      else operator = true;
    }
    if (operator) await this.send('push', cmd.push(vehicle, angle_rad, RELEASE_FORCE_N, 0.05, false), fb);
  }

  private endPress(): void {
    if (!this.press) return;
    if (this.press.timer) clearTimeout(this.press.timer);
    this.press = null;
    this.scene.controls.enabled = true;
  }

  // ---- per frame ----

  private currentSeries(): SeriesBuffer | null {
    if (this.mode_ === 'replay') return this.replaySeries;
    return this.model.selected ? this.model.seriesOf(this.model.selected) : null;
  }

  private frame(now: number): void {
    const dt = this.lastFrame ? Math.min(0.1, (now - this.lastFrame) / 1000) : 0;
    this.lastFrame = now;
    this.frames++;
    this.fpsWindow.push(now);
    while (this.fpsWindow.length && this.fpsWindow[0] < now - 1000) this.fpsWindow.shift();

    if (this.mode_ === 'replay' && this.replayPanel.run) {
      const run = this.replayPanel.run;
      this.replayPanel.tick(dt);
      const changed = this.replayPanel.version !== this.replayVersionDrawn;
      if (changed) {
        const t = this.replayPanel.t;
        this.replayVisuals = run.visualsAt(t);
        this.replayAvatars = run.avatarsAt(t);
        for (const [name, tr] of this.replayTrails) run.fillTrails(name, t, 30, tr);
        if (this.replaySelected) run.fillSeries(this.replaySelected, t, this.plots.window_s, this.replaySeries);
        this.replayVersionDrawn = this.replayPanel.version;
        this.plots.update(this.replaySeries, this.replayPanel.version, true, t);
      }
      this.scene.update(this.replayVisuals, this.replayAvatars, (n) => this.replayTrails.get(n), dt);
      if (this.replayFramePending && this.replayVisuals.length) {
        this.replayFramePending = false;
        if (run.vehicles.length === 1) this.scene.frame(run.vehicles[0].name);
        else this.scene.frameAll();
      }
    } else {
      const m = this.model;
      if (this.liveVersions[0] !== m.worldVersion || this.liveVersions[1] !== m.seriesVersion) {
        this.liveVisuals = m.visuals();
        this.liveVersions = [m.worldVersion, m.seriesVersion];
      }
      const t0 = performance.now();
      this.scene.update(this.liveVisuals, m.avatarVisuals(), (n) => m.trails.get(n), dt);
      this.average('update_ms', performance.now() - t0);
      const key = m.status && m.description ? `${m.description.scenario}#${m.status.epoch}` : null;
      if (key && this.liveVisuals.length && key !== this.framedEpoch) {
        this.framedEpoch = key; // a new world: show all of it once
        this.scene.frameAll();
      }
      if (now - this.lastPlot >= PLOT_PERIOD_MS) {
        this.lastPlot = now;
        const t1 = performance.now();
        this.plots.update(this.currentSeries(), m.seriesVersion);
        this.average('plots_ms', performance.now() - t1);
      }
    }
    const t2 = performance.now();
    this.scene.render();
    this.average('render_ms', performance.now() - t2);

    if (now - this.lastStatus >= 250) {
      this.lastStatus = now;
      this.refreshStatus();
    }
  }

  private average(key: keyof App['timing'], ms: number): void {
    this.timing[key] += 0.05 * (ms - this.timing[key]);
  }

  private refreshStatus(): void {
    this.status.setConnection(this.client.status, this.mode_);
    this.status.setFps(this.fpsWindow.length);
    const rp = this.replayPanel;
    this.status.setSim(this.model.status, this.mode_ === 'replay' && rp.run ? { t: rp.t, t1: rp.run.t1, playing: rp.playing, speed: rp.speed } : undefined);
    if (this.mode_ === 'replay') this.status.setBackends(vehicleBackends({ vehicles: rp.run?.descriptions() ?? [] }, null, true));
    else this.status.setBackends(vehicleBackends(this.model.description, this.model.world));
    this.controls.refreshHardware();
    this.status.setErrors(this.model.errors.list(), this.model.errors.total);
    if (this.model.events.total !== this.lastEventsShown) {
      this.lastEventsShown = this.model.events.total;
      this.eventsEl.innerHTML = '';
      for (const e of [...this.model.events.list()].slice(-14).reverse()) {
        const what =
          e.type === 'link'
            ? describeLinkEvent(e)
            : [e.vehicle, e.sensor !== undefined ? `s${e.sensor}` : '', e.active !== undefined ? (e.active ? 'on' : 'off') : '', e.message ?? ''].filter(Boolean).join(' ');
        this.eventsEl.append(h('div', { class: 'event' }, `${typeof e.t_s === 'number' ? e.t_s.toFixed(2) : ''} ${e.type} ${what}`));
      }
    }
  }

  private installHook(): void {
    installDebugHook({
      version: 1,
      mode: () => this.mode_,
      connection: () => this.client.status,
      control: () => this.client.control,
      selected: () => this.selected(),
      status: () => (this.model.status ? { ...this.model.status } : null),
      description: () => this.model.description,
      scene: () => this.scene.state(),
      sensorScreenPoint: (v, s) => this.scene.sensorToClient(v, s),
      bodyPointScreenPoint: (v, p) => this.scene.bodyPointToClient(v, p),
      plots: () => this.plots.stats(),
      frames: () => ({ frames: this.frames, now_ms: performance.now(), fps: this.fpsWindow.length, draw_calls: this.scene.renderer.info.render.calls, pixel_ratio: this.scene.pixelRatio, resolution_scale: this.scene.governor?.scale ?? 1, ...this.timing }),
      errors: () => [...this.model.errors.list()],
      feedback: (name) => {
        const f = this.controls.feedback.get(name) ?? (name === 'replay' ? this.replayPanel.feedback : undefined);
        return f ? { text: f.text, error: f.isError } : null;
      },
      replay: () => {
        const r = this.replayPanel.run;
        return r ? { t: this.replayPanel.t, t0: r.t0, t1: r.t1, vehicles: r.vehicles.map((v) => v.name) } : null;
      },
    });
  }
}
