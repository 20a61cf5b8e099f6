// An avatar (engine/avatar.hpp): a display capsule standing at body_p_W_m (feet), a head,
// an arm from the shoulder to the hand, and the hand that really touches (lit on contact).
//   (AvatarVisual) => poses
import * as THREE from 'three';
import type { AvatarVisual } from '../state/visuals';
import type { Materials } from './materials';

const HEIGHT_M = 1.75;
const RADIUS_M = 0.2;
const SHOULDER_M = 1.42;

export class AvatarObject {
  readonly name: string;
  private readonly body: THREE.Group = new THREE.Group();
  private readonly hand: THREE.Mesh;
  private readonly arm: THREE.Line;
  private readonly armPositions = new Float32Array(6);
  private readonly mats: Materials;
  lastVisual: AvatarVisual | null = null;

  constructor(name: string, mats: Materials, root: THREE.Object3D) {
    this.name = name;
    this.mats = mats;
    const trunk = new THREE.Mesh(new THREE.CapsuleGeometry(RADIUS_M, HEIGHT_M - 2 * RADIUS_M - 0.25, 6, 14), mats.avatar);
    trunk.rotation.x = Math.PI / 2; // capsule axis along z
    trunk.position.z = (HEIGHT_M - 0.25) / 2;
    const head = new THREE.Mesh(new THREE.SphereGeometry(0.12, 14, 10), mats.avatar);
    head.position.z = HEIGHT_M - 0.12;
    this.body.add(trunk, head);
    this.hand = new THREE.Mesh(new THREE.SphereGeometry(0.04, 14, 10), mats.hand);
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.BufferAttribute(this.armPositions, 3));
    this.arm = new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0xd7ccc8 }));
    this.arm.frustumCulled = false;
    root.add(this.body, this.hand, this.arm);
  }

  update(a: AvatarVisual): void {
    this.lastVisual = a;
    const [hx, hy, hz] = a.hand_p_W_m;
    this.hand.position.set(hx, hy, hz);
    this.hand.material = a.in_contact ? this.mats.handContact : this.mats.hand;
    if (a.body_p_W_m) {
      const [bx, by, bz] = a.body_p_W_m;
      this.body.visible = this.arm.visible = true;
      this.body.position.set(bx, by, bz);
      this.body.rotation.z = Math.atan2(hy - by, hx - bx); // turned toward the hand
      const sx = bx + Math.cos(this.body.rotation.z) * RADIUS_M * 0.8;
      const sy = by + Math.sin(this.body.rotation.z) * RADIUS_M * 0.8;
      this.armPositions.set([sx, sy, bz + SHOULDER_M, hx, hy, hz]);
      (this.arm.geometry.attributes.position as THREE.BufferAttribute).needsUpdate = true;
    } else {
      this.body.visible = this.arm.visible = false; // replay: the body is not recorded
    }
  }

  dispose(root: THREE.Object3D): void {
    root.remove(this.body, this.hand, this.arm);
    this.body.traverse((o) => {
      if (o instanceof THREE.Mesh) o.geometry.dispose();
    });
    this.hand.geometry.dispose();
    this.arm.geometry.dispose();
  }
}
