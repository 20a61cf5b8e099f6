// Fixed-capacity storage for streamed samples: memory is allocated once, in the
// constructor, and never grows however long the page runs (an hour of 50 Hz telemetry
// keeps the last `capacity` rows, the oldest overwritten).

// SeriesBuffer: rows of `columns.length` numbers, column 0 is time (s, non-decreasing).
//   push(row) => stored (overwrites the oldest when full)
//   ordered(c) => column c oldest → newest, a view into a scratch array (valid until the next push)
export class SeriesBuffer {
  readonly columns: readonly string[];
  readonly capacity: number;
  private readonly data: Float64Array[]; // ring storage per column
  private readonly scratch: Float64Array[]; // linearised copies for plotting
  private readonly scratchVersion: Int32Array;
  private head = 0; // next write index
  private count = 0;
  private version = 0; // bumped by every push/clear

  constructor(columns: readonly string[], capacity: number) {
    if (!(capacity >= 1) || !Number.isInteger(capacity)) throw new Error(`SeriesBuffer: capacity must be a positive integer, got ${capacity}`);
    if (columns.length < 1 || columns[0] !== 't') throw new Error('SeriesBuffer: column 0 must be "t"');
    this.columns = columns;
    this.capacity = capacity;
    this.data = columns.map(() => new Float64Array(capacity));
    this.scratch = columns.map(() => new Float64Array(capacity));
    this.scratchVersion = new Int32Array(columns.length).fill(-1);
  }

  get length(): number {
    return this.count;
  }

  // Bytes held (constant for the buffer's life).
  get bytes(): number {
    return 2 * this.columns.length * this.capacity * 8;
  }

  clear(): void {
    this.head = 0;
    this.count = 0;
    this.version++;
  }

  // A row of at least columns.length numbers. A time earlier than the last row means the
  // world restarted (reset, scenario load): the old rows are dropped.
  push(row: ArrayLike<number>): void {
    const t = row[0];
    if (!Number.isFinite(t)) return;
    if (this.count > 0 && t < this.lastTime()) this.clear();
    const n = this.columns.length;
    for (let c = 0; c < n; c++) {
      const v = row[c];
      this.data[c][this.head] = Number.isFinite(v) ? v : NaN; // NaN = gap in the plot
    }
    this.head = (this.head + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
    this.version++;
  }

  // Value of column c at row i (0 = oldest).
  at(i: number, c: number): number {
    if (i < 0 || i >= this.count) return NaN;
    return this.data[c][(this.head - this.count + i + this.capacity) % this.capacity];
  }

  lastTime(): number {
    return this.count > 0 ? this.at(this.count - 1, 0) : NaN;
  }

  ordered(c: number): Float64Array {
    const out = this.scratch[c];
    if (this.scratchVersion[c] !== this.version) {
      const start = (this.head - this.count + this.capacity) % this.capacity;
      const first = Math.min(this.count, this.capacity - start);
      out.set(this.data[c].subarray(start, start + first), 0);
      if (first < this.count) out.set(this.data[c].subarray(0, this.count - first), first);
      this.scratchVersion[c] = this.version;
    }
    return out.subarray(0, this.count);
  }

  // Index of the first row with t >= t_s (length if none).
  lowerBound(t_s: number): number {
    let lo = 0, hi = this.count;
    while (lo < hi) {
      const mid = (lo + hi) >> 1;
      if (this.at(mid, 0) < t_s) lo = mid + 1;
      else hi = mid;
    }
    return lo;
  }

  // The rows with t in [t_from, ∞) of the given columns, oldest first (views).
  window(t_from: number, cols: readonly number[]): Float64Array[] {
    const from = this.lowerBound(t_from);
    return cols.map((c) => this.ordered(c).subarray(from));
  }
}

// PathBuffer: a trail of 3D points (x, y, z) in a fixed Float32Array ring, for lines
// in the 3D view. A point closer than min_step_m to the last one is not stored (a hovering
// vehicle does not fill its trail with copies of one point).
export class PathBuffer {
  readonly capacity: number;
  readonly min_step_m: number;
  private readonly xyz: Float32Array;
  private head = 0;
  private count = 0;
  private version_ = 0;
  private lx = NaN;
  private ly = NaN;
  private lz = NaN;

  constructor(capacity: number, min_step_m = 0.005) {
    if (!(capacity >= 2) || !Number.isInteger(capacity)) throw new Error(`PathBuffer: capacity must be an integer >= 2, got ${capacity}`);
    this.capacity = capacity;
    this.min_step_m = min_step_m;
    this.xyz = new Float32Array(3 * capacity);
  }

  get length(): number {
    return this.count;
  }
  get version(): number {
    return this.version_;
  }

  clear(): void {
    this.head = 0;
    this.count = 0;
    this.lx = this.ly = this.lz = NaN;
    this.version_++;
  }

  // Returns whether the point was stored.
  push(x: number, y: number, z: number): boolean {
    if (!Number.isFinite(x) || !Number.isFinite(y) || !Number.isFinite(z)) return false;
    if (this.count > 0 && Math.hypot(x - this.lx, y - this.ly, z - this.lz) < this.min_step_m) return false;
    const i = 3 * this.head;
    this.xyz[i] = x;
    this.xyz[i + 1] = y;
    this.xyz[i + 2] = z;
    this.lx = x;
    this.ly = y;
    this.lz = z;
    this.head = (this.head + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
    this.version_++;
    return true;
  }

  // Writes the points oldest → newest into out (length >= 3·capacity); returns the count.
  copyOrdered(out: Float32Array): number {
    const start = (this.head - this.count + this.capacity) % this.capacity;
    const first = Math.min(this.count, this.capacity - start);
    out.set(this.xyz.subarray(3 * start, 3 * (start + first)), 0);
    if (first < this.count) out.set(this.xyz.subarray(0, 3 * (this.count - first)), 3 * first);
    return this.count;
  }
}

// BoundedLog: the last `capacity` entries of something (events, errors), newest last.
export class BoundedLog<T> {
  readonly capacity: number;
  private items: T[] = [];
  private total_ = 0;

  constructor(capacity: number) {
    this.capacity = Math.max(1, Math.floor(capacity));
  }
  push(item: T): void {
    this.items.push(item);
    this.total_++;
    if (this.items.length > this.capacity) this.items.splice(0, this.items.length - this.capacity);
  }
  clear(): void {
    this.items = [];
  }
  get length(): number {
    return this.items.length;
  }
  get total(): number {
    return this.total_;
  }
  list(): readonly T[] {
    return this.items;
  }
  last(): T | undefined {
    return this.items[this.items.length - 1];
  }
}
