// SceneView: the three.js 3D view — ground grid (W: x north, y west, z up), vehicles,
// avatars, force arrows, trails; orbit/zoom camera with a follow-a-vehicle mode; picking
// of ring points and vehicles; projection of sensors to the screen (debug hook, tests).
//   (descriptions) => objects;  (visuals, trails, dt) => drawn frame
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import type { Vec3, VehicleDescription } from '../protocol/messages';
import { angleOfBodyPoint, nearestSensor } from '../state/ring_geometry';
import type { Trails } from '../state/world_model';
import type { AvatarVisual, VehicleVisual } from '../state/visuals';
import { AvatarObject } from './avatar_object';
import { Materials } from './materials';
import { ResolutionGovernor } from './resolution_governor';
import { VehicleObject } from './vehicle_object';

export interface PickResult {
  vehicle: string;
  kind: 'ring' | 'body';
  point_W_m: Vec3;
  angle_rad: number; // ring angle in B of the picked point
  sensor: number | null; // nearest sensor (1-based)
}

export interface SceneState {
  camera: { position: Vec3; target: Vec3 };
  follow: boolean;
  showTrue: boolean;
  selected: string | null;
  vehicles: {
    name: string;
    visible: boolean;
    position: Vec3;
    q_WB_wxyz: [number, number, number, number];
    buttonsLit: boolean[];
    arrows: Record<'F_int' | 'F_dis' | 'F_true', { visible: boolean; length_m: number; dir: Vec3 }>;
    trails: Record<'flown' | 'reference' | 'desired', number>;
  }[];
  avatars: { name: string; hand: Vec3 | null }[];
}

export class SceneView {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera: THREE.PerspectiveCamera;
  readonly controls: OrbitControls;
  readonly canvas: HTMLCanvasElement;
  private readonly mats = new Materials();
  private readonly root = new THREE.Group();
  private readonly vehicles = new Map<string, VehicleObject>();
  private readonly avatars = new Map<string, AvatarObject>();
  private readonly raycaster = new THREE.Raycaster();
  private readonly trailCapacity: number;
  private followTarget = new THREE.Vector3();
  readonly software: boolean;
  // dynamic resolution (off with ?resolution=fixed): the backing store shrinks while frames
  // come slower than 30 fps, and grows back while they come faster than 50
  readonly governor: ResolutionGovernor | null;
  private readonly basePixelRatio: number;
  selected: string | null = null;
  follow = false;
  showTrue = true;

  constructor(container: HTMLElement, trailCapacity: number) {
    this.trailCapacity = trailCapacity;
    // a software renderer (no GPU: SwiftShader, llvmpipe) gets no MSAA and 1 px per CSS px
    this.software = isSoftwareRenderer();
    this.renderer = new THREE.WebGLRenderer({ antialias: !this.software, powerPreference: 'high-performance' });
    this.basePixelRatio = this.software ? 1 : Math.min(window.devicePixelRatio || 1, 2);
    this.renderer.setPixelRatio(this.basePixelRatio);
    this.governor = new URLSearchParams(location.search).get('resolution') === 'fixed' ? null : new ResolutionGovernor();
    this.canvas = this.renderer.domElement;
    this.canvas.className = 'scene-canvas';
    container.appendChild(this.canvas);

    this.scene.background = new THREE.Color(0x1b2430);
    this.scene.add(this.root);
    this.camera = new THREE.PerspectiveCamera(50, 1, 0.05, 200);
    this.camera.up.set(0, 0, 1); // W is z-up
    this.camera.position.set(-3.2, -3.6, 2.6);
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.target.set(0, 0, 0.9);
    this.controls.enableDamping = false;
    this.controls.maxDistance = 60;
    this.controls.update();

    const hemi = new THREE.HemisphereLight(0xe3f2fd, 0x37474f, 1.6);
    hemi.position.set(0, 0, 10);
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, -2, 6);
    this.scene.add(hemi, sun);

    // ground: 10 × 10 m arena (paper §4), 0.5 m cells, grid in the x-y plane
    const grid = new THREE.GridHelper(10, 20, 0x78909c, 0x3b4a59);
    grid.rotation.x = Math.PI / 2;
    this.scene.add(grid);
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(10, 10), new THREE.MeshBasicMaterial({ color: 0x223040 }));
    ground.position.z = -0.002;
    this.scene.add(ground);
    const axes = new THREE.AxesHelper(0.5); // x red (north), y green (west), z blue (up)
    axes.position.z = 0.002;
    this.scene.add(axes);

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  resize(): void {
    const parent = this.canvas.parentElement;
    if (!parent) return;
    const w = Math.max(1, parent.clientWidth), h = Math.max(1, parent.clientHeight);
    this.renderer.setSize(w, h, false);
    this.canvas.style.width = w + 'px';
    this.canvas.style.height = h + 'px';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  // (Re)builds the vehicles whose description changed; keeps the others.
  setVehicles(descriptions: VehicleDescription[]): void {
    const keep = new Set<string>();
    for (const d of descriptions) {
      keep.add(d.name);
      const old = this.vehicles.get(d.name);
      if (old && JSON.stringify(old.description) === JSON.stringify(d)) continue;
      old?.dispose(this.root);
      this.vehicles.set(d.name, new VehicleObject(d, this.mats, this.root, this.trailCapacity));
    }
    for (const [name, v] of this.vehicles)
      if (!keep.has(name)) {
        v.dispose(this.root);
        this.vehicles.delete(name);
      }
    this.setSelected(this.selected);
  }

  setSelected(name: string | null): void {
    this.selected = name;
    for (const v of this.vehicles.values()) v.selected = v.name === name;
  }

  update(visuals: VehicleVisual[], avatars: AvatarVisual[], trailsOf: (name: string) => Trails | undefined, dt_s: number): void {
    const seen = new Set<string>();
    for (const vis of visuals) {
      const obj = this.vehicles.get(vis.name);
      if (!obj) continue;
      seen.add(vis.name);
      obj.setVisible(true);
      obj.update(vis, trailsOf(vis.name), dt_s, this.showTrue);
    }
    for (const [name, obj] of this.vehicles) if (!seen.has(name)) obj.setVisible(false);

    const seenA = new Set<string>();
    for (const a of avatars) {
      seenA.add(a.name);
      let obj = this.avatars.get(a.name);
      if (!obj) {
        obj = new AvatarObject(a.name, this.mats, this.root);
        this.avatars.set(a.name, obj);
      }
      obj.update(a);
    }
    for (const [name, obj] of this.avatars)
      if (!seenA.has(name)) {
        obj.dispose(this.root);
        this.avatars.delete(name);
      }

    if (this.follow && this.selected) {
      const obj = this.vehicles.get(this.selected);
      if (obj?.lastVisual) {
        const p = obj.group.position;
        this.followTarget.copy(p).sub(this.controls.target);
        this.controls.target.add(this.followTarget);
        this.camera.position.add(this.followTarget);
      }
    }
  }

  render(): void {
    this.controls.update();
    if (this.governor?.frame(performance.now())) {
      this.renderer.setPixelRatio(this.basePixelRatio * this.governor.scale);
      this.resize();
    }
    this.renderer.render(this.scene, this.camera);
  }

  // Backing-store pixels per CSS pixel now (base ratio × the governor's scale).
  get pixelRatio(): number {
    return this.renderer.getPixelRatio();
  }

  // The ring point or vehicle under a client (CSS pixel) position; rings win over bodies.
  pick(clientX: number, clientY: number): PickResult | null {
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const targets: THREE.Object3D[] = [];
    for (const v of this.vehicles.values()) if (v.group.visible) targets.push(v.pickRing, v.pickBody);
    const hits = this.raycaster.intersectObjects(targets, false);
    if (hits.length === 0) return null;
    const ring = hits.find((h) => h.object.userData.kind === 'ring');
    const hit = ring && (hits[0].object.userData.kind === 'ring' || ring.distance - hits[0].distance < 0.15) ? ring : hits[0];
    const name = hit.object.userData.vehicle as string;
    const obj = this.vehicles.get(name)!;
    const local = obj.group.worldToLocal(hit.point.clone());
    const angle = angleOfBodyPoint([local.x, local.y, local.z]);
    return {
      vehicle: name,
      kind: hit.object.userData.kind,
      point_W_m: [hit.point.x, hit.point.y, hit.point.z],
      angle_rad: angle,
      sensor: nearestSensor(obj.description.ring, angle),
    };
  }

  // Where a point given in a vehicle's B frame appears on the page (CSS px), or null
  // when it is behind the camera.
  bodyPointToClient(vehicle: string, p_B: Vec3): { x: number; y: number; depth_m: number } | null {
    const obj = this.vehicles.get(vehicle);
    if (!obj) return null;
    obj.group.updateMatrixWorld(true);
    const p = obj.group.localToWorld(new THREE.Vector3(p_B[0], p_B[1], p_B[2]));
    this.camera.updateMatrixWorld(true);
    const depth_m = p.distanceTo(this.camera.position);
    const ndc = p.project(this.camera);
    if (ndc.z > 1 || ndc.z < -1) return null;
    const rect = this.canvas.getBoundingClientRect();
    return { x: rect.left + ((ndc.x + 1) / 2) * rect.width, y: rect.top + ((1 - ndc.y) / 2) * rect.height, depth_m };
  }

  sensorToClient(vehicle: string, sensor: number): { x: number; y: number; depth_m: number } | null {
    const s = this.vehicles.get(vehicle)?.description.ring.sensors.find((x) => x.number === sensor);
    return s ? this.bodyPointToClient(vehicle, s.position_B_m) : null;
  }

  // Puts the camera on a vehicle (or the arena centre) from a default direction.
  frame(name: string | null): void {
    const obj = name ? this.vehicles.get(name) : undefined;
    const c = obj ? obj.group.position.clone() : new THREE.Vector3(0, 0, 0.9);
    this.controls.target.copy(c);
    this.camera.position.copy(c).add(new THREE.Vector3(-2.0, -2.4, 1.5));
    this.controls.update();
  }

  // Puts every vehicle in view (first frame of a world, "frame all").
  frameAll(): void {
    const box = new THREE.Box3();
    for (const v of this.vehicles.values()) if (v.lastVisual) box.expandByPoint(v.group.position);
    if (box.isEmpty()) return this.frame(null);
    const c = box.getCenter(new THREE.Vector3());
    const r = Math.max(0.8, box.getSize(new THREE.Vector3()).length() / 2 + 0.6);
    const vHalf = ((this.camera.fov / 2) * Math.PI) / 180;
    const hHalf = Math.atan(Math.tan(vHalf) * this.camera.aspect);
    const d = r / Math.sin(Math.min(vHalf, hHalf));
    this.controls.target.copy(c);
    this.camera.position.copy(c).add(new THREE.Vector3(-0.55, -0.65, 0.52).normalize().multiplyScalar(d));
    this.controls.update();
  }

  state(): SceneState {
    const v3 = (v: THREE.Vector3): Vec3 => [v.x, v.y, v.z];
    return {
      camera: { position: v3(this.camera.position), target: v3(this.controls.target) },
      follow: this.follow,
      showTrue: this.showTrue,
      selected: this.selected,
      vehicles: [...this.vehicles.values()].map((o) => ({
        name: o.name,
        visible: o.group.visible,
        position: v3(o.group.position),
        q_WB_wxyz: [o.group.quaternion.w, o.group.quaternion.x, o.group.quaternion.y, o.group.quaternion.z],
        buttonsLit: o.buttonsLit(),
        arrows: { F_int: o.arrowState('F_int'), F_dis: o.arrowState('F_dis'), F_true: o.arrowState('F_true') },
        trails: { flown: o.trails.flown.count, reference: o.trails.reference.count, desired: o.trails.desired.count },
      })),
      avatars: [...this.avatars.values()].map((a) => ({ name: a.name, hand: a.lastVisual ? a.lastVisual.hand_p_W_m : null })),
    };
  }
}

// Whether WebGL runs on a CPU rasteriser (then MSAA and high pixel ratios cost most of the
// frame time). ?quality=low forces the cheap mode, ?quality=high the full one.
function isSoftwareRenderer(): boolean {
  const q = new URLSearchParams(location.search).get('quality');
  if (q === 'low') return true;
  if (q === 'high') return false;
  try {
    const gl = document.createElement('canvas').getContext('webgl');
    if (!gl) return false;
    const ext = gl.getExtension('WEBGL_debug_renderer_info');
    const name = String(ext ? gl.getParameter(ext.UNMASKED_RENDERER_WEBGL) : gl.getParameter(gl.RENDERER));
    gl.getExtension('WEBGL_lose_context')?.loseContext();
    return /swiftshader|llvmpipe|software|softpipe/i.test(name);
  } catch {
    return false;
  }
}
