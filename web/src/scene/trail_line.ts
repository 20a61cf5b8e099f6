// A line drawn from a PathBuffer: one preallocated vertex buffer of the buffer's capacity,
// rewritten only when the path changed (its version), drawn up to the stored count.
import * as THREE from 'three';
import type { PathBuffer } from '../state/ring_buffer';

export class TrailLine {
  readonly line: THREE.Line;
  private readonly positions: Float32Array;
  private readonly attr: THREE.BufferAttribute;
  private version = -1;
  private source: PathBuffer | null = null;
  count = 0;

  constructor(capacity: number, material: THREE.LineBasicMaterial, root: THREE.Object3D) {
    this.positions = new Float32Array(3 * capacity);
    const g = new THREE.BufferGeometry();
    this.attr = new THREE.BufferAttribute(this.positions, 3);
    this.attr.setUsage(THREE.DynamicDrawUsage);
    g.setAttribute('position', this.attr);
    g.setDrawRange(0, 0);
    this.line = new THREE.Line(g, material);
    this.line.frustumCulled = false; // the bounding sphere is never recomputed
    root.add(this.line);
  }

  sync(p: PathBuffer): void {
    if (p === this.source && p.version === this.version) return;
    if (3 * p.capacity > this.positions.length) throw new Error('TrailLine: path larger than the line buffer');
    this.source = p;
    this.version = p.version;
    this.count = p.copyOrdered(this.positions);
    this.attr.needsUpdate = true;
    this.line.geometry.setDrawRange(0, this.count);
  }

  dispose(root: THREE.Object3D): void {
    root.remove(this.line);
    this.line.geometry.dispose();
  }
}
