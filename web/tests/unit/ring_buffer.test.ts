import { describe, expect, it } from 'vitest';
import { BoundedLog, PathBuffer, SeriesBuffer } from '../../src/state/ring_buffer';

describe('SeriesBuffer', () => {
  it('keeps rows oldest → newest across the wrap', () => {
    const s = new SeriesBuffer(['t', 'a'], 4);
    for (let i = 0; i < 6; i++) s.push([i, 10 * i]);
    expect(s.length).toBe(4);
    expect([...s.ordered(0)]).toEqual([2, 3, 4, 5]);
    expect([...s.ordered(1)]).toEqual([20, 30, 40, 50]);
    expect(s.at(0, 1)).toBe(20);
    expect(s.at(4, 1)).toBeNaN();
    expect(s.lastTime()).toBe(5);
  });

  it('windows by time with a binary search', () => {
    const s = new SeriesBuffer(['t', 'a'], 100);
    for (let i = 0; i < 50; i++) s.push([i * 0.1, i]);
    const [t, a] = s.window(4.0 - 1e-9, [0, 1]);
    expect(t[0]).toBeCloseTo(4.0, 12);
    expect([...a]).toEqual([40, 41, 42, 43, 44, 45, 46, 47, 48, 49]);
    expect(s.lowerBound(-1)).toBe(0);
    expect(s.lowerBound(100)).toBe(50);
  });

  it('starts over when time goes backwards (world reset) and stores non-finite values as gaps', () => {
    const s = new SeriesBuffer(['t', 'a'], 10);
    s.push([5, 1]);
    s.push([6, 2]);
    s.push([1, Infinity]);
    expect(s.length).toBe(1);
    expect(s.at(0, 1)).toBeNaN();
    s.push([NaN, 3]); // no time: ignored
    expect(s.length).toBe(1);
  });

  it('an hour of 50 Hz telemetry keeps exactly the last `capacity` rows in constant memory', () => {
    const cols = ['t', ...Array.from({ length: 46 }, (_, i) => `c${i}`)];
    const s = new SeriesBuffer(cols, 3000);
    const bytes = s.bytes;
    const scratch = s.ordered(1).buffer;
    const row = new Float64Array(cols.length);
    const n = 3600 * 50;
    for (let k = 0; k < n; k++) {
      row[0] = k / 50;
      row[1] = k;
      s.push(row);
      if (k % 10000 === 0) s.ordered(1); // plotted now and then, as by the page
    }
    expect(s.length).toBe(3000);
    expect(s.bytes).toBe(bytes);
    expect(s.bytes).toBe(2 * 47 * 3000 * 8);
    const c1 = s.ordered(1);
    expect(c1.buffer).toBe(scratch); // the same storage, never reallocated
    expect(c1[0]).toBe(n - 3000);
    expect(c1[2999]).toBe(n - 1);
    // strictly consecutive: nothing lost or reordered in the kept window
    for (let i = 1; i < 3000; i++) expect(c1[i] - c1[i - 1]).toBe(1);
  });

  it('refuses a bad shape', () => {
    expect(() => new SeriesBuffer(['x'], 10)).toThrow(/column 0/);
    expect(() => new SeriesBuffer(['t'], 0)).toThrow(/capacity/);
  });
});

describe('PathBuffer', () => {
  it('skips points closer than min_step and wraps in order', () => {
    const p = new PathBuffer(3, 0.01);
    expect(p.push(0, 0, 0)).toBe(true);
    expect(p.push(0.005, 0, 0)).toBe(false); // 5 mm: same point
    expect(p.push(NaN, 0, 0)).toBe(false);
    for (let i = 1; i <= 4; i++) p.push(i, 0, 0);
    const out = new Float32Array(9);
    expect(p.copyOrdered(out)).toBe(3);
    expect([out[0], out[3], out[6]]).toEqual([2, 3, 4]);
  });
});

describe('BoundedLog', () => {
  it('keeps the newest entries and counts all', () => {
    const l = new BoundedLog<number>(3);
    for (let i = 0; i < 10; i++) l.push(i);
    expect(l.list()).toEqual([7, 8, 9]);
    expect(l.total).toBe(10);
    expect(l.last()).toBe(9);
  });
});
