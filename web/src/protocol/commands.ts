// Request builders: (UI values) => protocol requests (server/schema/<op>.json), without
// ids (PhuiClient adds them). Pure; tests validate every builder's output against the
// server's JSON Schemas.
import type { Request, Vec3 } from './messages';

export function push(vehicle: string, angle_rad: number, force_N: number, duration_s: number, follow = true): Request {
  return { op: 'push', vehicle, angle_rad, force_N, duration_s, follow };
}

export function pushSensor(vehicle: string, sensor: number, force_N: number, duration_s: number): Request {
  return { op: 'push', vehicle, sensor, force_N, duration_s };
}

export function impact(vehicle: string, angle_rad: number, speed_mps: number): Request {
  return { op: 'impact', vehicle, angle_rad, speed_mps };
}

// let go with a named avatar (the server's operator hand or a scenario avatar)
export function release(avatar: string): Request {
  return { op: 'avatar', avatar, action: 'release' };
}

export function retreat(avatar: string): Request {
  return { op: 'avatar', avatar, action: 'retreat' };
}

// removes the constant forces, weights and wind of one vehicle (or all: vehicle omitted)
export function clearDisturbances(vehicle?: string): Request {
  return vehicle ? { op: 'disturbance', kind: 'clear', vehicle } : { op: 'disturbance', kind: 'clear' };
}

export function setParams(vehicle: string, params: Record<string, Record<string, unknown>>): Request {
  return { op: 'set_params', vehicle, params };
}

export function getParams(vehicle: string): Request {
  return { op: 'get_params', vehicle };
}

export function hover(vehicle: string, position_W_m: Vec3): Request {
  return { op: 'trajectory', vehicle, kind: 'hover', position_W_m: [position_W_m[0], position_W_m[1], Math.max(0, position_W_m[2])] };
}

export function circle(vehicle: string, center_W_m: Vec3, diameter_m: number, speed_mps: number, clockwise = false): Request {
  return {
    op: 'trajectory',
    vehicle,
    kind: 'circle',
    position_W_m: [center_W_m[0], center_W_m[1], Math.max(0, center_W_m[2])],
    diameter_m,
    speed_mps,
    clockwise,
  };
}

export function land(vehicle: string): Request {
  return { op: 'trajectory', vehicle, kind: 'land' };
}

// Wind from the heading `from_deg` (0 = blowing along +x_W) at `speed_mps`, turbulence
// intensity as a fraction of the mean. Off = zero mean and no turbulence.
export function wind(on: boolean, speed_mps: number, toward_deg = 0, turbulence_fraction = 0.2): Request {
  const s = on ? speed_mps : 0;
  const a = (toward_deg * Math.PI) / 180;
  const r = (x: number) => Math.round(x * 1e6) / 1e6;
  return {
    op: 'disturbance',
    kind: 'wind',
    mean_W_mps: [r(s * Math.cos(a)), r(s * Math.sin(a)), 0],
    turbulence_mps: r(on ? Math.abs(s) * turbulence_fraction : 0),
  };
}

export type WorldAction = 'pause' | 'resume' | 'step' | 'speed' | 'reset' | 'load';

export function world(action: 'pause' | 'resume' | 'reset'): Request;
export function world(action: 'step', steps: number): Request;
export function world(action: 'speed', speed: number): Request;
export function world(action: 'load', scenario: string): Request;
export function world(action: WorldAction, arg?: number | string): Request {
  switch (action) {
    case 'step':
      return { op: 'world', action, steps: Math.max(1, Math.round(Number(arg ?? 1))) };
    case 'speed':
      return { op: 'world', action, speed: Number(arg) };
    case 'load':
      return { op: 'world', action, scenario: String(arg) };
    default:
      return { op: 'world', action };
  }
}

export function record(start: boolean, name?: string): Request {
  return start && name ? { op: 'record', action: 'start', name } : { op: 'record', action: start ? 'start' : 'stop' };
}

// ---- hardware ops (a vehicle with a hardware link, docs/protocol.md) ----

export function backend(vehicle: string, to: 'hardware' | 'sim'): Request {
  return { op: 'backend', vehicle, to };
}

export type HardwareOp = 'arm' | 'disarm' | 'land' | 'kill';
export const HARDWARE_OPS: readonly string[] = ['backend', 'arm', 'disarm', 'land', 'kill'];

export function hardware(op: HardwareOp, vehicle: string): Request {
  return { op, vehicle };
}
