// ResolutionGovernor: dynamic resolution, so the 3D view stays smooth on a slow GPU (or a
// software rasteriser) instead of dropping below the frame-rate floor. Once per window
// (1 s of frames) it compares the measured frame rate with the floor and the ceiling and
// scales the canvas' backing-store resolution (the CSS size never changes):
//   fps < floor   → scale × 0.85 (not below minScale)
//   fps > ceiling → scale × 1.1  (not above 1)
// The gap between floor and ceiling (30 / 50 fps by default) is the hysteresis that keeps
// it from oscillating; fill-rate-bound frame time is ∝ pixels ∝ scale², so one step down
// buys ≈ 28 % of frame time. A step down that does not raise the frame rate by at least
// minGain (the frames are bound by something else: draw calls, a software compositor) is
// undone, and no step down is tried again for retryWindows windows — a blurrier picture
// that is no faster helps nobody.
//   (frame timestamps) => resolution scale in [minScale, 1]
export interface GovernorParams {
  floorFps: number;
  ceilingFps: number;
  windowMs: number;
  minScale: number;
  minGain: number; // a step down must raise fps by this factor to be kept
  retryWindows: number;
}

export const DEFAULT_GOVERNOR: GovernorParams = { floorFps: 30, ceilingFps: 50, windowMs: 1000, minScale: 0.5, minGain: 1.08, retryWindows: 30 };

export class ResolutionGovernor {
  scale = 1;
  lastFps = 0; // frame rate of the last complete window
  changes = 0; // how often the scale changed
  undone = 0; // steps down undone because they did not help
  private windowStart = -1;
  private frames = 0;
  private probe: { scale: number; fps: number } | null = null; // the step down on trial
  private holdWindows = 0; // windows left before a step down may be tried again

  constructor(readonly params: GovernorParams = DEFAULT_GOVERNOR) {}

  // Counts a frame drawn at `now_ms`; true when the scale changed (resize the canvas).
  frame(now_ms: number): boolean {
    if (this.windowStart < 0 || now_ms < this.windowStart) {
      this.windowStart = now_ms;
      this.frames = 0;
      return false;
    }
    this.frames++;
    const elapsed = now_ms - this.windowStart;
    // a frame after a long pause (hidden tab, debugger) says nothing about the GPU
    if (elapsed > 4 * this.params.windowMs) {
      this.windowStart = now_ms;
      this.frames = 0;
      return false;
    }
    if (elapsed < this.params.windowMs) return false;
    this.lastFps = (this.frames * 1000) / elapsed;
    this.windowStart = now_ms;
    this.frames = 0;
    const p = this.params;
    if (this.holdWindows > 0) this.holdWindows--;
    let next = this.scale;
    if (this.probe && this.lastFps < this.probe.fps * p.minGain) {
      next = this.probe.scale; // the last step down did not help: undo it, hold
      this.holdWindows = p.retryWindows;
      this.undone++;
    } else if (this.lastFps < p.floorFps && this.holdWindows === 0) {
      next = Math.max(p.minScale, this.scale * 0.85);
    } else if (this.lastFps > p.ceilingFps) {
      next = Math.min(1, this.scale * 1.1);
    }
    this.probe = next < this.scale && this.holdWindows === 0 ? { scale: this.scale, fps: this.lastFps } : null;
    if (next === this.scale) return false;
    this.scale = next;
    this.changes++;
    return true;
  }
}
