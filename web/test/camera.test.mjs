// The follow camera (web/src/camera.ts): behind the direction of travel,
// eased without jolts, held while the user orbits, two presets; and the
// camera-relative arrows.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { FollowCamera, CAMERA_PRESETS, worldDirection, wrapAngle } from '../.unit-build/camera.js';

const DT = 1 / 30;
const deg = (r) => (r * 180) / Math.PI;

/** Runs the camera along a path of (x, z) per frame; returns the headings and poses. */
function drive(cam, path) {
  const headings = [], poses = [];
  for (const [x, z] of path) {
    poses.push(cam.update(DT, x, z));
    headings.push(cam.heading);
  }
  return { headings, poses };
}

/** `n` frames at `mps` along heading `h` (0 = +Z, π/2 = +X) from `from`. */
function straight(from, h, mps, n) {
  const out = [];
  let [x, z] = from;
  for (let i = 0; i < n; i++) { x += Math.sin(h) * mps * DT; z += Math.cos(h) * mps * DT; out.push([x, z]); }
  return out;
}

test('it starts behind the player looking along −Z and stays there on a straight run', () => {
  const cam = new FollowCamera();
  const { headings, poses } = drive(cam, straight([0, 0], Math.PI, 4, 90));
  for (const h of headings) assert.ok(Math.abs(wrapAngle(h - Math.PI)) < 1e-6);
  const last = poses.at(-1);
  assert.ok(last.position[2] > last.target[2] + 4, 'the camera is behind (+Z of) the player');
});

test('a 90° turn swings the camera behind the new direction within 2.5 s, without a jolt', () => {
  const cam = new FollowCamera();
  const first = straight([0, 0], Math.PI, 4, 60);
  const turn = straight(first.at(-1), Math.PI / 2, 4, 120);
  drive(cam, first);
  let rate = 0, maxRate = 0, maxStep = 0, settledAt = null;
  let prev = cam.heading;
  turn.forEach(([x, z], i) => {
    cam.update(DT, x, z);
    const r = wrapAngle(cam.heading - prev) / DT;
    maxStep = Math.max(maxStep, Math.abs(r - rate));
    maxRate = Math.max(maxRate, Math.abs(r));
    rate = r;
    prev = cam.heading;
    if (settledAt === null && Math.abs(wrapAngle(cam.heading - Math.PI / 2)) < (5 * Math.PI) / 180) settledAt = i * DT;
  });
  assert.ok(settledAt !== null && settledAt <= 2.5, `within 5° after ${settledAt} s`);
  assert.ok(maxRate <= 1.6 + 1e-6, `turn rate ${maxRate.toFixed(2)} rad/s`);
  // The rate changes by at most 0.5 rad/s from one frame to the next (15 rad/s²).
  assert.ok(maxStep <= 0.5, `largest change of the turn rate in one frame: ${maxStep.toFixed(3)} rad/s`);
  const overshoot = Math.max(...drive(cam, straight(turn.at(-1), Math.PI / 2, 4, 60)).headings.map((h) => deg(h - Math.PI / 2)));
  assert.ok(overshoot < 8, `overshoot ${overshoot.toFixed(1)}°`);
});

test('standing still or swaying in place does not turn the camera', () => {
  const cam = new FollowCamera();
  const sway = Array.from({ length: 150 }, (_, i) => [0.03 * Math.sin(i / 3), 0.02 * Math.cos(i / 5)]);
  const { headings } = drive(cam, sway);
  for (const h of headings) assert.ok(Math.abs(deg(wrapAngle(h - Math.PI))) < 0.5);
});

test('a restart that moves the player 10 m at once does not swing the camera', () => {
  const cam = new FollowCamera();
  drive(cam, straight([0, 0], Math.PI, 3, 30));
  const { headings } = drive(cam, straight([10, -2], Math.PI, 3, 30));
  for (const h of headings) assert.ok(Math.abs(deg(wrapAngle(h - Math.PI))) < 1);
});

test('a manual orbit holds the camera, then following resumes from where the user left it', () => {
  const cam = new FollowCamera();
  drive(cam, straight([0, 0], Math.PI, 4, 30));
  cam.beginManual();
  const held = cam.heading;
  drive(cam, straight([0, -4], Math.PI / 2, 4, 30));
  assert.equal(cam.heading, held, 'no following while the user drags');
  cam.endManual();
  // The user left the camera to the side of the player, 3 m away.
  const side = { position: [10, 1.5, -4], target: [7, 1, -4] };
  const t0 = straight([4, -4], Math.PI / 2, 4, 30 * 3);
  for (const [x, z] of t0) cam.update(DT, x, z, side);
  assert.ok(cam.manualActive, 'still held 3 s after the drag');
  const p0 = [...t0.at(-1)];
  cam.update(DT, p0[0] + 0.13, p0[1], side);
  assert.ok(Math.abs(deg(wrapAngle(cam.heading - Math.PI))) < 2, `taken over from the user's camera: ${deg(cam.heading).toFixed(1)}°`);
  const { poses } = drive(cam, straight([p0[0] + 0.13, p0[1]], Math.PI / 2, 4, 90));
  assert.ok(Math.abs(deg(wrapAngle(cam.heading - Math.PI / 2))) < 5, 'behind the travel again');
  const last = poses.at(-1);
  const d = Math.hypot(last.position[0] - last.target[0], last.position[2] - last.target[2]);
  assert.ok(Math.abs(d - CAMERA_PRESETS.close.distanceM) < 0.2, `back at the preset distance: ${d.toFixed(2)} m`);
});

test('the wide preset sits farther and higher, reached smoothly', () => {
  const cam = new FollowCamera();
  drive(cam, straight([0, 0], Math.PI, 2, 30));
  cam.setPreset('wide');
  let prev = cam.pose();
  let maxJump = 0;
  for (const [x, z] of straight([0, -2], Math.PI, 2, 90)) {
    const p = cam.update(DT, x, z);
    maxJump = Math.max(maxJump, Math.hypot(p.position[0] - prev.position[0], p.position[1] - prev.position[1], p.position[2] - prev.position[2]));
    prev = p;
  }
  const d = Math.hypot(prev.position[0] - prev.target[0], prev.position[2] - prev.target[2]);
  assert.ok(Math.abs(d - CAMERA_PRESETS.wide.distanceM) < 0.2 && Math.abs(prev.position[1] - CAMERA_PRESETS.wide.heightM) < 0.2);
  assert.ok(maxJump < 0.8, `largest camera move in one frame ${maxJump.toFixed(2)} m`);
});

test('arrows are relative to the camera', () => {
  // Looking along −Z (the start): ↑ is world −Z ("up"), → is +X.
  assert.equal(worldDirection(true, false, false, false, Math.PI), 'up');
  assert.equal(worldDirection(false, false, false, true, Math.PI), 'right');
  assert.equal(worldDirection(true, false, false, true, Math.PI), 'up-right');
  assert.equal(worldDirection(false, true, true, false, Math.PI), 'down-left');
  // Looking along +X: ↑ is +X, → is +Z, ← is −Z.
  assert.equal(worldDirection(true, false, false, false, Math.PI / 2), 'right');
  assert.equal(worldDirection(false, false, false, true, Math.PI / 2), 'down');
  assert.equal(worldDirection(false, false, true, false, Math.PI / 2), 'up');
  // Between two directions the nearest of the eight.
  assert.equal(worldDirection(true, false, false, false, Math.PI - 0.1), 'up');
  assert.equal(worldDirection(false, false, false, false, 1), '');
  assert.equal(worldDirection(true, true, false, false, 1), '', 'opposite keys cancel');
});
