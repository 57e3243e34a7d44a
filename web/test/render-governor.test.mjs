// Unit tests of the dynamic-resolution policy (web/src/render-governor.ts),
// compiled by `npm run test:unit` with tsc into web/.unit-build/.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { RenderGovernor } from '../.unit-build/render-governor.js';

/** Feeds `seconds` of frames `ms` apart; returns the scales it changed to. */
function run(g, t0, seconds, ms) {
  const changes = [];
  let t = t0;
  for (; t < t0 + seconds * 1000; t += ms) {
    const s = g.frame(t, ms);
    if (s !== null) changes.push(s);
  }
  return { t, changes };
}

test('fast frames keep full resolution', () => {
  const g = new RenderGovernor();
  assert.deepEqual(run(g, 0, 10, 16.7).changes, []);
  assert.equal(g.scale, 1);
});

test('slow frames lower the resolution in 5 % steps down to the floor', () => {
  const g = new RenderGovernor();
  const { changes } = run(g, 0, 30, 60);
  assert.ok(changes.length >= 3, `changes ${changes}`);
  for (const s of changes) assert.ok(Math.abs(s * 20 - Math.round(s * 20)) < 1e-9, `scale ${s} is not a 5 % step`);
  for (let i = 1; i < changes.length; i++) assert.ok(changes[i] < changes[i - 1]);
  assert.equal(g.scale, 0.3);
});

test('fast frames raise it again, and each step down makes the next step up wait longer', () => {
  const g = new RenderGovernor();
  let { t } = run(g, 0, 1.05, 60); // one slow window: 0.85 ×
  assert.equal(g.scale, 0.85);
  // Three fast windows are no longer enough after a step down: six are.
  t = run(g, t, 5.5, 16.7).t;
  assert.equal(g.scale, 0.85);
  t = run(g, t, 1.5, 16.7).t;
  assert.equal(g.scale, 0.95);
  t = run(g, t, 1.05, 60).t; // down again: now twelve fast windows
  assert.equal(g.scale, 0.8);
  t = run(g, t, 11.5, 16.7).t;
  assert.equal(g.scale, 0.8);
  run(g, t, 1.5, 16.7);
  assert.equal(g.scale, 0.9);
});

test('a hidden tab (intervals over a second) changes nothing', () => {
  const g = new RenderGovernor();
  const changes = [];
  for (let t = 0; t < 60000; t += 5000) { const s = g.frame(t, 5000); if (s !== null) changes.push(s); }
  assert.deepEqual(changes, []);
});
