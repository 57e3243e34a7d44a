// A probe, not a test: the page's three showcase moments — a dribble, a
// trick and a shot — as screenshots of what a player sees (HUD included),
// with the widget's state beside each, in target/e2e/skill-*.png and
// skills.json (UPDATE_DOCS=1: docs/screenshots/). About a minute after
// ./scripts/build-web.sh. Run: node tests/e2e/skills-probe.mjs
import { writeFile, mkdir } from 'node:fs/promises';
import { join } from 'node:path';
import { repo, serve, launch, waitReady, waitTieredUp, state } from './harness.mjs';

const out = process.env.UPDATE_DOCS ? join(repo, 'docs', 'screenshots') : join(repo, 'target', 'e2e');
await mkdir(out, { recursive: true });
const { server, base } = await serve(join(repo, 'web', 'dist'));
const ctx = await launch();
const page = await ctx.newPage();
await page.setViewportSize({ width: 1280, height: 720 });
await page.goto(`${base}/index.html?seed=1`);
await waitReady(page);
await waitTieredUp(page);
const report = {};
const shot = async (name) => {
  const s = await state(page);
  await page.screenshot({ path: join(out, `skill-${name}.png`) });
  report[name] = { frames: s.frames, root: s.root, ball: s.ball, ballSpeed: s.ballSpeed, shots: s.stats?.counters?.shots ?? null, hud: s.hud };
  return s;
};
// Dribble: the arrow held for 3 s.
await page.keyboard.press('1');
await page.keyboard.down('ArrowUp');
await page.waitForTimeout(3000);
await shot('dribble');
// A trick (key 2) with the arrow still held: mid-trick after 1.2 s.
await page.keyboard.press('2');
await page.waitForTimeout(1200);
await shot('trick');
// Back to dribbling, then Shoot: a picture every 0.2 s until the ball leaves, and one after.
await page.keyboard.press('1');
await page.waitForTimeout(2000);
const shotsOf = (s) => s.stats?.counters?.shots ?? 0;
const before = shotsOf(await state(page));
await page.keyboard.press(' ');
for (let k = 0; k < 15; k++) {
  await page.waitForTimeout(200);
  const s = await state(page);
  if (shotsOf(s) > before) { report.struck_after_s = (k + 1) * 0.2; break; }
}
await page.waitForTimeout(150);
await shot('shoot');
await page.keyboard.up('ArrowUp');
console.log(JSON.stringify(report));
await writeFile(join(out, 'skills.json'), JSON.stringify(report, null, 1));
await ctx.browser().close();
server.close();
