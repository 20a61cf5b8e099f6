// window.__phui: a read-only view of the page's state for tests and debugging in the
// browser console — what the scene draws, where a sensor is on screen, what the plots
// show, frame counts, errors. Nothing here changes the page or the world.
import type { ConnectionStatus, ControlStatus } from '../protocol/client';
import type { PlotStats } from '../plots/plot_panel';
import type { SceneState } from '../scene/scene_view';
import type { WorldDescription } from '../protocol/messages';
import type { ErrorEntry, SimStatus } from '../state/world_model';

export interface FrameCounter {
  frames: number; // requestAnimationFrame callbacks since the page started
  now_ms: number; // performance.now() at this reading
  fps: number; // over the last second
  update_ms: number; // moving averages of the main-thread time per frame: scene update,
  render_ms: number; // WebGL render call (the GPU/rasteriser may work after it returns),
  plots_ms: number; // plot redraw (10 Hz)
  draw_calls: number; // WebGL draw calls of the last frame
  pixel_ratio: number; // canvas backing-store pixels per CSS pixel
  resolution_scale: number; // the dynamic-resolution governor's factor (1 = full)
}

export interface DebugHook {
  readonly version: 1;
  mode(): 'live' | 'replay';
  connection(): ConnectionStatus;
  control(): ControlStatus;
  selected(): string | null;
  status(): SimStatus | null;
  description(): WorldDescription | null;
  scene(): SceneState;
  // CSS px on the page and distance from the camera (m); null behind the camera
  sensorScreenPoint(vehicle: string, sensor: number): { x: number; y: number; depth_m: number } | null;
  bodyPointScreenPoint(vehicle: string, p_B: [number, number, number]): { x: number; y: number; depth_m: number } | null;
  plots(): PlotStats[];
  frames(): FrameCounter;
  errors(): ErrorEntry[];
  feedback(name: string): { text: string; error: boolean } | null;
  replay(): { t: number; t0: number; t1: number; vehicles: string[] } | null;
}

declare global {
  interface Window {
    __phui?: DebugHook;
  }
}

export function installDebugHook(hook: DebugHook): void {
  Object.defineProperty(window, '__phui', { value: Object.freeze(hook), configurable: false, writable: false });
}
