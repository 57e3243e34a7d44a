// The touch stick (web/src/touch.ts): a deflection holds the arrows of the
// nearest of 8 directions, nothing inside the dead zone, and the knob stays
// inside the stick.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { stickArrows, clampToRadius, STICK_DEAD_ZONE, STICK_RADIUS_PX } from '../.unit-build/touch.js';

const held = (a) => ['up', 'down', 'left', 'right'].filter((k) => a[k]).join('+');

test('the four main deflections hold one arrow each (screen y points down)', () => {
  assert.equal(held(stickArrows(0, -40)), 'up');
  assert.equal(held(stickArrows(0, 40)), 'down');
  assert.equal(held(stickArrows(-40, 0)), 'left');
  assert.equal(held(stickArrows(40, 0)), 'right');
});

test('diagonals hold two arrows, as two keys would', () => {
  assert.equal(held(stickArrows(30, -30)), 'up+right');
  assert.equal(held(stickArrows(-30, 30)), 'down+left');
  assert.equal(held(stickArrows(-30, -30)), 'up+left');
  assert.equal(held(stickArrows(30, 30)), 'down+right');
});

test('sector edges: 20° off up is still up, 25° off is up-right', () => {
  const at = (deg) => stickArrows(40 * Math.sin((deg * Math.PI) / 180), -40 * Math.cos((deg * Math.PI) / 180));
  assert.equal(held(at(20)), 'up');
  assert.equal(held(at(25)), 'up+right');
  assert.equal(held(at(-20)), 'up');
  assert.equal(held(at(180)), 'down');
  assert.equal(held(at(-160)), 'down');
});

test('nothing is held inside the dead zone, or for a non-finite deflection', () => {
  const r = STICK_DEAD_ZONE * STICK_RADIUS_PX;
  assert.equal(held(stickArrows(0, 0)), '');
  assert.equal(held(stickArrows(r * 0.9, 0)), '');
  assert.equal(held(stickArrows(r * 1.1, 0)), 'right');
  assert.equal(held(stickArrows(NaN, 10)), '');
});

test('the knob is clamped to the stick radius, direction kept', () => {
  const [x, y] = clampToRadius(300, -400);
  assert.ok(Math.abs(Math.hypot(x, y) - STICK_RADIUS_PX) < 1e-9);
  assert.ok(Math.abs(x / y - 300 / -400) < 1e-9);
  assert.deepEqual(clampToRadius(10, 5), [10, 5]);
});
