// The skinned body: every joint rotation drives it, and a rotation moves
// only the vertices weighted to that joint's bone or to bones below it.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import * as THREE from 'three';
import { PlayerBody, restOffsets } from '../.unit-build/body.js';

/** SMPL-24 parents, as the wasm module's contract gives them (crates/smg-core/src/skeleton.rs). */
const PARENTS = [-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19, 20, 21];

/** A rough SMPL-24 rest skeleton (offsets in metres, parent frame). */
const OFFSETS = [
  [0, 0.95, 0], [0.09, -0.07, 0], [-0.09, -0.07, 0], [0, 0.11, -0.02], [0.01, -0.39, 0], [-0.01, -0.39, 0],
  [0, 0.14, 0.01], [0, -0.41, -0.04], [0, -0.41, -0.04], [0, 0.06, 0.02], [0, -0.06, 0.12], [0, -0.06, 0.12],
  [0, 0.21, -0.03], [0.08, 0.12, -0.01], [-0.08, 0.12, -0.01], [0, 0.09, 0.05], [0.12, 0.04, -0.02], [-0.12, 0.04, -0.02],
  [0.26, 0, -0.02], [-0.26, 0, -0.02], [0.25, 0.01, 0], [-0.25, 0.01, 0], [0.08, -0.01, -0.01], [-0.08, -0.01, -0.01],
];

/** Joint positions and global rotations of local rotations `local` (forward kinematics). */
function frame(local) {
  const joints = [], rotations = [];
  const g = [], p = [];
  for (let j = 0; j < 24; j++) {
    const par = PARENTS[j];
    const q = local[j] ?? new THREE.Quaternion();
    const off = new THREE.Vector3(...OFFSETS[j]);
    if (par < 0) { g.push(q.clone()); p.push(off); }
    else { g.push(g[par].clone().multiply(q)); p.push(p[par].clone().add(off.applyQuaternion(g[par]))); }
    joints.push(p[j].x, p[j].y, p[j].z);
    rotations.push(g[j].x, g[j].y, g[j].z, g[j].w);
  }
  return { joints, rotations };
}

/** Bones at or below `j`. */
function subtree(j) {
  const out = new Set([j]);
  for (let k = 0; k < 24; k++) if (out.has(PARENTS[k])) out.add(k);
  return out;
}

test('the rest offsets are recovered from a posed frame', () => {
  const bent = frame({ 18: new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), 1.2), 0: new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), 0.7) });
  const o = restOffsets(bent, PARENTS);
  for (let j = 1; j < 24; j++) {
    assert.ok(o[j].distanceTo(new THREE.Vector3(...OFFSETS[j])) < 1e-5, `joint ${j}`);
  }
});

test('bending one elbow moves only the vertices weighted to it or below it', () => {
  const rest = frame({});
  const body = new PlayerBody(rest, PARENTS);
  body.pose(rest);
  const n = body.mesh.geometry.getAttribute('position').count;
  const before = Array.from({ length: n }, (_, i) => body.vertex(i));
  const elbow = 18;
  body.pose(frame({ [elbow]: new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 1, 0), Math.PI / 2) }));
  const below = subtree(elbow);
  const idx = body.mesh.geometry.getAttribute('skinIndex');
  const w = body.mesh.geometry.getAttribute('skinWeight');
  let moved = 0, weighted = 0;
  for (let i = 0; i < n; i++) {
    const onIt = [0, 1, 2, 3].some((k) => w.getComponent(i, k) > 0 && below.has(idx.getComponent(i, k)));
    const d = body.vertex(i).distanceTo(before[i]);
    if (!onIt) assert.ok(d < 1e-5, `vertex ${i} (not weighted to the elbow or below) moved ${d}`);
    else { weighted++; if (d > 0.01) moved++; }
  }
  assert.ok(weighted > 50 && moved > 0.8 * weighted, `${moved} of ${weighted} weighted vertices moved`);
});

test('every joint has vertices that follow it', () => {
  const body = new PlayerBody(frame({}), PARENTS);
  const idx = body.mesh.geometry.getAttribute('skinIndex');
  const w = body.mesh.geometry.getAttribute('skinWeight');
  const used = new Set();
  for (let i = 0; i < idx.count; i++) for (let k = 0; k < 4; k++) if (w.getComponent(i, k) > 0) used.add(idx.getComponent(i, k));
  // The hands' and feet's end joints (22, 23, 10, 11) rotate nothing below them.
  for (let j = 0; j < 24; j++) if (![10, 11, 22, 23].includes(j)) assert.ok(used.has(j), `joint ${j} drives no vertex`);
});
