// The control-to-response measurement of the e2e (playground.mjs section 2b),
// shared with tests/e2e/turns-probe.mjs, which runs it alone.
import { state } from './harness.mjs';

/** Drives five 90° turns and a stop; returns the figures (see section 2b). */
export async function turnLatency(page) {
  // The arrows are relative to the camera, which swings behind the player:
  // → then ← then → … turns 90° each time (a staircase).
  const arrows = ['ArrowRight', 'ArrowLeft', 'ArrowRight', 'ArrowLeft', 'ArrowRight', 'ArrowLeft'];
  const samples = [];
  const changes = [];
  const t0 = Date.now();
  const sample = async () => {
    const x = await state(page);
    if (x.root) samples.push({ t: Date.now() - t0, x: x.root[0], z: x.root[1], frame: x.frames, queued: x.queued, stalls: x.stalls });
    return x;
  };
  const before = await sample();
  for (const key of arrows) {
    changes.push(Date.now() - t0);
    await page.keyboard.down(key);
    const until = Date.now() + 3000;
    while (Date.now() < until) { await sample(); await page.waitForTimeout(30); }
    await page.keyboard.up(key);
  }
  const released = Date.now() - t0;
  const untilStop = Date.now() + 4000;
  while (Date.now() < untilStop) { await sample(); await page.waitForTimeout(30); }
  const after = await state(page);
  const at = (t) => samples.reduce((best, s) => (Math.abs(s.t - t) < Math.abs(best.t - t) ? s : best), samples[0]);
  const direction = (a, b) => { const dx = b.x - a.x, dz = b.z - a.z; const n = Math.hypot(dx, dz); return n > 0.03 ? [dx / n, dz / n] : null; };
  const angle = (u, v) => (Math.acos(Math.max(-1, Math.min(1, u[0] * v[0] + u[1] * v[1]))) * 180) / Math.PI;
  const steady = (end) => direction(at(end - 1000), at(end));
  // The heading is the displacement over the last `chordMs` (100 ms; the
  // figures before this stop used 250 ms chords, which cannot read under 250 ms).
  const responses = (chordMs) => {
    const out = [];
    for (let k = 1; k < arrows.length; k++) {
      const start = changes[k];
      const old = steady(start);
      const next = steady(k + 1 < changes.length ? changes[k + 1] : released);
      let firstMs = NaN, within45Ms = NaN;
      for (const s of samples.filter((s) => s.t > start + chordMs && s.t < start + 3000)) {
        const h = direction(at(s.t - chordMs), s);
        if (!h || !old || !next) continue;
        if (!Number.isFinite(firstMs) && angle(h, old) >= 15) firstMs = s.t - start;
        if (!Number.isFinite(within45Ms) && angle(h, next) <= 45) within45Ms = s.t - start;
      }
      out.push({ firstMs, within45Ms });
    }
    return out;
  };
  const turns = responses(100);
  const turnsChord250 = responses(250);
  let stopMs = NaN;
  for (const s of samples.filter((s) => s.t > released + 200)) {
    const p = at(s.t - 200);
    if (Math.hypot(s.x - p.x, s.z - p.z) / 0.2 < 0.5) { stopMs = s.t - released; break; }
  }
  const splices = (after.stats?.splices ?? 0) - (before.stats?.splices ?? 0);
  const replaced = (after.stats?.replacedFrames ?? 0) - (before.stats?.replacedFrames ?? 0);
  const discarded = (after.stats?.counters.rejected ?? 0) - (before.stats?.counters.rejected ?? 0);
  const interrupted = (after.stats?.interruptedPlans ?? 0) - (before.stats?.interruptedPlans ?? 0);
  return { turns, turnsChord250, stopMs, splices, replaced, discarded, interrupted, samples, changes, released };
}
