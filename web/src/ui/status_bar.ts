// StatusBar: connection (with the reconnect countdown), server, sim time and real-time
// factor, pause/speed/recording, fps, the backend of each vehicle (sim / hardware, with
// the link's health for a vehicle that has one), and the server's errors (latest shown,
// the rest in a drop-down list).
import type { ConnectionStatus } from '../protocol/client';
import type { BackendStatus } from '../state/hardware';
import type { ErrorEntry, SimStatus } from '../state/world_model';
import { fmt, h } from './dom';

export class StatusBar {
  readonly root: HTMLElement;
  private readonly conn: HTMLElement;
  private readonly server: HTMLElement;
  private readonly time: HTMLElement;
  private readonly fps: HTMLElement;
  private readonly backends: HTMLElement;
  private readonly errorButton: HTMLButtonElement;
  private readonly errorList: HTMLElement;
  private readonly errorLatest: HTMLElement;
  private lastErrorTotal = -1;
  private backendsKey = '';

  constructor(root: HTMLElement) {
    this.root = root;
    this.conn = h('span', { class: 'conn', 'data-status': 'connection' }, 'connecting…');
    this.server = h('span', { class: 'server', 'data-status': 'server' });
    this.time = h('span', { class: 'simtime', 'data-status': 'sim' });
    this.fps = h('span', { class: 'fps', 'data-status': 'fps' });
    this.backends = h('span', { class: 'backends', 'data-status': 'backends' });
    this.errorLatest = h('span', { class: 'error-latest', 'data-status': 'error' });
    this.errorList = h('div', { class: 'error-list', hidden: true, 'data-status': 'errors' });
    this.errorButton = h('button', { type: 'button', class: 'error-count', onclick: () => (this.errorList.hidden = !this.errorList.hidden), title: 'errors from the server' }, '0 errors');
    root.append(h('span', { class: 'brand' }, 'phui'), this.conn, this.server, this.time, this.backends, this.fps, h('span', { class: 'spacer' }), this.errorLatest, this.errorButton, this.errorList);
  }

  setConnection(s: ConnectionStatus, mode: 'live' | 'replay'): void {
    if (mode === 'replay') {
      this.conn.textContent = '● replay';
      this.conn.dataset.state = 'replay';
      return;
    }
    this.conn.dataset.state = s.state;
    const text: Record<string, string> = {
      idle: 'not connected',
      connecting: s.attempt > 0 ? `reconnecting… (attempt ${s.attempt + 1})` : 'connecting…',
      open: 'connected',
      waiting: `disconnected${s.last_close ? ` (${s.last_close.code})` : ''}, retry in ${((s.retry_in_ms ?? 0) / 1000).toFixed(1)} s`,
      stopped: 'stopped',
    };
    this.conn.textContent = '● ' + (text[s.state] ?? s.state);
  }

  setServer(text: string): void {
    this.server.textContent = text;
  }

  setSim(st: SimStatus | null, replay?: { t: number; t1: number; playing: boolean; speed: number }): void {
    if (replay) {
      this.time.textContent = `t = ${fmt(replay.t, 2)} / ${fmt(replay.t1, 2)} s · ${replay.playing ? `playing ${replay.speed}×` : 'paused'}`;
      return;
    }
    if (!st) {
      this.time.textContent = '';
      return;
    }
    const flags = [st.paused ? 'paused' : `speed ${st.speed}×`, st.behind ? 'BEHIND' : '', st.recording ? '● rec' : ''].filter(Boolean).join(' · ');
    this.time.textContent = `t = ${fmt(st.t_s, 2)} s · RTF ${fmt(st.realtime_factor, 2)} · ${flags}`;
    this.time.dataset.paused = String(st.paused);
  }

  setBackends(list: BackendStatus[]): void {
    const key = list.map((v) => `${v.text}|${v.healthy}`).join('\n');
    if (key === this.backendsKey) return;
    this.backendsKey = key;
    this.backends.replaceChildren(
      ...list.map((v) =>
        h('span', { class: 'backend', 'data-vehicle': v.name, 'data-backend': v.backend, 'data-healthy': v.healthy === null ? undefined : String(v.healthy), title: v.link?.reason || v.text }, v.text),
      ),
    );
    this.backends.title = list.map((v) => v.text).join('\n');
  }

  setFps(fps: number): void {
    this.fps.textContent = `${fps.toFixed(0)} fps`;
  }

  setErrors(errors: readonly ErrorEntry[], total: number): void {
    if (total === this.lastErrorTotal) return;
    this.lastErrorTotal = total;
    this.errorButton.textContent = `${total} error${total === 1 ? '' : 's'}`;
    this.errorButton.dataset.count = String(total);
    const last = errors[errors.length - 1];
    // server messages already start with the op ("set_params.params…: …"): no repeat
    this.errorLatest.textContent = last ? (last.message.startsWith(last.source) ? last.message : `${last.source}: ${last.message}`) : '';
    this.errorLatest.title = this.errorLatest.textContent;
    this.errorList.innerHTML = '';
    for (const e of [...errors].reverse())
      this.errorList.append(h('div', { class: 'error-item' }, `${e.t_s !== null ? `t=${e.t_s.toFixed(2)} ` : ''}[${e.source}] ${e.code}: ${e.message}`));
  }
}
