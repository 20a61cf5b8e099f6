// Shared materials and colours of the 3D view (one instance each: swapping a marker's
// material is how a button lights up).
import * as THREE from 'three';

export const COLORS = {
  F_int: 0xe53935, // F̂_int: red
  F_dis: 0x2e7d32, // F̂_dis: green
  F_true: 0x9e9e9e, // true external force: grey
  flown: 0xeceff1,
  reference: 0xffa726, // p_a
  desired: 0x29b6f6, // p_d
  ring: 0xb0bec5,
  ringSelected: 0xffeb3b,
  ringContact: 0xff7043,
  buttonOff: 0x455a64,
  buttonOn: 0xffea00,
  body: 0x37474f,
  arm: 0x263238,
  rotorCcw: 0x4fc3f7,
  rotorCw: 0xf06292,
  avatar: 0x8d6e63,
  hand: 0xffcc80,
  handContact: 0xff5722,
} as const;

export class Materials {
  readonly ring = new THREE.MeshLambertMaterial({ color: COLORS.ring });
  readonly ringSelected = new THREE.MeshLambertMaterial({ color: COLORS.ringSelected, emissive: 0x443300 });
  readonly ringContact = new THREE.MeshLambertMaterial({ color: COLORS.ringContact, emissive: 0x441100 });
  readonly marker = new THREE.MeshBasicMaterial({ color: 0xffffff }); // instance colours: off / on
  readonly frame = new THREE.MeshLambertMaterial({ vertexColors: true });
  readonly discs = new THREE.MeshBasicMaterial({ vertexColors: true, transparent: true, opacity: 0.35, side: THREE.DoubleSide, depthWrite: false });
  readonly blade = new THREE.MeshBasicMaterial({ color: 0x212121 });
  readonly pick = new THREE.MeshBasicMaterial({ visible: false }); // raycast-only shapes
  readonly avatar = new THREE.MeshLambertMaterial({ color: COLORS.avatar, transparent: true, opacity: 0.85 });
  readonly hand = new THREE.MeshLambertMaterial({ color: COLORS.hand });
  readonly handContact = new THREE.MeshBasicMaterial({ color: COLORS.handContact });
  readonly referenceMarker = new THREE.MeshBasicMaterial({ color: COLORS.reference });
  readonly desiredMarker = new THREE.MeshBasicMaterial({ color: COLORS.desired });
  readonly trail = {
    flown: new THREE.LineBasicMaterial({ color: COLORS.flown, transparent: true, opacity: 0.8 }),
    reference: new THREE.LineBasicMaterial({ color: COLORS.reference }),
    desired: new THREE.LineBasicMaterial({ color: COLORS.desired }),
  };
}
