// One vehicle in the 3D view: body, arms, rotors (spinning with their speed), the ring
// with its button markers (lit when the stack reads them active), a fat invisible pick
// ring for clicks, force arrows (in W), trails and reference markers, a name label.
//   (VehicleDescription) => meshes;  (VehicleVisual, trails, dt) => poses, colours, arrows
import * as THREE from 'three';
import type { Vec3, VehicleDescription } from '../protocol/messages';
import type { Trails } from '../state/world_model';
import type { VehicleVisual } from '../state/visuals';
import { mergeGeometries } from 'three/examples/jsm/utils/BufferGeometryUtils.js';
import { COLORS, Materials } from './materials';
import { TrailLine } from './trail_line';

export const FORCE_SCALE_M_PER_N = 0.12; // arrow length per newton
const MIN_ARROW_N = 0.05; // shorter forces are not drawn
const ROTOR_VISUAL_RATE = 0.01; // blades turn at 1 % of the real speed (no aliasing)

const OFF = new THREE.Color(COLORS.buttonOff);
const ON = new THREE.Color(COLORS.buttonOn);

// a per-vertex colour attribute (merged meshes keep their parts' colours)
function colorize(g: THREE.BufferGeometry, hex: number): THREE.BufferGeometry {
  const c = new THREE.Color(hex);
  const n = g.attributes.position.count;
  const a = new Float32Array(3 * n);
  for (let i = 0; i < n; i++) a.set([c.r, c.g, c.b], 3 * i);
  g.setAttribute('color', new THREE.BufferAttribute(a, 3));
  return g;
}

export interface ArrowState {
  visible: boolean;
  length_m: number;
  dir: Vec3;
}

export class VehicleObject {
  readonly name: string;
  readonly description: VehicleDescription;
  readonly group = new THREE.Group(); // pose of B in W
  readonly pickRing: THREE.Mesh;
  readonly pickBody: THREE.Mesh;
  readonly markers: THREE.InstancedMesh; // one instance per sensor, coloured off/on
  private readonly lit: boolean[];
  readonly arrows: Record<'F_int' | 'F_dis' | 'F_true', THREE.ArrowHelper>;
  readonly trails: Record<'flown' | 'reference' | 'desired', TrailLine>;
  readonly referenceMarker: THREE.Mesh;
  readonly desiredMarker: THREE.Mesh;
  private readonly ring: THREE.Mesh;
  private readonly blades: THREE.InstancedMesh;
  private readonly bladeAngles: number[] = [];
  private readonly rotorPos: Vec3[] = [];
  private readonly spins: number[] = [];
  private readonly label: THREE.Sprite;
  private readonly mats: Materials;
  selected = false;
  lastVisual: VehicleVisual | null = null;

  constructor(d: VehicleDescription, mats: Materials, root: THREE.Object3D, trailCapacity: number) {
    this.name = d.name;
    this.description = d;
    this.mats = mats;
    this.group.name = `vehicle:${d.name}`;
    const R = d.ring.radius_m;
    const tube = Math.max(d.ring.tube_radius_m, 0.008);

    // static frame: body, arms and ring extenders in one mesh (vertex colours)
    const parts: THREE.BufferGeometry[] = [];
    const part = (g: THREE.BufferGeometry, color: number, x: number, y: number, z: number, rotZ = 0) => {
      g.applyMatrix4(new THREE.Matrix4().makeRotationZ(rotZ).setPosition(x, y, z));
      parts.push(colorize(g, color));
    };
    part(new THREE.BoxGeometry(0.16, 0.16, 0.07), COLORS.body, 0, 0, 0);
    for (const r of d.rotors) {
      const [x, y] = r.position_B_m;
      part(new THREE.BoxGeometry(Math.hypot(x, y), 0.022, 0.018), COLORS.arm, x / 2, y / 2, 0, Math.atan2(y, x));
    }
    d.ring.sensors.forEach((s, i) => {
      if (i % 2 !== 0) return; // extenders at every other sensor
      const a = Math.atan2(s.position_B_m[1], s.position_B_m[0]);
      part(new THREE.BoxGeometry(R - 0.08, 0.01, 0.01), COLORS.arm, ((R + 0.08) / 2) * Math.cos(a), ((R + 0.08) / 2) * Math.sin(a), 0, a);
    });
    this.group.add(new THREE.Mesh(mergeGeometries(parts), mats.frame));
    parts.forEach((g) => g.dispose());
    // rotor discs (blue: counter-clockwise, pink: clockwise) and spinning blades
    const discs: THREE.BufferGeometry[] = [];
    for (const r of d.rotors) {
      const g = new THREE.CircleGeometry(0.125, 24);
      g.translate(r.position_B_m[0], r.position_B_m[1], 0.03);
      discs.push(colorize(g, r.spin > 0 ? COLORS.rotorCcw : COLORS.rotorCw));
      this.rotorPos.push([r.position_B_m[0], r.position_B_m[1], 0.032]);
      this.spins.push(r.spin);
      this.bladeAngles.push((this.bladeAngles.length * Math.PI) / 4);
    }
    if (discs.length) {
      this.group.add(new THREE.Mesh(mergeGeometries(discs), mats.discs));
      discs.forEach((g) => g.dispose());
    }
    this.blades = new THREE.InstancedMesh(new THREE.BoxGeometry(0.24, 0.018, 0.004), mats.blade, Math.max(1, d.rotors.length));
    this.blades.count = d.rotors.length;
    this.placeBlades();
    this.group.add(this.blades);
    // the ring
    this.ring = new THREE.Mesh(new THREE.TorusGeometry(R, tube, 10, 96), mats.ring);
    this.group.add(this.ring);
    // button markers: just outside the ring at each sensor (p_si − N_i·tube)
    const n = d.ring.sensors.length;
    this.markers = new THREE.InstancedMesh(new THREE.SphereGeometry(Math.max(0.022, tube * 1.6), 12, 8), mats.marker, Math.max(1, n));
    this.markers.count = n;
    this.lit = d.ring.sensors.map(() => false);
    const m4 = new THREE.Matrix4();
    d.ring.sensors.forEach((s, i) => {
      m4.makeTranslation(s.position_B_m[0] - s.normal_B[0] * tube, s.position_B_m[1] - s.normal_B[1] * tube, s.position_B_m[2] - s.normal_B[2] * tube);
      this.markers.setMatrixAt(i, m4);
      this.markers.setColorAt(i, OFF);
    });
    this.markers.name = `buttons:${d.name}`;
    this.group.add(this.markers);
    // pick shapes (invisible, raycast only)
    this.pickRing = new THREE.Mesh(new THREE.TorusGeometry(R, 0.05, 8, 64), mats.pick);
    this.pickRing.userData = { vehicle: d.name, kind: 'ring' };
    this.group.add(this.pickRing);
    this.pickBody = new THREE.Mesh(new THREE.CylinderGeometry(R - 0.06, R - 0.06, 0.1, 24), mats.pick);
    this.pickBody.rotation.x = Math.PI / 2;
    this.pickBody.userData = { vehicle: d.name, kind: 'body' };
    this.group.add(this.pickBody);

    this.label = makeLabel(d.name);
    this.label.position.set(0, 0, 0.32);
    this.group.add(this.label);
    root.add(this.group);

    // forces and trails live in W
    const arrow = (color: number) => {
      const a = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.1, color, 0.06, 0.035);
      a.visible = false;
      // drawn over the vehicle (an arrow from the CoM is otherwise hidden by the frame)
      for (const part of [a.line, a.cone]) {
        (part.material as THREE.Material).depthTest = false;
        part.renderOrder = 5;
      }
      root.add(a);
      return a;
    };
    this.arrows = { F_int: arrow(COLORS.F_int), F_dis: arrow(COLORS.F_dis), F_true: arrow(COLORS.F_true) };
    this.trails = {
      flown: new TrailLine(trailCapacity, mats.trail.flown, root),
      reference: new TrailLine(trailCapacity, mats.trail.reference, root),
      desired: new TrailLine(trailCapacity, mats.trail.desired, root),
    };
    const dot = new THREE.SphereGeometry(0.025, 10, 8);
    this.referenceMarker = new THREE.Mesh(dot, mats.referenceMarker);
    this.desiredMarker = new THREE.Mesh(dot, mats.desiredMarker);
    this.referenceMarker.visible = this.desiredMarker.visible = false;
    root.add(this.referenceMarker, this.desiredMarker);
  }

  update(v: VehicleVisual, trails: Trails | undefined, dt_s: number, showTrue: boolean): void {
    this.lastVisual = v;
    this.group.position.set(v.p_W_m[0], v.p_W_m[1], v.p_W_m[2]);
    const [w, x, y, z] = v.q_WB_wxyz;
    this.group.quaternion.set(x, y, z, w).normalize();
    this.ring.material = v.in_contact ? this.mats.ringContact : this.selected ? this.mats.ringSelected : this.mats.ring;
    let changed = false;
    for (let i = 0; i < this.lit.length; i++) {
      const on = v.buttons[i] === true;
      if (on === this.lit[i]) continue;
      this.lit[i] = on;
      this.markers.setColorAt(i, on ? ON : OFF);
      changed = true;
    }
    if (changed && this.markers.instanceColor) this.markers.instanceColor.needsUpdate = true;
    if (v.rotor_speed_radps && dt_s > 0) {
      for (let i = 0; i < this.bladeAngles.length; i++)
        this.bladeAngles[i] += this.spins[i] * (v.rotor_speed_radps[i] ?? 0) * ROTOR_VISUAL_RATE * dt_s * 2 * Math.PI;
      this.placeBlades();
    }
    setArrow(this.arrows.F_int, v.p_W_m, v.F_int_W_N);
    setArrow(this.arrows.F_dis, v.p_W_m, v.F_dis_W_N);
    setArrow(this.arrows.F_true, v.p_W_m, showTrue ? v.F_ext_true_W_N : null);
    placeMarker(this.referenceMarker, v.p_a_W_m);
    placeMarker(this.desiredMarker, v.p_d_W_m);
    if (trails) {
      this.trails.flown.sync(trails.flown);
      this.trails.reference.sync(trails.reference);
      this.trails.desired.sync(trails.desired);
    }
  }

  setVisible(on: boolean): void {
    this.group.visible = on;
    for (const a of Object.values(this.arrows)) if (!on) a.visible = false;
    for (const t of Object.values(this.trails)) t.line.visible = on;
    if (!on) this.referenceMarker.visible = this.desiredMarker.visible = false;
  }

  arrowState(key: 'F_int' | 'F_dis' | 'F_true'): ArrowState {
    const a = this.arrows[key];
    const len = a.visible ? a.line.scale.y + a.cone.scale.y : 0;
    const d = new THREE.Vector3(0, 1, 0).applyQuaternion(a.quaternion);
    return { visible: a.visible, length_m: len, dir: [d.x, d.y, d.z] };
  }

  // what the markers show (their instance colours), one per sensor
  buttonsLit(): boolean[] {
    return [...this.lit];
  }

  private placeBlades(): void {
    const m = new THREE.Matrix4();
    this.rotorPos.forEach((p, i) => {
      m.makeRotationZ(this.bladeAngles[i]).setPosition(p[0], p[1], p[2]);
      this.blades.setMatrixAt(i, m);
    });
    this.blades.instanceMatrix.needsUpdate = true;
  }

  dispose(root: THREE.Object3D): void {
    root.remove(this.group, this.referenceMarker, this.desiredMarker, ...Object.values(this.arrows));
    for (const t of Object.values(this.trails)) t.dispose(root);
    this.group.traverse((o) => {
      if (o instanceof THREE.Mesh) o.geometry.dispose();
    });
    (this.label.material as THREE.SpriteMaterial).map?.dispose();
    this.label.material.dispose();
    for (const a of Object.values(this.arrows)) a.dispose();
  }
}

const tmpDir = new THREE.Vector3();
function setArrow(a: THREE.ArrowHelper, origin: Vec3, F: Vec3 | null): void {
  const n = F ? Math.hypot(F[0], F[1], F[2]) : 0;
  if (!F || !(n >= MIN_ARROW_N)) {
    a.visible = false;
    return;
  }
  a.visible = true;
  a.position.set(origin[0], origin[1], origin[2]);
  tmpDir.set(F[0] / n, F[1] / n, F[2] / n);
  a.setDirection(tmpDir);
  const len = Math.min(n * FORCE_SCALE_M_PER_N, 2.5);
  a.setLength(len, Math.min(0.08, len * 0.4), Math.min(0.045, len * 0.25));
}

function placeMarker(m: THREE.Mesh, p: Vec3 | null): void {
  if (!p) {
    m.visible = false;
    return;
  }
  m.visible = true;
  m.position.set(p[0], p[1], p[2]);
}

function makeLabel(text: string): THREE.Sprite {
  const canvas = document.createElement('canvas');
  canvas.width = 256;
  canvas.height = 64;
  const g = canvas.getContext('2d')!;
  g.font = 'bold 34px system-ui, sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.lineWidth = 6;
  g.strokeStyle = 'rgba(0,0,0,0.75)';
  g.strokeText(text, 128, 32);
  g.fillStyle = '#ffffff';
  g.fillText(text, 128, 32);
  const tex = new THREE.CanvasTexture(canvas);
  tex.colorSpace = THREE.SRGBColorSpace;
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true }));
  s.scale.set(0.5, 0.125, 1);
  s.renderOrder = 10;
  return s;
}
