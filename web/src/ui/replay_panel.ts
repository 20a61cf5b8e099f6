// ReplayPanel: open a recorded run directory (directory picker), then play / pause / scrub
// through it with the same 3D view and plots; "live" returns to the server.
//   (picked files) => ReplayRun;  (play, speed, scrub, real dt) => replay time t
import { ReplayError, ReplayRun } from '../state/replay';
import { Feedback, fmt, h } from './dom';

const WANTED = /^(telemetry_.+\.csv|avatars\.csv|events\.jsonl|scenario\.json|summary\.json)$/;

export interface ReplayHost {
  startReplay(run: ReplayRun): void;
  stopReplay(): void;
}

export class ReplayPanel {
  readonly root: HTMLElement;
  readonly feedback = new Feedback('replay');
  run: ReplayRun | null = null;
  t = 0;
  playing = false;
  speed = 1;
  version = 0; // bumped when t or the run changes (the app redraws then)
  private readonly host: ReplayHost;
  private readonly scrub: HTMLInputElement;
  private readonly timeText: HTMLElement;
  private readonly playButton: HTMLButtonElement;
  private readonly info: HTMLElement;
  private readonly controls: HTMLElement;
  private readonly events: HTMLElement;
  private lastEventsT = NaN;

  constructor(root: HTMLElement, host: ReplayHost) {
    this.root = root;
    this.host = host;
    const picker = h('input', { type: 'file', name: 'run_dir', 'data-control': 'run_dir', multiple: true, webkitdirectory: true });
    picker.addEventListener('change', () => void this.open(picker.files));
    this.scrub = h('input', { type: 'range', name: 'replay_t', min: 0, max: 1, step: 0.01, value: 0, 'data-control': 'replay_t', class: 'scrub' });
    this.scrub.addEventListener('input', () => this.seek(Number(this.scrub.value)));
    this.timeText = h('span', { 'data-status': 'replay_t' });
    this.playButton = h('button', { type: 'button', 'data-action': 'replay_play', onclick: () => this.setPlaying(!this.playing) }, 'Play');
    const speedSel = h('select', { name: 'replay_speed', 'data-control': 'replay_speed', onchange: () => (this.speed = Number(speedSel.value)) });
    for (const s of [0.1, 0.25, 0.5, 1, 2, 4]) speedSel.append(h('option', { value: s, selected: s === 1 }, `${s}×`));
    this.info = h('div', { class: 'hint', 'data-status': 'replay' });
    this.events = h('div', { class: 'events-list', 'data-status': 'replay_events' });
    this.controls = h(
      'div',
      { hidden: true },
      h('div', { class: 'row' }, this.playButton, speedSel, h('span', { class: 'hint' }, 'vehicle: see Vehicle above')),
      h('div', { class: 'row' }, this.scrub),
      h('div', { class: 'row' }, this.timeText),
      h('div', { class: 'row' }, h('button', { type: 'button', 'data-action': 'live', onclick: () => this.close() }, 'Back to live')),
      this.events,
    );
    root.append(
      h('section', { class: 'panel' }, h('h3', {}, 'Replay'), h('div', { class: 'hint' }, 'Open a run directory (phui run --out DIR, or a server recording).'), h('label', { class: 'row file' }, picker), this.feedback.el, this.info, this.controls),
    );
  }

  async open(files: FileList | File[] | null): Promise<void> {
    const list = files ? [...files] : [];
    if (list.length === 0) return;
    // the directory of the first telemetry CSV (a parent folder of several runs works too)
    const rel = (f: File) => (f as File & { webkitRelativePath?: string }).webkitRelativePath || f.name;
    const dirOf = (p: string) => p.slice(0, Math.max(0, p.lastIndexOf('/')));
    const telemetry = list.filter((f) => /^telemetry_.+\.csv$/.test(f.name)).sort((a, b) => rel(a).localeCompare(rel(b)));
    const dir = telemetry.length ? dirOf(rel(telemetry[0])) : dirOf(rel(list[0]));
    const dirs = new Set(telemetry.map((f) => dirOf(rel(f))));
    const chosen = list.filter((f) => dirOf(rel(f)) === dir && WANTED.test(f.name));
    const texts = new Map<string, string>();
    try {
      for (const f of chosen) texts.set(f.name, await f.text());
      const run = ReplayRun.fromFiles(texts, dir || 'picked files');
      this.run = run;
      this.t = run.t0;
      this.scrub.min = String(run.t0);
      this.scrub.max = String(run.t1);
      this.scrub.step = String(Math.max(0.001, (run.t1 - run.t0) / 2000));
      this.scrub.value = String(run.t0);
      const warn = [...run.warnings];
      if (dirs.size > 1) warn.unshift(`${dirs.size} runs picked; showing ${dir}`);
      this.info.textContent = `${dir}: ${run.vehicles.length} vehicle(s), ${fmt(run.t1 - run.t0, 2)} s, ${run.events.length} events${summaryText(run.summary)}${warn.length ? ' · ' + warn.join(' · ') : ''}`;
      this.controls.hidden = false;
      this.feedback.ok('loaded');
      this.version++;
      this.host.startReplay(run);
      this.updateText();
    } catch (e) {
      this.feedback.error(e instanceof ReplayError ? e.message : `cannot read the run: ${(e as Error).message}`);
    }
  }

  close(): void {
    this.setPlaying(false);
    this.run = null;
    this.controls.hidden = true;
    this.info.textContent = '';
    this.feedback.clear();
    this.version++;
    this.host.stopReplay();
  }

  seek(t: number): void {
    if (!this.run) return;
    this.t = Math.min(this.run.t1, Math.max(this.run.t0, t));
    this.scrub.value = String(this.t);
    this.version++;
    this.updateText();
  }

  setPlaying(on: boolean): void {
    this.playing = on && !!this.run;
    if (this.playing && this.run && this.t >= this.run.t1) this.seek(this.run.t0);
    this.playButton.textContent = this.playing ? 'Pause' : 'Play';
  }

  // real time elapsed since the last frame
  tick(dt_real_s: number): void {
    if (!this.run || !this.playing) return;
    this.seek(this.t + dt_real_s * this.speed);
    if (this.t >= this.run.t1) this.setPlaying(false);
  }

  private updateText(): void {
    if (!this.run) return;
    this.timeText.textContent = `t = ${fmt(this.t, 3)} s of [${fmt(this.run.t0, 2)}, ${fmt(this.run.t1, 2)}]`;
    if (Math.abs(this.t - this.lastEventsT) < 0.05) return;
    this.lastEventsT = this.t;
    this.events.innerHTML = '';
    for (const e of this.run.eventsUntil(this.t, 12).reverse()) {
      const what = [e.vehicle, e.sensor !== undefined ? `s${e.sensor}` : '', e.active !== undefined ? (e.active ? 'on' : 'off') : '', typeof e.action === 'string' ? e.action : '', typeof e.avatar === 'string' ? e.avatar : '']
        .filter(Boolean)
        .join(' ');
      this.events.append(h('div', { class: 'event' }, `${e.t_s.toFixed(2)} ${e.type} ${what}`));
    }
  }
}

function summaryText(summary: unknown): string {
  if (!summary || typeof summary !== 'object') return '';
  const s = summary as Record<string, unknown>;
  const ex = s.expectations ?? s.expect;
  if (Array.isArray(ex)) {
    const passed = ex.filter((e) => (e as { passed?: boolean; ok?: boolean }).passed ?? (e as { ok?: boolean }).ok).length;
    return ` · expectations ${passed}/${ex.length} passed`;
  }
  if (typeof s.passed === 'boolean') return ` · ${s.passed ? 'passed' : 'FAILED'}`;
  return '';
}
