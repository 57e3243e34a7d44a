// Unit tests of the page telemetry (web/src/telemetry.ts), compiled by
// `npm run test:unit` with tsc into web/.unit-build/.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { PageTelemetry } from '../.unit-build/telemetry.js';

test('frame intervals: slow ones counted, a long gap plays at most 0.1 s', () => {
  const t = new PageTelemetry();
  assert.equal(t.frame(1000), 0);
  assert.ok(Math.abs(t.frame(1016.7) - 0.0167) < 1e-9);
  assert.equal(t.frame(1016.7 + 150), 0.1);
  const r = t.report();
  assert.equal(r.renderFrames, 2);
  assert.equal(r.slowFrames, 1);
  assert.equal(r.maxFrameGapMs, 150);
});

test('a pause starts a new interval instead of counting the hidden time', () => {
  const t = new PageTelemetry();
  t.frame(0);
  t.frame(16);
  t.pause();
  assert.equal(t.frame(60_000), 0);
  assert.equal(t.report().slowFrames, 0);
});

test('stalls count each run of starved frames once, with their time', () => {
  const t = new PageTelemetry();
  for (const starving of [false, true, true, false, true]) t.playback(starving, 0.02);
  const r = t.report();
  assert.equal(r.stalls, 2);
  assert.ok(Math.abs(r.stalledMs - 60) < 1e-9);
  t.reset();
  assert.equal(t.report().stalls, 0);
});
