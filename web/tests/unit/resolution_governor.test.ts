// ResolutionGovernor: lowers the resolution while frames come slower than the floor and
// that helps, raises it back while they come faster than the ceiling, stays put in
// between, never leaves [minScale, 1], undoes steps that do not help, and ignores the gap
// after a pause. GPU models: fill-rate bound (fps ∝ 1/scale²) or bound elsewhere (fps
// independent of the scale).
import { describe, expect, it } from 'vitest';
import { DEFAULT_GOVERNOR, ResolutionGovernor } from '../../src/scene/resolution_governor';

// Feeds `seconds` of frames whose rate at the current scale is fpsAt(scale), from t0_ms;
// returns the end time.
function run(g: ResolutionGovernor, fpsAt: (scale: number) => number, seconds: number, t0_ms: number): number {
  let t = t0_ms;
  const end = t0_ms + seconds * 1000;
  while (t < end) g.frame((t += 1000 / fpsAt(g.scale)));
  return t;
}
const fillRate = (fps_at_full: number) => (scale: number) => fps_at_full / (scale * scale);
const constant = (fps: number) => () => fps;

describe('ResolutionGovernor', () => {
  it('starts at full resolution and keeps it while frames are fast enough', () => {
    const g = new ResolutionGovernor();
    run(g, constant(60), 5, 0);
    expect(g.scale).toBe(1);
    expect(g.changes).toBe(0);
    expect(g.lastFps).toBeCloseTo(60, 0);
  });

  it('steps down by 0.85 per slow window while that helps, not below minScale', () => {
    const g = new ResolutionGovernor();
    let t = run(g, fillRate(5), 1.1, 0);
    expect(g.scale).toBeCloseTo(0.85, 12);
    t = run(g, fillRate(5), 1.0, t);
    expect(g.scale).toBeCloseTo(0.85 * 0.85, 12);
    run(g, fillRate(5), 20, t);
    expect(g.scale).toBe(DEFAULT_GOVERNOR.minScale);
    expect(g.undone).toBe(0);
  });

  it('stops at the first scale above the floor, holds between floor and ceiling, climbs back to exactly 1', () => {
    const g = new ResolutionGovernor();
    let t = run(g, fillRate(20), 5, 0); // 20 → 27.7 → 38.3 fps
    expect(g.scale).toBeCloseTo(0.85 * 0.85, 12);
    const n = g.changes;
    t = run(g, fillRate(20), 10, t); // 38 fps: between 30 and 50, no change
    expect(g.changes).toBe(n);
    run(g, constant(60), 20, t);
    expect(g.scale).toBe(1);
  });

  it('does not count the time of a pause (hidden tab) as slow frames', () => {
    const g = new ResolutionGovernor();
    let t = run(g, constant(60), 0.5, 0);
    g.frame((t += 10_000)); // the page was hidden for 10 s
    run(g, constant(60), 3, t);
    expect(g.scale).toBe(1);
    expect(g.changes).toBe(0);
  });

  it('reports a change exactly when the scale changed', () => {
    const g = new ResolutionGovernor();
    const changed: number[] = [];
    let t = 0;
    while (t < 10_000) {
      const before = g.scale;
      const c = g.frame((t += 1000 / fillRate(5)(g.scale)));
      expect(c).toBe(g.scale !== before);
      if (c) changed.push(g.scale);
    }
    expect(changed.length).toBe(g.changes);
    expect(changed.length).toBeGreaterThan(2);
  });
});

describe('ResolutionGovernor when resolution is not the bottleneck', () => {
  it('undoes a step down that did not raise the frame rate and holds for retryWindows', () => {
    const g = new ResolutionGovernor();
    let t = run(g, constant(20), 1.1, 0); // slow: tries 0.85
    expect(g.scale).toBeCloseTo(0.85, 12);
    t = run(g, constant(20), 1.0, t); // no faster at 0.85: undone
    expect(g.scale).toBe(1);
    expect(g.undone).toBe(1);
    t = run(g, constant(20), DEFAULT_GOVERNOR.retryWindows - 2, t); // held: no new trial
    expect(g.scale).toBe(1);
    run(g, constant(20), 3, t); // then it tries again (and undoes again)
    expect(g.undone).toBe(2);
  });

  it('keeps a bound-elsewhere page at full resolution almost all the time', () => {
    const g = new ResolutionGovernor();
    let full = 0, frames = 0, t = 0;
    while (t < 300_000) {
      g.frame((t += 1000 / 20));
      frames++;
      if (g.scale === 1) full++;
    }
    expect(full / frames).toBeGreaterThan(0.9);
  });
});
