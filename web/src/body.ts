// A low-poly footballer made in code from the skeleton's own bone lengths
// (so it fits every generated player) and skinned to its 24 joints: tapered
// limbs and torso with rounded joints, hands, boots, a head with hair, kit
// colours and a number on the back. Every joint rotation the model emits
// drives it (global rotations → each bone's rotation relative to its parent).
import * as THREE from 'three';


/** Kit and skin colours. */
export interface Kit {
  shirt: string;
  shorts: string;
  socks: string;
  boots: string;
  skin: string;
  hair: string;
  number: number;
}

export const HOME_KIT: Kit = { shirt: '#c8102e', shorts: '#ffffff', socks: '#c8102e', boots: '#151515', skin: '#d9a57c', hair: '#2a1b12', number: 10 };

/** What the body needs of a frame: joint positions (24 × xyz) and global rotations (24 × xyzw). */
export interface Posed {
  joints: ArrayLike<number>;
  rotations: ArrayLike<number>;
}

/** One tapered piece from joint `from` to its child `to`, skinned to `from`'s bone. */
interface Piece {
  from: number;
  to: number;
  r0: number;
  r1: number;
  /** Width across the body ÷ depth (the torso is flatter than round). */
  wide?: number;
  /** Colour by position along the piece (0 at `from`, 1 at `to`). */
  colour: (t: number) => string;
  /** Extends the piece beyond `to` by this share of its length (hands, toes). */
  extend?: number;
}

function pieces(k: Kit): Piece[] {
  const c = (x: string) => () => x;
  const split = (at: number, a: string, b: string) => (t: number) => (t < at ? a : b);
  const limbs: Piece[] = [];
  for (const [hip, knee, ankle, foot] of [[1, 4, 7, 10], [2, 5, 8, 11]]) {
    limbs.push(
      { from: 0, to: hip, r0: 0.1, r1: 0.09, colour: c(k.shorts) },
      { from: hip, to: knee, r0: 0.088, r1: 0.058, colour: split(0.5, k.shorts, k.skin) },
      { from: knee, to: ankle, r0: 0.056, r1: 0.04, colour: split(0.22, k.skin, k.socks) },
      { from: ankle, to: foot, r0: 0.046, r1: 0.038, colour: c(k.boots), extend: 0.45 },
    );
  }
  for (const [collar, shoulder, elbow, wrist, hand] of [[13, 16, 18, 20, 22], [14, 17, 19, 21, 23]]) {
    limbs.push(
      { from: 9, to: collar, r0: 0.075, r1: 0.065, colour: c(k.shirt) },
      { from: collar, to: shoulder, r0: 0.065, r1: 0.058, colour: c(k.shirt) },
      { from: shoulder, to: elbow, r0: 0.052, r1: 0.04, colour: split(0.45, k.shirt, k.skin) },
      { from: elbow, to: wrist, r0: 0.039, r1: 0.031, colour: c(k.skin) },
      { from: wrist, to: hand, r0: 0.033, r1: 0.028, colour: c(k.skin), extend: 0.6 },
    );
  }
  return [
    { from: 0, to: 3, r0: 0.13, r1: 0.12, wide: 1.35, colour: split(0.55, k.shorts, k.shirt) },
    { from: 3, to: 6, r0: 0.12, r1: 0.125, wide: 1.35, colour: c(k.shirt) },
    { from: 6, to: 9, r0: 0.125, r1: 0.13, wide: 1.4, colour: c(k.shirt) },
    { from: 9, to: 12, r0: 0.125, r1: 0.06, wide: 1.45, colour: c(k.shirt) },
    { from: 12, to: 15, r0: 0.05, r1: 0.048, colour: c(k.skin) },
    ...limbs,
  ];
}

/** Offsets of each joint from its parent (`parents[j]`, −1 for the root) in
 *  the parent's frame, from any posed frame. */
export function restOffsets(f: Posed, parents: readonly number[]): THREE.Vector3[] {
  const out: THREE.Vector3[] = [];
  for (let j = 0; j < parents.length; j++) {
    const p = parents[j];
    if (p < 0) { out.push(new THREE.Vector3()); continue; }
    const d = new THREE.Vector3(f.joints[j * 3] - f.joints[p * 3], f.joints[j * 3 + 1] - f.joints[p * 3 + 1], f.joints[j * 3 + 2] - f.joints[p * 3 + 2]);
    const q = new THREE.Quaternion(f.rotations[p * 4], f.rotations[p * 4 + 1], f.rotations[p * 4 + 2], f.rotations[p * 4 + 3]);
    out.push(d.applyQuaternion(q.invert()));
  }
  return out;
}

/** Accumulates skinned geometry in the rest pose. */
class Builder {
  pos: number[] = [];
  col: number[] = [];
  idx: number[] = [];
  skinIndex: number[] = [];
  skinWeight: number[] = [];
  index: number[] = [];

  /** Adds a geometry placed by `m`, coloured per vertex, skinned by `skin(vertex in rest space)`. */
  add(g: THREE.BufferGeometry, m: THREE.Matrix4, colour: (v: THREE.Vector3) => THREE.Color, skin: (v: THREE.Vector3) => [number, number, number, number]) {
    const base = this.pos.length / 3;
    const p = g.getAttribute('position');
    const v = new THREE.Vector3();
    for (let i = 0; i < p.count; i++) {
      v.fromBufferAttribute(p, i);
      const local = v.clone();
      v.applyMatrix4(m);
      this.pos.push(v.x, v.y, v.z);
      const c = colour(local);
      this.col.push(c.r, c.g, c.b);
      const [a, wa, b, wb] = skin(local);
      this.skinIndex.push(a, b, 0, 0);
      this.skinWeight.push(wa, wb, 0, 0);
    }
    const gi = g.getIndex();
    if (gi) for (let i = 0; i < gi.count; i++) this.index.push(base + gi.getX(i));
    else for (let i = 0; i < p.count; i++) this.index.push(base + i);
  }

  geometry(): THREE.BufferGeometry {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(this.pos, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(this.col, 3));
    g.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(this.skinIndex, 4));
    g.setAttribute('skinWeight', new THREE.Float32BufferAttribute(this.skinWeight, 4));
    g.setIndex(this.index);
    g.computeVertexNormals();
    return g;
  }
}

/** The skinned player. */
export class PlayerBody {
  readonly mesh: THREE.SkinnedMesh;
  readonly bones: THREE.Bone[] = [];
  private tmp = new THREE.Quaternion();
  private parentInv = new THREE.Quaternion();

  /** Each joint's parent, as the wasm module's contract gives it. */
  private readonly parents: readonly number[];

  /** `parents`: the skeleton's joint parents (SMPL-24, `Contract.parents`). */
  constructor(rest: Posed, parents: readonly number[], kit: Kit = HOME_KIT, low = false) {
    this.parents = parents;
    const offsets = restOffsets(rest, parents);
    // Rest positions: the skeleton with every rotation the identity.
    const restPos: THREE.Vector3[] = [];
    for (let j = 0; j < 24; j++) {
      const b = new THREE.Bone();
      b.name = `joint${j}`;
      b.position.copy(offsets[j]);
      this.bones.push(b);
      if (this.parents[j] >= 0) this.bones[this.parents[j]].add(b);
      restPos.push(this.parents[j] < 0 ? new THREE.Vector3() : restPos[this.parents[j]].clone().add(offsets[j]));
    }
    const radial = low ? 7 : 10;
    const build = new Builder();
    const colour = (s: string) => new THREE.Color(s);
    for (const piece of pieces(kit)) {
      const a = restPos[piece.from], b0 = restPos[piece.to];
      const dir = b0.clone().sub(a);
      const len0 = dir.length();
      if (len0 < 1e-4) continue;
      const len = len0 * (1 + (piece.extend ?? 0));
      const g = new THREE.CylinderGeometry(piece.r1, piece.r0, len, radial, 3, false);
      g.translate(0, len / 2, 0);
      g.scale(piece.wide ?? 1, 1, 1);
      const m = new THREE.Matrix4().compose(a, new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir.clone().normalize()), new THREE.Vector3(1, 1, 1));
      const parent = this.parents[piece.from];
      build.add(g, m, (v) => colour(piece.colour(v.y / len0)), (v) => {
        // Along the piece: its own bone, blended with the parent's near the
        // start and the child's near the end, so joints bend without a crease.
        const t = v.y / len0;
        if (t < 0.18 && parent >= 0) return [piece.from, 0.5 + (t / 0.18) * 0.5, parent, 0.5 - (t / 0.18) * 0.5];
        if (t > 0.82 && t <= 1 && !piece.extend) { const w = ((t - 0.82) / 0.18) * 0.5; return [piece.from, 1 - w, piece.to, w]; }
        return [piece.from, 1, 0, 0];
      });
    }
    // Rounded joints: a sphere at each knee, elbow, hip and shoulder.
    for (const [j, r, c] of [[4, 0.058, kit.skin], [5, 0.058, kit.skin], [18, 0.041, kit.skin], [19, 0.041, kit.skin], [16, 0.058, kit.shirt], [17, 0.058, kit.shirt], [1, 0.09, kit.shorts], [2, 0.09, kit.shorts], [7, 0.045, kit.socks], [8, 0.045, kit.socks]] as [number, number, string][]) {
      const g = new THREE.SphereGeometry(r, radial, Math.max(4, radial - 3));
      const m = new THREE.Matrix4().makeTranslation(restPos[j].x, restPos[j].y, restPos[j].z);
      build.add(g, m, () => colour(c), () => [this.parents[j], 0.5, j, 0.5]);
    }
    // The head, with hair over its top and back.
    const headR = 0.105;
    const head = new THREE.SphereGeometry(headR, radial + 2, radial);
    const hc = restPos[15].clone().add(new THREE.Vector3(0, 0.085, 0.015));
    build.add(head, new THREE.Matrix4().makeTranslation(hc.x, hc.y, hc.z), (v) => colour(v.y > 0.01 || (v.z < -0.02 && v.y > -0.05) ? kit.hair : kit.skin), () => [15, 1, 0, 0]);
    const geometry = build.geometry();
    const material = low
      ? new THREE.MeshLambertMaterial({ vertexColors: true })
      : new THREE.MeshStandardMaterial({ vertexColors: true, roughness: 0.65 });
    this.mesh = new THREE.SkinnedMesh(geometry, material);
    this.mesh.castShadow = true;
    this.mesh.frustumCulled = false;
    this.mesh.add(this.bones[0]);
    this.mesh.bind(new THREE.Skeleton(this.bones));
    this.bones[9].add(numberPlate(kit, restPos[9], restPos[6]));
  }

  /** Poses the body: root at the pelvis, each bone's rotation relative to its parent. */
  pose(f: Posed, origin: [number, number] = [0, 0]) {
    const q = (j: number, out: THREE.Quaternion) => out.set(f.rotations[j * 4], f.rotations[j * 4 + 1], f.rotations[j * 4 + 2], f.rotations[j * 4 + 3]);
    this.bones[0].position.set(f.joints[0] + origin[0], f.joints[1], f.joints[2] + origin[1]);
    q(0, this.bones[0].quaternion);
    for (let j = 1; j < 24; j++) {
      q(this.parents[j], this.parentInv).invert();
      this.bones[j].quaternion.copy(this.parentInv.multiply(q(j, this.tmp)));
    }
    this.mesh.updateMatrixWorld(true);
  }

  /** A vertex's posed position (CPU skinning; for tests and tools). */
  vertex(i: number): THREE.Vector3 {
    const v = new THREE.Vector3().fromBufferAttribute(this.mesh.geometry.getAttribute('position'), i);
    this.mesh.applyBoneTransform(i, v);
    return v.applyMatrix4(this.mesh.matrixWorld);
  }

  dispose() {
    this.mesh.geometry.dispose();
    (this.mesh.material as THREE.Material).dispose();
  }
}

/** The shirt number, on the back (a plane on the upper-spine bone). */
function numberPlate(kit: Kit, chest: THREE.Vector3, belly: THREE.Vector3): THREE.Object3D {
  const holder = new THREE.Group();
  if (typeof document === 'undefined') return holder;
  const c = document.createElement('canvas');
  c.width = 64; c.height = 64;
  const g = c.getContext('2d');
  if (!g) return holder;
  g.fillStyle = '#ffffff';
  g.font = 'bold 46px system-ui, sans-serif';
  g.textAlign = 'center';
  g.textBaseline = 'middle';
  g.fillText(String(kit.number), 32, 34);
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  const plane = new THREE.Mesh(new THREE.PlaneGeometry(0.2, 0.2), new THREE.MeshBasicMaterial({ map: t, transparent: true, depthWrite: false }));
  // Behind the back, facing backwards (−z of the body), half-way down the chest.
  plane.position.set(0, (belly.y - chest.y) * 0.45, -0.138);
  plane.rotation.y = Math.PI;
  holder.add(plane);
  return holder;
}
