// A probe, not a test: section 8 of playground.mjs on its own (the page's
// replan, cross-origin isolated on two threads against /single/ on one),
// repeated in alternation so the machine's drift falls on both alike.
// Run after ./scripts/build-web.sh: node tests/e2e/threads-probe.mjs [rounds]
import { join } from 'node:path';
import { repo, serve, launch, waitReady, waitTieredUp } from './harness.mjs';

const rounds = Number(process.argv[2] ?? 3);
const { server, base } = await serve(process.env.DIST ?? join(repo, 'web', 'dist'));
const ctx = await launch();
const perStep = (r) => r.stepsMs.reduce((x, y) => x + y, 0) / r.stepsMs.length;
const benchPage = async (path) => {
  const page = await ctx.newPage();
  await page.goto(`${base}${path}index.html?quality=low&seed=2`);
  const ready = await waitReady(page, 90000);
  if (!ready.ready) throw new Error(`${path}: not ready: ${JSON.stringify(ready.errors)}`);
  await waitTieredUp(page);
  const bench = (n) => page.evaluate((reps) => document.querySelector('smg-playground').benchReplan(reps, true), n);
  await bench(3);
  const r = await bench(12);
  const engine = await page.evaluate(() => document.querySelector('smg-playground').debugState().stats?.engine ?? '');
  await page.close();
  return { engine, medianMs: r.medianMs, steps: r.stepsMs.length, perStepMs: perStep(r) };
};
const rows = [];
for (let i = 0; i < rounds; i++) {
  for (const path of ['/', '/single/']) {
    const r = await benchPage(path);
    rows.push({ path, ...r });
    console.log(`${path.padEnd(9)} ${r.engine.padEnd(22)} replan ${r.medianMs.toFixed(0)} ms, ${r.steps} steps, ${r.perStepMs.toFixed(1)} ms a step`);
  }
}
const median = (xs) => xs.sort((a, b) => a - b)[Math.floor(xs.length / 2)];
const two = median(rows.filter((r) => r.path === '/').map((r) => r.perStepMs));
const one = median(rows.filter((r) => r.path === '/single/').map((r) => r.perStepMs));
console.log(`median per step: two threads ${two.toFixed(1)} ms, one ${one.toFixed(1)} ms: ${(one / two).toFixed(2)}×`);
await ctx.close();
server.close();
