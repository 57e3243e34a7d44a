// The shoot key: the shoot skill for 2.5 s, longer while no shot has been
// struck (up to 5 s), and back to the selected skill after the follow-through.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { ShootTimer } from '../.unit-build/shoot-timer.js';

function pressedAt(ms) {
  const t = new ShootTimer();
  t.noteShots(3, ms - 100);
  t.press(ms);
  return t;
}

test('a shot struck at once keeps the usual 2.5 s', () => {
  const t = pressedAt(1000);
  t.noteShots(4, 1100);
  assert.equal(t.expired(3400), false);
  assert.equal(t.expired(3600), true);
  assert.equal(t.active, false);
  assert.equal(t.expired(3700), false, 'it ends once');
});

test('no strike yet: the skill waits for one, then follows through', () => {
  const t = pressedAt(1000);
  t.noteShots(3, 3600);
  assert.equal(t.expired(3600), false, 'still waiting for the ball at 2.6 s');
  t.noteShots(4, 4000);
  assert.equal(t.expired(4700), false, 'struck at 3 s: the follow-through plays');
  assert.equal(t.expired(4900), true);
});

test('a press that never reaches the ball ends at 5 s', () => {
  const t = pressedAt(1000);
  assert.equal(t.expired(5900), false);
  assert.equal(t.expired(6100), true);
});

test('choosing another skill ends the press; shots seen then do not revive it', () => {
  const t = pressedAt(1000);
  t.cancel();
  t.noteShots(5, 1200);
  assert.equal(t.active, false);
  assert.equal(t.expired(7000), false);
});
