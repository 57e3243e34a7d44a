// An hour of play (a benchmark, not a CI test): random arrows, skills,
// shots, camera presets and views, window resizes and camera drags against
// the built page, reporting at the start, minute 10, the middle and the
// end: render frames over 100 ms, the largest gap, plans discarded,
// non-finite frames, errors, the JS heap (after a forced GC) and the
// worker's wasm memory. Floors (issue 15): 0 non-finite frames, 0 errors,
// wasm memory and JS heap growth ≤ 5 % from minute 10 to the end.
//
//   node tests/e2e/soak.mjs --minutes 60 [--dist web/dist] [--out target/e2e/soak-report.json]
//
// `--dist` lets it serve a copy of the site, so that the tree can be rebuilt
// while it runs.
import { mkdir, writeFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { repo, serve, launch, state, waitReady } from './harness.mjs';

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i >= 0 && process.argv[i + 1] ? process.argv[i + 1] : fallback;
}

const minutes = Number(option('minutes', '60'));
const dist = resolve(option('dist', join(repo, 'web', 'dist')));
const out = resolve(option('out', join(repo, 'target', 'e2e', 'soak-report.json')));
if (!Number.isFinite(minutes) || minutes <= 0) throw new Error(`--minutes must be a positive number, not ${option('minutes')}`);
if (!existsSync(join(dist, 'index.html'))) throw new Error(`${dist} has no index.html: run ./scripts/build-web.sh first`);

const SIZES = [[400, 225], [640, 360], [320, 180], [480, 270]];
const KEYS = ['ArrowUp', 'ArrowDown', 'ArrowLeft', 'ArrowRight'];

/** A seeded generator, so every soak plays the same script. */
function lcg(seed) {
  let s = seed;
  return () => ((s = (s * 1103515245 + 12345) % 2147483648) / 2147483648);
}

async function sample(page, t0) {
  const x = await state(page);
  const heap = await page.evaluate(() => {
    globalThis.gc?.();
    return performance.memory ? performance.memory.usedJSHeapSize : 0;
  });
  return {
    minute: (Date.now() - t0) / 60000,
    frames: x.frames,
    renderFrames: x.renderFrames,
    slowFrames: x.slowFrames,
    maxFrameGapMs: x.maxFrameGapMs,
    plans: x.stats?.counters.accepted ?? 0,
    discarded: x.stats?.counters.rejected ?? 0,
    shots: x.stats?.counters.shots ?? 0,
    goals: x.stats?.counters.goals ?? 0,
    heapBytes: heap,
    wasmBytes: x.wasmBytes,
    errors: x.errors.length,
    finite: x.finite,
  };
}

async function main() {
  const { server, base } = await serve(dist);
  // --expose-gc: the heap is read after a full collection, so growth means a leak, not garbage.
  const ctx = await launch(['--js-flags=--expose-gc']);
  const page = await ctx.newPage();
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));
  await page.setViewportSize({ width: 400, height: 225 });
  await page.goto(`${base}/index.html?seed=4&quality=low`);
  const ready = await waitReady(page);
  if (!ready.ready) throw new Error(`the page did not start: ${JSON.stringify(ready.errors)}`);
  // Past start-up (V8 tiers the wasm up over the first tens of seconds): from here on it is play.
  for (let i = 0; i < 90 && ((await state(page)).stats?.counters.accepted ?? 0) < 4; i++) await page.waitForTimeout(1000);
  await page.evaluate(() => document.querySelector('smg-playground').resetGaps());
  const t0 = Date.now();
  const rand = lcg(4242);
  const samples = [await sample(page, t0)];
  let nonFinite = 0, actions = 0, resizes = 0, drags = 0;
  const marks = [1, 10, minutes / 2, minutes].filter((m, i, a) => m <= minutes && a.indexOf(m) === i).sort((a, b) => a - b);
  const atMark = {};
  let nextSample = Date.now() + 30000;
  while (Date.now() - t0 < minutes * 60000) {
    const r = rand();
    if (r < 0.06) {
      const [w, h] = SIZES[Math.floor(rand() * SIZES.length)];
      await page.setViewportSize({ width: w, height: h });
      resizes++;
    } else if (r < 0.12) {
      const vp = page.viewportSize();
      const x = vp.width / 2, y = vp.height / 2;
      await page.mouse.move(x, y);
      await page.mouse.down();
      const dx = (rand() - 0.5) * vp.width;
      for (let i = 1; i <= 8; i++) await page.mouse.move(x + (dx * i) / 8, y + (rand() - 0.5) * 20);
      await page.mouse.up();
      drags++;
    } else if (r < 0.2) {
      await page.keyboard.press(String(1 + Math.floor(rand() * 6)));
    } else if (r < 0.25) {
      await page.keyboard.press('Space');
    } else if (r < 0.27) {
      await page.keyboard.press(rand() < 0.5 ? 'c' : 'k');
    }
    const k = KEYS[Math.floor(rand() * 4)];
    await page.keyboard.down(k);
    await page.waitForTimeout(500 + rand() * 2500);
    await page.keyboard.up(k);
    actions++;
    const x = await state(page);
    if (!x.finite) nonFinite++;
    if (Date.now() >= nextSample) {
      const s = await sample(page, t0);
      samples.push(s);
      nextSample = Date.now() + 30000;
      for (const m of marks) if (!atMark[m] && s.minute >= m) atMark[m] = s;
      console.log(`minute ${s.minute.toFixed(1)}: ${s.frames} frames, ${s.plans} plans (${s.discarded} discarded), render frames over 100 ms ${s.slowFrames} of ${s.renderFrames}, heap ${(s.heapBytes / 2 ** 20).toFixed(1)} MiB, wasm ${(s.wasmBytes / 2 ** 20).toFixed(0)} MiB`);
    }
  }
  const end = await sample(page, t0);
  samples.push(end);
  atMark[minutes] = end;
  const from = atMark[10] ?? samples[Math.min(1, samples.length - 1)];
  const growth = (a, b) => (b - a) / Math.max(1, a);
  const heapGrowth = growth(from.heapBytes, end.heapBytes);
  const wasmGrowth = growth(from.wasmBytes, end.wasmBytes);
  const floors = {
    nonFinite: nonFinite === 0 && end.finite,
    errors: end.errors === 0 && consoleErrors.length === 0,
    heap: heapGrowth <= 0.05,
    wasm: wasmGrowth <= 0.05,
  };
  const report = { date: new Date().toISOString(), minutes, actions, resizes, drags, nonFinite, consoleErrors: consoleErrors.slice(0, 5), marks: atMark, heapGrowth, wasmGrowth, floors, samples };
  await mkdir(dirname(out), { recursive: true });
  await writeFile(out, JSON.stringify(report, null, 2));
  const row = (name, s) => `| ${name} | ${s.minute.toFixed(1)} | ${s.frames} | ${s.plans} | ${s.discarded} | ${s.slowFrames} of ${s.renderFrames} | ${s.maxFrameGapMs.toFixed(0)} | ${s.shots} / ${s.goals} | ${(s.heapBytes / 2 ** 20).toFixed(1)} | ${(s.wasmBytes / 2 ** 20).toFixed(0)} |`;
  console.log(`\n| when | minute | frames | plans | discarded | render frames over 100 ms | largest gap, ms | shots / goals | JS heap, MiB | wasm, MiB |\n|---|---|---|---|---|---|---|---|---|---|`);
  for (const m of marks) if (atMark[m]) console.log(row(m === minutes ? 'end' : m === minutes / 2 ? 'middle' : `minute ${m}`, atMark[m]));
  console.log(`\n${actions} actions (${resizes} resizes, ${drags} camera drags); non-finite frames ${nonFinite}; errors ${end.errors + consoleErrors.length}; from minute ${from.minute.toFixed(1)} to the end: JS heap ${(heapGrowth * 100).toFixed(1)} %, wasm memory ${(wasmGrowth * 100).toFixed(1)} %; report ${out}`);
  const ok = Object.values(floors).every(Boolean);
  console.log(ok ? 'soak floors met' : `soak floors NOT met: ${JSON.stringify(floors)}`);
  await ctx.close();
  server.close();
  process.exit(ok ? 0 : 1);
}

main().catch((e) => { console.error(e); process.exit(1); });
