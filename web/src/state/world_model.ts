// LiveModel: what the page knows about the served world, updated from protocol messages.
//   (hello / world_changed) => description, vehicles' ring geometry
//   (world frames) => poses, buttons, status, trails (flown path, admittance reference)
//   (vehicle frames) => latest frame, plot rows (SeriesBuffer), desired-trajectory trail
//   (events, refusals) => bounded event and error logs (link failsafes and refusals too)
// Pure state, no DOM: every buffer is fixed-size (memory does not grow over a long run).
import type {
  VehicleDescription,
  VehicleFrame,
  WorldDescription,
  WorldEvent,
  WorldFrame,
  WorldFrameVehicle,
} from '../protocol/messages';
import { isQuat, isVec3 } from './frames';
import { describeLinkEvent, isLinkWarning } from './hardware';
import { PLOT_COLUMNS, rowFromVehicleFrame } from './plot_rows';
import { BoundedLog, PathBuffer, SeriesBuffer } from './ring_buffer';
import { avatarVisual, vehicleVisual, type AvatarVisual, type VehicleVisual } from './visuals';

export interface ModelOptions {
  series_capacity: number; // rows per vehicle (e.g. 60 s at 50 Hz)
  path_capacity: number; // points per trail
  event_capacity: number;
  error_capacity: number;
}

export const DEFAULT_MODEL_OPTIONS: ModelOptions = {
  series_capacity: 3000,
  path_capacity: 1500,
  event_capacity: 300,
  error_capacity: 100,
};

export interface ErrorEntry {
  t_s: number | null; // sim time if known
  source: string; // "server", "push", "set_params", "event:failsafe", ...
  code: string;
  message: string;
}

export interface Trails {
  flown: PathBuffer;
  reference: PathBuffer; // p_a
  desired: PathBuffer; // p_d
}

export interface SimStatus {
  t_s: number;
  seq: number;
  epoch: number;
  paused: boolean;
  speed: number;
  realtime_factor: number;
  behind: boolean;
  recording: boolean;
}

export class LiveModel {
  readonly options: ModelOptions;
  description: WorldDescription | null = null;
  world: WorldFrame | null = null;
  status: SimStatus | null = null;
  selected: string | null = null;
  readonly frames = new Map<string, VehicleFrame>();
  readonly series = new Map<string, SeriesBuffer>();
  readonly trails = new Map<string, Trails>();
  readonly events: BoundedLog<WorldEvent>;
  readonly errors: BoundedLog<ErrorEntry>;
  private readonly row = new Float64Array(PLOT_COLUMNS.length);
  worldVersion = 0; // bumped per applied world frame
  seriesVersion = 0; // bumped per applied vehicle frame
  rejectedFrames = 0; // malformed telemetry ignored

  constructor(options: Partial<ModelOptions> = {}) {
    this.options = { ...DEFAULT_MODEL_OPTIONS, ...options };
    this.events = new BoundedLog(this.options.event_capacity);
    this.errors = new BoundedLog(this.options.error_capacity);
  }

  vehicle(name: string): VehicleDescription | undefined {
    return this.description?.vehicles.find((v) => v.name === name);
  }

  setDescription(d: WorldDescription): void {
    this.description = d;
    const names = new Set(d.vehicles.map((v) => v.name));
    for (const m of [this.frames, this.series, this.trails] as Map<string, unknown>[])
      for (const k of [...m.keys()]) if (!names.has(k)) m.delete(k);
    if (this.selected === null || !names.has(this.selected)) this.selected = d.vehicles[0]?.name ?? null;
  }

  select(name: string | null): boolean {
    if (name !== null && !this.vehicle(name)) return false;
    this.selected = name;
    return true;
  }

  seriesOf(name: string): SeriesBuffer {
    let s = this.series.get(name);
    if (!s) {
      s = new SeriesBuffer(PLOT_COLUMNS, this.options.series_capacity);
      this.series.set(name, s);
    }
    return s;
  }

  trailsOf(name: string): Trails {
    let t = this.trails.get(name);
    if (!t) {
      const n = this.options.path_capacity;
      t = { flown: new PathBuffer(n), reference: new PathBuffer(n), desired: new PathBuffer(n) };
      this.trails.set(name, t);
    }
    return t;
  }

  clearHistory(): void {
    for (const s of this.series.values()) s.clear();
    for (const t of this.trails.values()) for (const p of [t.flown, t.reference, t.desired]) p.clear();
    this.seriesVersion++;
  }

  // Returns false (and ignores it) for a malformed frame.
  applyWorld(f: WorldFrame): boolean {
    if (!f || typeof f.t_s !== 'number' || !Number.isFinite(f.t_s) || !Array.isArray(f.vehicles)) {
      this.rejectedFrames++;
      return false;
    }
    // a new epoch (reset, scenario load): time starts again, old trails are meaningless
    if (this.status && f.epoch !== this.status.epoch) this.clearHistory();
    f = { ...f, vehicles: f.vehicles.filter(validWorldVehicle), avatars: Array.isArray(f.avatars) ? f.avatars.filter((a) => a && isVec3(a.hand_p_W_m)) : [] };
    this.world = f;
    this.status = {
      t_s: f.t_s,
      seq: f.seq,
      epoch: f.epoch,
      paused: !!f.paused,
      speed: f.speed,
      realtime_factor: f.realtime_factor,
      behind: !!f.behind,
      recording: !!f.recording,
    };
    for (const v of f.vehicles) {
      const t = this.trailsOf(v.name);
      t.flown.push(v.p_W_m[0], v.p_W_m[1], v.p_W_m[2]);
      t.reference.push(v.p_a_W_m[0], v.p_a_W_m[1], v.p_a_W_m[2]);
    }
    this.worldVersion++;
    return true;
  }

  applyVehicle(f: VehicleFrame): boolean {
    if (!validVehicleFrame(f)) {
      this.rejectedFrames++;
      return false;
    }
    this.frames.set(f.name, f);
    rowFromVehicleFrame(f, this.row);
    this.seriesOf(f.name).push(this.row);
    const p = f.stack.p_d_W_m;
    this.trailsOf(f.name).desired.push(p[0], p[1], p[2]);
    this.seriesVersion++;
    return true;
  }

  applyEvents(events: WorldEvent[], dropped = 0): void {
    for (const e of events) {
      if (!e || typeof e.type !== 'string') continue;
      this.events.push(e);
      if (e.type === 'error' || e.type === 'command_failed' || e.type === 'failsafe') {
        this.errors.push({
          t_s: typeof e.t_s === 'number' ? e.t_s : null,
          source: e.type === 'command_failed' && e.op ? String(e.op) : `event:${e.type}`,
          code: e.error?.code ?? e.type,
          message: e.error?.message ?? e.message ?? `${e.type}${e.vehicle ? ' (' + e.vehicle + ')' : ''}`,
        });
      } else if (isLinkWarning(e)) {
        this.errors.push({ t_s: typeof e.t_s === 'number' ? e.t_s : null, source: 'link', code: String(e.kind), message: describeLinkEvent(e) });
      }
    }
    if (dropped > 0)
      this.errors.push({ t_s: this.status?.t_s ?? null, source: 'events', code: 'dropped', message: `${dropped} events were dropped (the page fell behind)` });
  }

  addError(source: string, code: string, message: string): void {
    this.errors.push({ t_s: this.status?.t_s ?? null, source, code, message });
  }

  visuals(): VehicleVisual[] {
    if (!this.world) return [];
    return this.world.vehicles.map((w) => vehicleVisual(w, this.frames.get(w.name) ?? null));
  }

  avatarVisuals(): AvatarVisual[] {
    if (!this.world) return [];
    const listed = new Set((this.description?.avatars ?? []).map((a) => a.name));
    return this.world.avatars.map((a) => avatarVisual(a, listed.has(a.name)));
  }
}

function validWorldVehicle(v: WorldFrameVehicle): boolean {
  return !!v && typeof v.name === 'string' && isVec3(v.p_W_m) && isQuat(v.q_WB_wxyz) && isVec3(v.p_a_W_m) && Array.isArray(v.buttons);
}

function validVehicleFrame(f: VehicleFrame): boolean {
  if (!f || typeof f.name !== 'string' || typeof f.t_s !== 'number' || !Number.isFinite(f.t_s)) return false;
  const st = f.stack, tr = f.truth, me = f.measured;
  if (!st || !tr || !me || !st.split) return false;
  return (
    isVec3(st.F_int_W_N) &&
    isVec3(st.F_dis_W_N) &&
    isVec3(st.p_a_W_m) &&
    isVec3(st.p_d_W_m) &&
    isVec3(tr.F_int_W_N) &&
    isVec3(tr.F_dis_W_N) &&
    isVec3(tr.p_W_m) &&
    isVec3(tr.rpy_rad) &&
    isVec3(me.rpy_rad) &&
    Array.isArray(me.buttons) &&
    Array.isArray(me.levels)
  );
}
