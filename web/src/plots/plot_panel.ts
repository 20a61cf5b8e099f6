// PlotPanel: the live plots of the selected vehicle (uPlot), a scrolling window of the
// last `window_s` seconds read from a SeriesBuffer (fixed memory: views into the
// buffer's scratch arrays plus one fixed array per derived button series).
//   (SeriesBuffer, window, sensor count) => redrawn charts;  stats() => what is drawn
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';
import { COL } from '../state/plot_rows';
import type { SeriesBuffer } from '../state/ring_buffer';
import { PLOT_SPECS, yRange, type PlotSpec } from './plot_specs';

const BUTTON_COLORS = ['#ffca28', '#ab47bc', '#26c6da', '#ef5350', '#9ccc65', '#ff7043', '#5c6bc0', '#8d6e63'];
const BUTTON_HEIGHT = 0.75; // an active button's step within its lane

interface Chart {
  spec: PlotSpec;
  el: HTMLElement;
  u: uPlot;
  cols: number[];
  maxAbs: number[];
  last: number[];
  n: number;
  visible: boolean; // scrolled into view (hidden charts are not redrawn)
  stale: boolean; // data changed while hidden
}

export interface PlotStats {
  id: string;
  points: number;
  series: { label: string; last: number; max_abs: number }[];
}

export class PlotPanel {
  private readonly container: HTMLElement;
  private charts: Chart[] = [];
  private sensors = 8;
  private buttonScratch: Float64Array[] = [];
  private capacity: number;
  window_s = 20;
  private lastVersion = -1;
  private lastBuffer: SeriesBuffer | null = null;
  private readonly observer: IntersectionObserver;
  private lastArgs: { buf: SeriesBuffer | null; t_end?: number } = { buf: null };

  constructor(container: HTMLElement, capacity: number) {
    this.container = container;
    this.capacity = capacity;
    this.observer = new IntersectionObserver((entries) => {
      let refresh = false;
      for (const e of entries) {
        const c = this.charts.find((x) => x.el === e.target);
        if (!c) continue;
        c.visible = e.isIntersecting;
        if (c.visible && c.stale) refresh = true;
      }
      if (refresh) this.draw(this.lastArgs.buf, this.lastArgs.t_end, true);
    }, { root: container });
    this.build();
    new ResizeObserver(() => this.resize()).observe(container);
  }

  setSensorCount(n: number): void {
    n = Math.max(0, Math.min(16, Math.floor(n)));
    if (n === this.sensors) return;
    this.sensors = n;
    this.build();
  }

  // Redraws when the data changed (version) or `force`.
  update(buf: SeriesBuffer | null, version: number, force = false, t_end?: number): void {
    if (!force && buf === this.lastBuffer && version === this.lastVersion) return;
    this.lastBuffer = buf;
    this.lastVersion = version;
    this.lastArgs = { buf, t_end };
    this.draw(buf, t_end, false);
  }

  private draw(buf: SeriesBuffer | null, t_end: number | undefined, onlyStale: boolean): void {
    const n = buf ? buf.length : 0;
    const tEnd = t_end ?? (n > 0 ? buf!.lastTime() : 0);
    const tFrom = tEnd - this.window_s;
    for (const c of this.charts) {
      if (onlyStale && !c.stale) continue;
      if (!c.visible) {
        c.stale = true;
        continue;
      }
      c.stale = false;
      let data: Float64Array[];
      if (!buf || n === 0) {
        data = [new Float64Array(0), ...c.cols.map(() => new Float64Array(0))];
      } else if (c.spec.kind === 'buttons') {
        const [t, ...raw] = buf.window(tFrom, [0, ...c.cols]);
        data = [t, ...raw.map((r, k) => this.lane(r, k))];
      } else {
        data = buf.window(tFrom, [0, ...c.cols]);
      }
      c.n = data[0].length;
      for (let s = 1; s < data.length; s++) {
        const d = data[s];
        let m = 0;
        for (let i = 0; i < d.length; i++) {
          const a = Math.abs(d[i]);
          if (a > m) m = a;
        }
        c.maxAbs[s - 1] = c.spec.kind === 'buttons' ? 0 : m;
        c.last[s - 1] = d.length ? d[d.length - 1] : NaN;
      }
      if (c.spec.kind === 'buttons') {
        // report the raw states (1 = pressed), not the lane offsets
        const [, ...raw] = buf && n ? buf.window(tFrom, [0, ...c.cols]) : [];
        raw.forEach((r, k) => {
          let m = 0;
          for (let i = 0; i < r.length; i++) if (r[i] > m) m = r[i];
          c.maxAbs[k] = m;
          c.last[k] = r.length ? r[r.length - 1] : NaN;
        });
      }
      c.u.batch(() => {
        c.u.setData(data as uPlot.AlignedData, false);
        c.u.setScale('x', { min: tFrom, max: Math.max(tEnd, tFrom + 1e-3) });
        if (c.spec.kind === 'lines') {
          let lo = Infinity, hi = -Infinity;
          for (let s = 1; s < data.length; s++)
            for (const v of data[s])
              if (Number.isFinite(v)) {
                if (v < lo) lo = v;
                if (v > hi) hi = v;
              }
          const [a, b] = yRange(lo, hi, c.spec.min_span);
          c.u.setScale('y', { min: a, max: b });
        }
      });
    }
  }

  stats(): PlotStats[] {
    return this.charts.map((c) => ({
      id: c.spec.id,
      points: c.n,
      series: c.cols.map((_, k) => ({ label: labelOf(c, k), last: c.last[k], max_abs: c.maxAbs[k] })),
    }));
  }

  private lane(raw: Float64Array, k: number): Float64Array {
    const out = this.buttonScratch[k].subarray(0, raw.length);
    for (let i = 0; i < raw.length; i++) {
      const v = raw[i];
      out[i] = Number.isFinite(v) ? k + BUTTON_HEIGHT * Math.min(1, Math.max(0, v)) : NaN;
    }
    return out;
  }

  private build(): void {
    for (const c of this.charts) {
      this.observer.unobserve(c.el);
      c.u.destroy();
    }
    this.container.innerHTML = '';
    this.charts = [];
    this.buttonScratch = Array.from({ length: this.sensors }, () => new Float64Array(this.capacity));
    const width = Math.max(200, this.container.clientWidth - 8);
    for (const spec0 of PLOT_SPECS) {
      const spec: PlotSpec =
        spec0.kind === 'buttons'
          ? {
              ...spec0,
              min_span: this.sensors,
              series: Array.from({ length: this.sensors }, (_, k) => ({ col: `button.s${k + 1}`, label: `s${k + 1}`, color: BUTTON_COLORS[k % BUTTON_COLORS.length] })),
            }
          : spec0;
      const el = document.createElement('div');
      el.className = 'plot';
      el.dataset.plot = spec.id;
      const title = document.createElement('div');
      title.className = 'plot-title';
      title.textContent = spec.unit ? `${spec.title} [${spec.unit}]` : spec.title;
      el.appendChild(title);
      this.container.appendChild(el);
      const isButtons = spec.kind === 'buttons';
      const opts: uPlot.Options = {
        width,
        height: isButtons ? Math.max(110, 16 * this.sensors + 40) : 130,
        pxAlign: 0,
        cursor: { drag: { x: false, y: false } },
        legend: { show: true, live: false },
        scales: {
          x: { time: false },
          y: isButtons ? { range: [-0.2, Math.max(1, this.sensors)] } : { auto: false },
        },
        axes: [
          { stroke: '#90a4ae', grid: { stroke: '#2b3a48', width: 1 }, ticks: { stroke: '#2b3a48' }, size: 30, values: (_u, v) => v.map((x) => x.toFixed(1)) },
          isButtons
            ? {
                stroke: '#90a4ae',
                grid: { show: false },
                size: 34,
                splits: () => Array.from({ length: this.sensors }, (_, k) => k + BUTTON_HEIGHT / 2),
                values: (_u, v) => v.map((x) => `s${Math.round(x - BUTTON_HEIGHT / 2) + 1}`),
              }
            : { stroke: '#90a4ae', grid: { stroke: '#2b3a48', width: 1 }, ticks: { stroke: '#2b3a48' }, size: 46 },
        ],
        series: [
          { label: 't [s]' },
          ...spec.series.map((s, k) => ({
            label: s.label,
            stroke: s.color,
            width: s.width ?? 1.5,
            dash: s.dash,
            spanGaps: false,
            points: { show: false },
            ...(isButtons ? { paths: uPlot.paths.stepped!({ align: 1 }), fill: s.color + '55', fillTo: k } : {}),
          })),
        ],
      };
      const empty = [new Float64Array(0), ...spec.series.map(() => new Float64Array(0))] as uPlot.AlignedData;
      const u = new uPlot(opts, empty, el);
      this.charts.push({ spec, el, u, cols: spec.series.map((s) => COL[s.col]), maxAbs: spec.series.map(() => 0), last: spec.series.map(() => NaN), n: 0, visible: true, stale: false });
      this.observer.observe(el);
    }
    this.lastVersion = -1;
  }

  private resize(): void {
    const width = Math.max(200, this.container.clientWidth - 8);
    for (const c of this.charts) c.u.setSize({ width, height: c.u.height });
  }
}

function labelOf(c: Chart, k: number): string {
  return c.spec.series[k].label;
}
