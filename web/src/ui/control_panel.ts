// ControlPanel: the sidebar — token, vehicle selection and view options, the hardware
// link of the selected vehicle (switch sim/hardware, arm, disarm, land, kill; shown only
// for a vehicle with a link), pushes, live tuning (σ, δ, μ, t_f, K_I, w, solver,
// feedforward), trajectory, wind, world.
// Every control that changes the world goes through AppApi.send and shows the server's
// refusal next to itself. Without control (no token) the control sections are disabled:
// the page is a read-only viewer.
import scenarios from 'virtual:phui-scenarios';
import * as cmd from '../protocol/commands';
import { hardwareButtons, linkSummary, vehicleBackends, type HardwareButtons } from '../state/hardware';
import { nearestSensor } from '../state/ring_geometry';
import { patchFor, TUNABLES, valueIn, type Tunable } from '../state/tunables';
import type { AppApi } from './app_api';
import { Feedback, fmt, h, numberInput } from './dom';

const DEG = Math.PI / 180;

export class ControlPanel {
  readonly root: HTMLElement;
  readonly feedback = new Map<string, Feedback>();
  private readonly app: AppApi;
  private readonly vehicleSelect: HTMLSelectElement;
  private readonly gated: HTMLFieldSetElement[] = [];
  private readonly accessText: HTMLElement;
  private readonly tokenInput: HTMLInputElement;
  private readonly tuneInputs = new Map<string, { range?: HTMLInputElement; num?: HTMLInputElement; select?: HTMLSelectElement; check?: HTMLInputElement; note: HTMLElement }>();
  private readonly pauseButton: HTMLButtonElement;
  private readonly recordButton: HTMLButtonElement;
  private readonly angleInput: HTMLInputElement;
  private readonly pushInfo: HTMLElement;
  private readonly backendText: HTMLElement;
  private paramsFor: string | null = null;
  private readonly hwSet: HTMLFieldSetElement;
  private readonly hwStatus: HTMLElement;
  private readonly hwWhy: HTMLElement;
  private readonly hwButtons: Record<Exclude<keyof HardwareButtons, 'why'>, HTMLButtonElement>;

  constructor(root: HTMLElement, app: AppApi) {
    this.root = root;
    this.app = app;
    const fb = (name: string) => {
      const f = new Feedback(name);
      this.feedback.set(name, f);
      return f;
    };

    // ---- access ----
    const fAccess = fb('token');
    this.tokenInput = h('input', { type: 'password', name: 'token', placeholder: 'control token', autocomplete: 'off', 'data-control': 'token' });
    this.accessText = h('div', { class: 'hint', 'data-status': 'access' }, 'read-only viewer');
    const unlock = async () => {
      const token = this.tokenInput.value.trim();
      if (!token) {
        fAccess.error('enter the token printed by `phui serve`');
        return;
      }
      const ok = await app.client.authenticate(token);
      if (ok) {
        fAccess.ok('control granted');
        try {
          sessionStorage.setItem('phui.token', token);
        } catch {
          /* storage unavailable */
        }
      } else fAccess.error(app.client.control.error ?? 'not connected: the token is sent when the server is back');
      this.refresh();
    };
    this.tokenInput.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') void unlock();
    });
    root.append(
      section('Access', h('div', { class: 'row' }, this.tokenInput, h('button', { type: 'button', 'data-action': 'unlock', onclick: () => void unlock() }, 'Unlock'), h('button', {
        type: 'button',
        'data-action': 'lock',
        title: 'back to a read-only viewer',
        onclick: () => {
          try {
            sessionStorage.removeItem('phui.token');
          } catch {
            /* ignore */
          }
          app.client.dropControl();
          fAccess.clear();
          this.refresh();
        },
      }, 'Lock')), fAccess.el, this.accessText),
    );

    // ---- vehicle and view ----
    this.vehicleSelect = h('select', { name: 'vehicle', 'data-control': 'vehicle', onchange: () => app.select(this.vehicleSelect.value || null) });
    const follow = h('input', { type: 'checkbox', name: 'follow', 'data-control': 'follow', onchange: () => (app.scene.follow = follow.checked) });
    const truth = h('input', { type: 'checkbox', name: 'show_true', checked: true, 'data-control': 'show_true', onchange: () => (app.scene.showTrue = truth.checked) });
    const windowSel = h('select', { name: 'plot_window', 'data-control': 'plot_window', onchange: () => app.setPlotWindow(Number(windowSel.value)) });
    for (const s of [10, 20, 30, 60]) windowSel.append(h('option', { value: s, selected: s === 20 }, `${s} s`));
    this.backendText = h('div', { class: 'hint', 'data-status': 'backend' });
    root.append(
      section(
        'Vehicle',
        h('div', { class: 'row' }, this.vehicleSelect, h('button', { type: 'button', onclick: () => app.scene.frame(app.model.selected), title: 'put the camera on the vehicle' }, 'Frame'), h('button', { type: 'button', onclick: () => app.scene.frameAll(), title: 'show every vehicle' }, 'All')),
        h('label', { class: 'row' }, follow, 'follow with the camera'),
        h('label', { class: 'row' }, truth, h('span', { class: 'swatch', style: 'background:#9e9e9e' }), 'true external force'),
        h('div', { class: 'row legend' }, h('span', { class: 'swatch', style: 'background:#e53935' }), 'F̂_int', h('span', { class: 'swatch', style: 'background:#2e7d32' }), 'F̂_dis', h('span', { class: 'swatch', style: 'background:#29b6f6' }), 'p_d', h('span', { class: 'swatch', style: 'background:#ffa726' }), 'p_a', h('span', { class: 'swatch', style: 'background:#eceff1' }), 'flown'),
        h('label', { class: 'row' }, 'plot window ', windowSel),
        this.backendText,
      ),
    );

    // ---- push ----
    const fPush = fb('push');
    const force = slider('force_N', 'force', 'N', app.push.force_N, 0.2, 20, 0.1, (v) => (app.push.force_N = v));
    const duration = slider('duration_s', 'duration', 's', app.push.duration_s, 0.1, 10, 0.1, (v) => (app.push.duration_s = v));
    const speed = slider('impact_speed_mps', 'impact v', 'm/s', app.push.impact_speed_mps, 0.1, 5, 0.1, (v) => (app.push.impact_speed_mps = v));
    this.angleInput = numberInput('angle_deg', 0, 1);
    this.angleInput.addEventListener('change', () => {
      app.push.angle_rad = Number(this.angleInput.value) * DEG;
      this.showPushAngle();
    });
    const followPush = h('input', { type: 'checkbox', name: 'push_follow', checked: app.push.follow, 'data-control': 'push_follow', onchange: () => (app.push.follow = followPush.checked) });
    this.pushInfo = h('div', { class: 'hint', 'data-status': 'push' });
    const vehicle = () => app.model.selected;
    const needVehicle = (f: Feedback) => {
      if (!vehicle()) f.error('select a vehicle first');
      return vehicle();
    };

    // ---- hardware (the selected vehicle's link) ----
    const fHw = fb('hardware');
    this.hwStatus = h('div', { class: 'hint hw-status', 'data-status': 'hardware' });
    this.hwWhy = h('div', { class: 'hint', 'data-status': 'hardware_why' });
    const hwButton = (action: string, label: string, title: string, make: (v: string) => ReturnType<typeof cmd.backend>, ask?: (v: string) => string) =>
      h('button', {
        type: 'button',
        'data-action': action,
        title,
        onclick: () => {
          const v = needVehicle(fHw);
          if (!v || (ask && !confirm(ask(v)))) return;
          const req = make(v);
          void app.send(String(req.op), req, fHw);
        },
      }, label);
    this.hwButtons = {
      toHardware: hwButton('backend_hardware', 'To hardware', 'fly the real vehicle (only with a healthy link); its simulated twin leaves the physics', (v) => cmd.backend(v, 'hardware')),
      toSim: hwButton('backend_sim', 'To sim', 'back to the simulated plant (only when disarmed)', (v) => cmd.backend(v, 'sim')),
      arm: hwButton('arm', 'Arm', 'offboard, then arm: the vehicle takes off to 1 m above where it is', (v) => cmd.hardware('arm', v), (v) => `Arm the real vehicle "${v}"? It takes off to 1 m.`),
      disarm: hwButton('disarm', 'Disarm', 'disarm (refused by the autopilot in flight: land or kill)', (v) => cmd.hardware('disarm', v)),
      land: hwButton('hw_land', 'Land', 'land where it is (latched until switched again)', (v) => cmd.hardware('land', v)),
      kill: hwButton('kill', 'Kill', 'stop the motors now (force disarm, even in flight)', (v) => cmd.hardware('kill', v)),
    };
    const hb = this.hwButtons;
    this.hwSet = gatedSet('Hardware', this.hwStatus, h('div', { class: 'row' }, hb.toHardware, hb.toSim), h('div', { class: 'row' }, hb.arm, hb.disarm, hb.land, hb.kill), this.hwWhy, fHw.el);
    this.hwSet.hidden = true;
    this.gated.push(this.hwSet);
    root.append(this.hwSet);

    const fsPush = gatedSet(
      'Push',
      h('div', { class: 'hint' }, 'Click a point of a ring to push there; press and hold to push continuously.'),
      force.row,
      duration.row,
      speed.row,
      h('label', { class: 'row' }, 'ring angle ', this.angleInput, ' °'),
      h('label', { class: 'row' }, followPush, 'hand follows the ring point'),
      h(
        'div',
        { class: 'row' },
        h('button', {
          type: 'button',
          'data-action': 'push',
          onclick: () => {
            const v = needVehicle(fPush);
            if (v) void app.send('push', cmd.push(v, app.push.angle_rad, app.push.force_N, app.push.duration_s, app.push.follow), fPush);
          },
        }, 'Push'),
        h('button', {
          type: 'button',
          'data-action': 'impact',
          onclick: () => {
            const v = needVehicle(fPush);
            if (v) void app.send('impact', cmd.impact(v, app.push.angle_rad, app.push.impact_speed_mps), fPush);
          },
        }, 'Impact'),
        h('button', {
          type: 'button',
          'data-action': 'clear',
          title: 'every hand lets go of this vehicle, and its constant forces and weights are removed',
          onclick: () => {
            const v = needVehicle(fPush);
            if (!v) return;
            void app.letGo(v, app.push.angle_rad, fPush).then(() => app.send('clear', cmd.clearDisturbances(v), fPush));
          },
        }, 'Clear'),
      ),
      fPush.el,
      this.pushInfo,
    );
    this.gated.push(fsPush);
    root.append(fsPush);

    // ---- tuning ----
    const tuneRows: HTMLElement[] = [];
    for (const t of TUNABLES) tuneRows.push(this.tuneRow(t, fb(`param:${t.key}`)));
    const fsTune = gatedSet(
      'Tuning (set_params)',
      ...tuneRows,
      h('div', { class: 'row' }, h('button', { type: 'button', 'data-action': 'reload_params', onclick: () => void this.loadParams(true) }, 'Reload from server')),
    );
    this.gated.push(fsTune);
    root.append(fsTune);

    // ---- trajectory ----
    const fTraj = fb('trajectory');
    const height = numberInput('hover_z', 1.0, 0.1, 0, 10);
    const diameter = numberInput('circle_diameter', 1.0, 0.1, 0.1, 100);
    const cSpeed = numberInput('circle_speed', 0.3, 0.05, 0.05, 5);
    const cw = h('input', { type: 'checkbox', name: 'circle_cw', 'data-control': 'circle_cw' });
    const here = () => {
      const v = vehicle();
      const w = app.model.world?.vehicles.find((x) => x.name === v);
      return w ? w.p_W_m : ([0, 0, 1] as [number, number, number]);
    };
    const fsTraj = gatedSet(
      'Trajectory',
      h('div', { class: 'row' }, h('button', {
        type: 'button',
        'data-action': 'hover',
        onclick: () => {
          const v = needVehicle(fTraj);
          const p = here();
          if (v) void app.send('trajectory', cmd.hover(v, [p[0], p[1], Number(height.value)]), fTraj);
        },
      }, 'Hover'), ' here at z ', height, ' m'),
      h('div', { class: 'row' }, h('button', {
        type: 'button',
        'data-action': 'circle',
        onclick: () => {
          const v = needVehicle(fTraj);
          const p = here();
          if (v) void app.send('trajectory', cmd.circle(v, [p[0], p[1], Math.max(0.3, p[2])], Number(diameter.value), Number(cSpeed.value), cw.checked), fTraj);
        },
      }, 'Circle'), ' ⌀ ', diameter, ' m at ', cSpeed, ' m/s'),
      h('label', { class: 'row' }, cw, 'clockwise'),
      h('div', { class: 'row' }, h('button', {
        type: 'button',
        'data-action': 'land',
        onclick: () => {
          const v = needVehicle(fTraj);
          if (v) void app.send('trajectory', cmd.land(v), fTraj);
        },
      }, 'Land')),
      fTraj.el,
    );
    this.gated.push(fsTraj);
    root.append(fsTraj);

    // ---- wind ----
    const fWind = fb('wind');
    const windOn = h('input', { type: 'checkbox', name: 'wind_on', 'data-control': 'wind_on' });
    const windDir = numberInput('wind_dir_deg', 0, 5);
    const sendWind = () => void app.send('wind', cmd.wind(windOn.checked, windStrength.value(), Number(windDir.value)), fWind);
    const windStrength = slider('wind_mps', 'strength', 'm/s', 2, 0, 10, 0.1, () => windOn.checked && sendWind(), 'change');
    windOn.addEventListener('change', sendWind);
    windDir.addEventListener('change', () => windOn.checked && sendWind());
    const fsWind = gatedSet('Wind', h('label', { class: 'row' }, windOn, 'wind on'), windStrength.row, h('label', { class: 'row' }, 'toward ', windDir, ' ° (0 = +x_W)'), fWind.el);
    this.gated.push(fsWind);
    root.append(fsWind);

    // ---- world ----
    const fWorld = fb('world');
    this.pauseButton = h('button', {
      type: 'button',
      'data-action': 'pause',
      onclick: () => void app.send('world', cmd.world(app.model.status?.paused ? 'resume' : 'pause'), fWorld),
    }, 'Pause');
    const steps = numberInput('steps', 10, 1, 1, 100000);
    const speedSel = h('select', { name: 'speed', 'data-control': 'speed', onchange: () => void app.send('world', cmd.world('speed', Number(speedSel.value)), fWorld) });
    for (const s of [0.1, 0.25, 0.5, 1, 2, 5, 10]) speedSel.append(h('option', { value: s, selected: s === 1 }, `${s}×`));
    const scenarioSel = h('select', { name: 'scenario', 'data-control': 'scenario' });
    for (const s of scenarios) scenarioSel.append(h('option', { value: s }, s));
    if (scenarios.length === 0) scenarioSel.append(h('option', { value: '' }, '(no shipped scenarios)'));
    this.recordButton = h('button', {
      type: 'button',
      'data-action': 'record',
      onclick: () => void app.send('record', cmd.record(!app.model.status?.recording), fWorld),
    }, 'Record');
    const fsWorld = gatedSet(
      'World',
      h('div', { class: 'row' }, this.pauseButton, h('button', { type: 'button', 'data-action': 'step', onclick: () => void app.send('world', cmd.world('step', Number(steps.value)), fWorld) }, 'Step'), steps, ' steps'),
      h('label', { class: 'row' }, 'speed ', speedSel),
      h('div', { class: 'row' }, h('button', {
        type: 'button',
        'data-action': 'reset',
        onclick: () => {
          if (confirm('Reset the world to the start of its scenario?')) void app.send('world', cmd.world('reset'), fWorld);
        },
      }, 'Reset'), this.recordButton),
      h('div', { class: 'row' }, scenarioSel, h('button', {
        type: 'button',
        'data-action': 'load',
        onclick: () => {
          if (!scenarioSel.value) fWorld.error('no scenario to load');
          else void app.send('world', cmd.world('load', scenarioSel.value), fWorld);
        },
      }, 'Load')),
      fWorld.el,
    );
    this.gated.push(fsWorld);
    root.append(fsWorld);
    this.refresh();
  }

  // The Hardware section follows the selected vehicle's link (called with the status bar,
  // a few times a second): hidden without a link, buttons enabled as the server's rules allow.
  refreshHardware(): void {
    const app = this.app;
    const sel = app.model.selected;
    const st = app.mode() === 'replay' ? undefined : vehicleBackends(app.model.description, app.model.world).find((x) => x.name === sel);
    this.hwSet.hidden = !st?.hasLink;
    if (!st?.hasLink) return;
    const b = hardwareButtons(st, app.canControl());
    for (const [k, el] of Object.entries(this.hwButtons)) el.disabled = !b[k as Exclude<keyof HardwareButtons, 'why'>];
    const d = app.model.vehicle(st.name)?.hardware;
    this.hwStatus.textContent = `${st.name} on ${st.backend} · ${st.link ? linkSummary(st.link) : 'no link status yet'}${d ? ` · ${d.link}, pose ${d.pose_source}` : ''}`;
    this.hwStatus.dataset.backend = st.backend;
    this.hwStatus.dataset.healthy = String(st.healthy);
    this.hwWhy.textContent = b.why;
  }

  // A hardware op refused when the world applied it (command_failed event).
  hardwareRefused(message: string): void {
    this.feedback.get('hardware')?.error(message);
  }

  // Restores a token kept for this tab (or given in the URL) and presents it.
  async restoreToken(token: string | null): Promise<void> {
    if (!token) return;
    this.tokenInput.value = token;
    await this.app.client.authenticate(token);
    this.refresh();
  }

  showPushAngle(sensor?: number | null): void {
    const a = this.app.push.angle_rad / DEG;
    this.angleInput.value = a.toFixed(1);
    const v = this.app.model.selected ? this.app.model.vehicle(this.app.model.selected) : undefined;
    const near = sensor ?? (v ? nearestSensor(v.ring, this.app.push.angle_rad) : null);
    this.pushInfo.textContent = `ring angle ${a.toFixed(1)}°${near ? ` (nearest button s${near})` : ''}`;
  }

  // Called when the connection, control, description, selection or world status changed.
  refresh(): void {
    const app = this.app;
    const control = app.canControl();
    const replay = app.mode() === 'replay';
    for (const fs of this.gated) fs.disabled = !control || replay;
    const c = app.client.control;
    this.accessText.textContent = replay
      ? 'replay: controls are off'
      : control
        ? 'control granted: pushes and tuning are live'
        : c.error
          ? `read-only viewer (${c.error})`
          : 'read-only viewer: enter the token to control';
    this.accessText.dataset.control = String(control);
    // vehicles (of the replayed run while replaying)
    const list = app.vehicles();
    const names = list.map((v) => v.name);
    const current = [...this.vehicleSelect.options].map((o) => o.value);
    if (current.join('\n') !== names.join('\n')) {
      this.vehicleSelect.innerHTML = '';
      for (const n of names) this.vehicleSelect.append(h('option', { value: n }, n));
    }
    const sel = app.selected();
    if (sel) this.vehicleSelect.value = sel;
    const v = list.find((x) => x.name === sel);
    this.backendText.textContent = v
      ? `${v.name}: ${v.ring.sensors.length} sensors on a ${fmt(v.ring.radius_m, 2)} m ring, ${fmt(v.mass_kg, 2)} kg, backend ${replay ? 'replay' : (v.backend ?? 'sim')}`
      : '';
    const st = app.model.status;
    this.pauseButton.textContent = st?.paused ? 'Resume' : 'Pause';
    this.pauseButton.dataset.action = st?.paused ? 'resume' : 'pause';
    this.recordButton.textContent = st?.recording ? 'Stop recording' : 'Record';
    // get_params is an observation: a read-only viewer sees the values too
    if (!replay && app.client.status.state === 'open' && app.model.selected && this.paramsFor !== app.model.selected) void this.loadParams(false);
    this.refreshHardware();
  }

  // Fills the tuning controls with the selected vehicle's parameters (get_params).
  async loadParams(force: boolean): Promise<void> {
    const name = this.app.model.selected;
    if (!name || (!force && this.paramsFor === name)) return;
    this.paramsFor = name;
    const r = await this.app.send('get_params', cmd.getParams(name), this.feedback.get('param:sigma') ?? null);
    if (!r || this.app.model.selected !== name) return;
    for (const t of TUNABLES) {
      const ui = this.tuneInputs.get(t.key)!;
      const v = valueIn(r.params, t.key);
      if (!v) continue;
      if (ui.range && typeof v.value === 'number') ui.range.value = String(v.value);
      if (ui.num && typeof v.value === 'number') ui.num.value = String(v.value);
      if (ui.select && typeof v.value === 'string') ui.select.value = v.value;
      if (ui.check && typeof v.value === 'boolean') ui.check.checked = v.value;
      ui.note.textContent = v.uniform ? '' : ' (axes differ; sets all)';
    }
  }

  // The parameters changed elsewhere (world_changed): re-read them.
  invalidateParams(): void {
    this.paramsFor = null;
    this.refresh();
  }

  private tuneRow(t: Tunable, f: Feedback): HTMLElement {
    const app = this.app;
    const note = h('span', { class: 'hint' });
    const apply = async (value: number | string | boolean) => {
      const v = app.model.selected;
      if (!v) {
        f.error('select a vehicle first');
        return;
      }
      const r = await app.send('set_params', cmd.setParams(v, patchFor(t.key, value)), f);
      if (!r) void this.loadParams(true); // show what the vehicle really has
    };
    if (t.kind === 'number') {
      const range = h('input', { type: 'range', name: `param_${t.key}_range`, min: t.min, max: t.max, step: t.step, 'data-control': `param:${t.key}:range` });
      const num = numberInput(`param_${t.key}`, t.min, t.step);
      num.dataset.control = `param:${t.key}`;
      range.addEventListener('input', () => (num.value = range.value));
      range.addEventListener('change', () => void apply(Number(range.value)));
      num.addEventListener('change', () => {
        const x = Number(num.value);
        if (num.value.trim() === '' || !Number.isFinite(x)) {
          f.error(`${t.label}: enter a number`);
          return;
        }
        range.value = num.value;
        void apply(x); // sent as typed: the server judges the range
      });
      this.tuneInputs.set(t.key, { range, num, note });
      return h('div', { class: 'tune', title: t.paper }, h('div', { class: 'row' }, h('span', { class: 'tune-label' }, t.label), range, num, h('span', { class: 'unit' }, t.unit), note), f.el);
    }
    if (t.kind === 'choice') {
      const select = h('select', { name: `param_${t.key}`, 'data-control': `param:${t.key}` });
      for (const c of t.choices) select.append(h('option', { value: c }, c));
      select.addEventListener('change', () => void apply(select.value));
      this.tuneInputs.set(t.key, { select, note });
      return h('div', { class: 'tune', title: t.paper }, h('div', { class: 'row' }, h('span', { class: 'tune-label' }, t.label), select, note), f.el);
    }
    const check = h('input', { type: 'checkbox', name: `param_${t.key}`, 'data-control': `param:${t.key}` });
    check.addEventListener('change', () => void apply(check.checked));
    this.tuneInputs.set(t.key, { check, note });
    return h('div', { class: 'tune', title: t.paper }, h('label', { class: 'row' }, check, `${t.label} (−F̂_dis, −τ̂_dis)`, note), f.el);
  }
}

function section(title: string, ...children: (Node | string)[]): HTMLElement {
  return h('section', { class: 'panel' }, h('h3', {}, title), ...children);
}

function gatedSet(title: string, ...children: (Node | string)[]): HTMLFieldSetElement {
  return h('fieldset', { class: 'panel', 'data-section': title.split(' ')[0].toLowerCase() }, h('legend', {}, title), ...children);
}

function slider(name: string, label: string, unit: string, value: number, min: number, max: number, step: number, onValue: (v: number) => void, event: 'input' | 'change' = 'input') {
  const range = h('input', { type: 'range', name: `${name}_range`, min, max, step, value, 'data-control': `${name}:range` });
  const num = numberInput(name, value, step, min, max);
  range.addEventListener('input', () => {
    num.value = range.value;
    if (event === 'input') onValue(Number(range.value));
  });
  range.addEventListener('change', () => onValue(Number(range.value)));
  num.addEventListener('change', () => {
    const x = Number(num.value);
    if (Number.isFinite(x)) {
      range.value = String(x);
      onValue(x);
    }
  });
  return {
    row: h('div', { class: 'row' }, h('span', { class: 'tune-label' }, label), range, num, h('span', { class: 'unit' }, unit)),
    value: () => Number(num.value),
  };
}
