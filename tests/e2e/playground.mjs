// End-to-end tests of the built page (web/dist) in headless Debian Chromium,
// driven by playwright-core. Run: `node tests/e2e/playground.mjs` after
// `./scripts/build-web.sh`. Env: SOAK_SECONDS (default 600; 0 skips the soak),
// CHROMIUM (default /usr/bin/chromium). The hour-long soak is tests/e2e/soak.mjs.
import { writeFile, mkdir, readFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { join } from 'node:path';
import { repo, serve, launch, state, snap as snapTo, waitReady, waitTieredUp, STRICT_CSP } from './harness.mjs';
import { turnLatency } from './latency.mjs';

// Screenshots and the report go to an ignored folder; `UPDATE_DOCS=1` (or
// `./scripts/update-screenshots.sh`) writes them into docs/screenshots instead.
const shots = process.env.UPDATE_DOCS ? join(repo, 'docs', 'screenshots') : join(repo, 'target', 'e2e');
const dist = join(repo, 'web', 'dist');
const snap = (page, name) => snapTo(page, shots, name);
const results = [];
let failures = 0;

function check(name, ok, detail) {
  results.push({ name, ok, detail });
  if (!ok) failures++;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? ` — ${detail}` : ''}`);
}

async function main() {
  await mkdir(shots, { recursive: true });
  if (!existsSync(join(dist, 'index.html'))) throw new Error('web/dist is missing: run ./scripts/build-web.sh first');
  const { server, base } = await serve(dist);
  const ctx = await launch();
  let page = await ctx.newPage();
  const consoleErrors = [];
  page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  page.on('pageerror', (e) => consoleErrors.push(String(e)));

  // 1. Start-up and holding ArrowRight for 3 s.
  const t0 = Date.now();
  // Software WebGL (no GPU here) competes with the worker for the two cores: render light.
  await page.goto(`${base}/index.html?seed=1&quality=low`);
  let s = await waitReady(page);
  check('the page loads the weights and generates frames', s.ready && s.frames >= 0 && !s.errors.length, `first frame after ${Math.round(s.firstFrameMs)} ms in the page (${Date.now() - t0} ms from navigation); backend ${s.stats?.backend} (${s.stats?.engine}); start-up: worker running at ${Math.round(s.startup?.workerBootMs)} ms, module compiled and weights fetched (once per page) at ${Math.round(s.startup?.weightsMs)} ms, init at ${Math.round(s.startup?.initMs)} ms, then instantiation ${Math.round(s.startup?.wasmMs)} ms, session ${Math.round(s.startup?.createMs)} ms, ready at ${Math.round(s.startup?.readyMs)} ms, first 10 frames (with the first replan) ${Math.round(s.startup?.firstBatchMs)} ms; scene set-up on the page's thread ${Math.round(s.startup?.sceneMs)} ms; errors ${JSON.stringify(s.errors)}`);
  // Let V8 finish tiering up the wasm module (tens of seconds for 33 MB on two cores):
  // this test is about behaviour, start-up time is benchmarked elsewhere.
  await waitTieredUp(page);
  // 1b. A shot at a goal from 20 m straight on. The page starts with the
  // camera looking along −Z, at the goal whose line is at z = −52.5: hold ↑,
  // steer back onto the goal's axis with ← or → (the arrows are relative to
  // the camera's heading when ↑ went down), shoot when 20 m out.
  const g0 = await state(page);
  await page.keyboard.down('ArrowUp');
  let steer = null;
  let from = g0;
  const approachStart = Date.now();
  for (;;) {
    from = await state(page);
    if (from.root[1] <= -32.5 || Date.now() - approachStart > 40000) break;
    const want = from.root[0] > 0.5 ? 'ArrowLeft' : from.root[0] < -0.5 ? 'ArrowRight' : null;
    if (want !== steer) {
      if (steer) await page.keyboard.up(steer);
      if (want) await page.keyboard.down(want);
      steer = want;
    }
    await page.waitForTimeout(40);
  }
  if (steer) await page.keyboard.up(steer);
  await page.keyboard.press('Space');
  const shotAt = Date.now();
  let scored = from;
  while (Date.now() - shotAt < 8000) {
    scored = await state(page);
    if ((scored.stats?.counters.goals ?? 0) >= 1 && /goals 1/.test(scored.hud)) {
      // The ball in the net, the HUD counting it.
      await page.screenshot({ path: join(shots, 'playground-goal.png') });
      break;
    }
    await page.waitForTimeout(50);
  }
  await page.keyboard.up('ArrowUp');
  const sc = scored.stats?.counters ?? {};
  check('a shot from 20 m straight on scores and the goal counter shows 1', sc.goals === 1 && /goals 1/.test(scored.hud),
    `shot from (${from.root[0].toFixed(1)}, ${from.root[1].toFixed(1)}) m, ${(-52.5 - from.root[1]).toFixed(1)} m from the line after ${((shotAt - approachStart) / 1000).toFixed(1)} s of approach; shots ${sc.shots}, goals ${sc.goals}, woodwork ${sc.woodwork}, last shot ${sc.lastShotMps?.toFixed(1)} m/s; HUD ${JSON.stringify(scored.hud)}; ${shots}/playground-goal.png`);
  // The new ball comes to the feet after the goal.
  await page.waitForTimeout(2500);

  const before = await state(page);
  await page.keyboard.down('ArrowRight');
  await page.waitForTimeout(3000);
  const during = await state(page);
  await page.waitForTimeout(600);
  await page.keyboard.up('ArrowRight');
  const after = await state(page);
  const dx = after.root[0] - before.root[0];
  const ballDist = Math.hypot(after.ball[0] - after.root[0], after.ball[1] - after.root[1]);
  check('holding ArrowRight for 3 s moves the player ≥ 2 m along +x', dx >= 2, `moved ${dx.toFixed(2)} m in x, ${(after.root[1] - before.root[1]).toFixed(2)} m in z; replan median ${during.stats?.medianPlanMs?.toFixed(0)} ms with ${during.stats?.steps} steps every ${during.stats?.replanEvery} frames, resolution ${Math.round(during.renderScale * 100)} %`);
  check('the ball stays within 2 m', ballDist <= 2, `ball ${ballDist.toFixed(2)} m from the root`);
  await page.screenshot({ path: join(shots, 'playground.png') });
  // The page as it looks here (dynamic resolution: software WebGL), and the
  // same frame at full resolution through the page's picture button API.
  const frameBytes = await snap(page, 'playground-frame.png');
  check('screenshot saved', frameBytes > 10000, `${shots}/playground.png (the page), playground-frame.png (the frame at full resolution, ${(frameBytes / 1024).toFixed(0)} KiB)`);

  // 1c. The camera: behind the player now (it ran along +x); dragging orbits
  // it (side, then front), it holds there a few seconds, then follows
  // again; C switches to the wide preset and back.
  await page.waitForTimeout(1500);
  const behind = await state(page);
  await snap(page, 'body-back.png');
  const drag = async (dx) => {
    await page.mouse.move(480, 300);
    await page.mouse.down();
    for (let i = 1; i <= 10; i++) await page.mouse.move(480 + (dx * i) / 10, 300);
    await page.mouse.up();
    await page.waitForTimeout(700);
  };
  const turned = (a, b) => Math.abs(((b - a + 3 * Math.PI) % (2 * Math.PI)) - Math.PI) * 180 / Math.PI;
  await drag(135);
  const side = await state(page);
  await snap(page, 'body-side.png');
  await drag(135);
  const front = await state(page);
  await snap(page, 'body-front.png');
  await page.waitForTimeout(5000);
  const released = await state(page);
  // Run across the view: the camera swings round behind again.
  await page.keyboard.down('ArrowRight');
  await page.waitForTimeout(3500);
  const following = await state(page);
  await page.keyboard.up('ArrowRight');
  const travel = Math.atan2(following.root[0] - released.root[0], following.root[1] - released.root[1]);
  check('dragging orbits the camera, which holds, then follows behind the travel again',
    turned(behind.camera.heading, side.camera.heading) >= 45 && turned(behind.camera.heading, front.camera.heading) >= 120 && side.camera.manual && !released.camera.manual && turned(following.camera.heading, travel) <= 30,
    `heading ${(behind.camera.heading * 180 / Math.PI).toFixed(0)}° behind, orbited by ${turned(behind.camera.heading, side.camera.heading).toFixed(0)}° and ${turned(behind.camera.heading, front.camera.heading).toFixed(0)}°; held ${side.camera.manual}, following again 5 s later ${!released.camera.manual}; after 3.5 s of → the camera is ${turned(following.camera.heading, travel).toFixed(0)}° off the direction of travel; ${shots}/body-back.png, body-side.png, body-front.png`);
  await page.keyboard.press('c');
  await page.waitForTimeout(2000);
  const wide = await state(page);
  await page.screenshot({ path: join(shots, 'playground-wide.png') });
  await page.keyboard.press('c');
  const camDist = (x) => Math.hypot(x.camera.position[0] - x.root[0], x.camera.position[2] - x.root[1]);
  check('C switches the camera to the wide preset and back', wide.camera.preset === 'wide' && camDist(wide) > camDist(following) + 3 && (await state(page)).camera.preset === 'close',
    `camera ${camDist(following).toFixed(1)} m from the player (close), ${camDist(wide).toFixed(1)} m (wide); ${shots}/playground-wide.png`);

  // Draw cost of the skinned body against the capsule skeleton, same frame, same run.
  const draw = await page.evaluate(() => document.querySelector('smg-playground').measureDraw(8, 4));
  check('the skinned body draws no slower than the capsule skeleton (+10 % for noise)', draw && draw.bodyMs <= draw.skeletonMs * 1.1,
    draw ? `${draw.width} × ${draw.height} (SwiftShader, quality low): body ${draw.bodyMs.toFixed(1)} ms, skeleton ${draw.skeletonMs.toFixed(1)} ms per draw (32 draws each, interleaved)` : 'no scene');

  // The skeleton view (K) and back to the body.
  await page.keyboard.press('k');
  await page.waitForTimeout(400);
  const skel = await state(page);
  await page.screenshot({ path: join(shots, 'playground-skeleton.png') });
  await page.keyboard.press('k');
  await page.waitForTimeout(200);
  const bodyAgain = await state(page);
  check('K switches between the skinned body and the skeleton view', skel.view === 'skeleton' && bodyAgain.view === 'body', `views ${skel.view} → ${bodyAgain.view}; ${shots}/playground-skeleton.png`);
  check('the HUD is for players: skill, speed, shots, goals', /m\/s/.test(bodyAgain.hud) && /shots \d+/.test(bodyAgain.hud) && /goals \d+/.test(bodyAgain.hud) && !/backend/.test(bodyAgain.hud), JSON.stringify(bodyAgain.hud));

  // 2a. A lost WebGL context (a GPU reset) comes back and the scene draws again.
  const ctxBefore = await state(page);
  await page.evaluate(() => {
    const c = document.querySelector('smg-playground').shadowRoot.querySelector('canvas');
    globalThis.__smgLose = (c.getContext('webgl2') ?? c.getContext('webgl')).getExtension('WEBGL_lose_context');
    globalThis.__smgLose.loseContext();
  });
  await page.waitForTimeout(1000);
  const whileLost = await state(page);
  await page.evaluate(() => globalThis.__smgLose.restoreContext());
  await page.waitForTimeout(2500);
  const restored = await state(page);
  const restoredBytes = await snap(page, 'after-context-loss.png');
  check('a lost WebGL context is restored and the scene draws again', whileLost.webgl?.lost && !restored.webgl?.lost && restored.webgl?.restores === 1 && restored.draws > whileLost.draws && restored.frames > ctxBefore.frames && restoredBytes > 10000 && !restored.errors.length,
    `lost ${whileLost.webgl?.lost} → ${restored.webgl?.lost}; draws ${whileLost.draws} while lost → ${restored.draws} 2.5 s after the restore; frames kept playing (${ctxBefore.frames} → ${restored.frames}); picture after the restore ${(restoredBytes / 1024).toFixed(0)} KiB (${shots}/after-context-loss.png)`);

  // 2. The shoot key, pressed as the arrow is let go at a run: the dribbled
  // ball runs ahead of the feet there, and the player walks to it and strikes
  // (the shot's approach, crates/smg-runtime ShotOptions::approach_speed_mps).
  await page.keyboard.down('ArrowUp');
  await page.waitForTimeout(2500);
  const stopBefore = await state(page);
  await page.keyboard.up('ArrowUp');
  await page.keyboard.press('Space');
  const stopAt = Date.now();
  const shotsBeforeStop = stopBefore.stats?.counters.shots ?? 0;
  let stopShotMs = NaN;
  while (Date.now() - stopAt < 6000) {
    await page.waitForTimeout(50);
    if (((await state(page)).stats?.counters.shots ?? 0) > shotsBeforeStop) { stopShotMs = Date.now() - stopAt; break; }
  }
  const ballAhead = stopBefore.root && stopBefore.ball ? Math.hypot(stopBefore.ball[0] - stopBefore.root[0], stopBefore.ball[1] - stopBefore.root[1]) : NaN;
  check('letting go of the arrow at a run and pressing Space at once still shoots', Number.isFinite(stopShotMs),
    `ball ${ballAhead.toFixed(2)} m from the root at the press (controlled ${stopBefore.ballControlled}); shot struck ${Number.isFinite(stopShotMs) ? `${stopShotMs} ms after the press` : 'never within 6 s'}`);
  // The ball back at the player's feet before the next shot.
  for (let i = 0; i < 120 && !(await state(page)).ballControlled; i++) await page.waitForTimeout(100);

  // 2'. The shoot key with the arrow held.
  await page.keyboard.down('ArrowUp');
  await page.waitForTimeout(1200);
  const spaceAt = Date.now();
  await page.keyboard.press('Space');
  let fastest = 0, over8Ms = NaN;
  while (Date.now() - spaceAt < 6000) {
    await page.waitForTimeout(30);
    const x = await state(page);
    fastest = Math.max(fastest, x.ballSpeed);
    if (!Number.isFinite(over8Ms) && x.ballSpeed > 8) over8Ms = Date.now() - spaceAt;
  }
  await page.keyboard.up('ArrowUp');
  const afterShot = await state(page);
  const jumps = afterShot.stats?.counters.ballJumps ?? 0;
  check('the shoot key sends the ball off faster than 10 m/s, and no faster than a kick', fastest > 10 && fastest <= 45 && jumps === 0, `fastest ball ${fastest.toFixed(1)} m/s within 6 s; Space → ball over 8 m/s after ${Number.isFinite(over8Ms) ? Math.round(over8Ms) : 'never'} ms; frames with a moved ball (over 45 m/s) ${jumps}${jumps ? ` (last: ${afterShot.stats?.counters.lastBallJump})` : ''}`);

  // 2a. A play session that switches all six skills with an arrow held, then
  // shoots: plans discarded (the safety check) and frames starved (playback
  // with no plan frame) are counted; the bound is loose, the figures printed.
  const playBefore = await state(page);
  await page.keyboard.down('ArrowLeft');
  for (const key of ['2', '4', '5', '6', '1', '3']) {
    await page.keyboard.press(key);
    await page.waitForTimeout(3000);
  }
  await page.keyboard.press('1');
  await page.waitForTimeout(1000);
  await page.keyboard.press('Space');
  await page.waitForTimeout(2000);
  await page.keyboard.up('ArrowLeft');
  const playAfter = await state(page);
  const delta = (f) => (f(playAfter) ?? 0) - (f(playBefore) ?? 0);
  const playPlans = delta((x) => x.stats?.counters.accepted) + delta((x) => x.stats?.counters.rejected);
  const playDiscarded = delta((x) => x.stats?.counters.rejected);
  const playStarved = delta((x) => x.stats?.counters.starved);
  const playJumps = delta((x) => x.stats?.counters.ballJumps);
  check('switching all six skills with an arrow held discards at most 5 % of plans and never moves the ball faster than a kick', playPlans > 0 && playDiscarded <= 0.05 * playPlans && playJumps === 0 && !playAfter.errors.length,
    `${playPlans} plans, ${playDiscarded} discarded (last reason: ${playAfter.stats?.counters.lastRejection ?? 'none'}), ${playStarved} frames starved, playback out of frames ${delta((x) => x.stalls)} times, steered frames ${delta((x) => x.stats?.counters.steeredFrames)}, frames with a moved ball ${playJumps}${playJumps ? ` (last: ${playAfter.stats?.counters.lastBallJump})` : ''}`);
  await page.screenshot({ path: join(shots, 'playground-shot.png') });

  // 2b. Control to response, as a person plays: hold one arrow for 3 s, then
  // the next (five 90° turns), then let go; the path on screen is sampled
  // through debugState. First response: the heading (displacement over the
  // last 0.1 s) leaves the old direction by 15°; 45°: it is within 45° of
  // the new direction (both directions measured over the last second of
  // their holds). The bound is loose (a slow CI machine must not fail it);
  // the figures are printed.
  const latency = await turnLatency(page);
  const median = (a) => { const v = a.filter(Number.isFinite).sort((x, y) => x - y); return v.length ? v[Math.floor(v.length / 2)] : NaN; };
  const first = latency.turns.map((t) => t.firstMs);
  const within = latency.turns.map((t) => t.within45Ms);
  const ms = (a) => a.map((v) => Number.isFinite(v) ? Math.round(v) : 'none').join(', ');
  const first250 = latency.turnsChord250.map((t) => t.firstMs);
  check('a 90° turn shows on screen within 1.5 s of the key (median of five)', median(first) <= 1500,
    `first response ${ms(first)} ms (median ${Math.round(median(first))}; with 250 ms chords ${Math.round(median(first250))}); within 45° after ${ms(within)} ms (median ${Math.round(median(within))}); stop (under 0.5 m/s after letting go) ${Number.isFinite(latency.stopMs) ? Math.round(latency.stopMs) : 'never'} ms; splices ${latency.splices}, frames replaced ${latency.replaced}, plans discarded ${latency.discarded}, replans stopped by an input ${latency.interrupted}`);

  // 2c. A hidden tab: 30 s in the background, then back. The widget stops
  // (no frames played or planned) and resumes within a replan, where it was.
  const hide = (hidden) => page.evaluate((h) => {
    Object.defineProperty(document, 'visibilityState', { value: h ? 'hidden' : 'visible', configurable: true });
    Object.defineProperty(document, 'hidden', { value: h, configurable: true });
    document.dispatchEvent(new Event('visibilitychange'));
  }, hidden);
  await page.keyboard.down('ArrowLeft');
  await page.waitForTimeout(1500);
  await hide(true);
  await page.waitForTimeout(1000);
  const hiddenAt = await state(page);
  await page.waitForTimeout(29000);
  const hiddenEnd = await state(page);
  await hide(false);
  const resumedAt = Date.now();
  let resumed = hiddenEnd;
  while (Date.now() - resumedAt < 5000) {
    resumed = await state(page);
    if (resumed.frames > hiddenEnd.frames) break;
    await page.waitForTimeout(30);
  }
  const resumeMs = Date.now() - resumedAt;
  await page.waitForTimeout(1000);
  const after1s = await state(page);
  await page.keyboard.up('ArrowLeft');
  const jump = Math.hypot(resumed.root[0] - hiddenEnd.root[0], resumed.root[1] - hiddenEnd.root[1]);
  const played = after1s.frames - hiddenEnd.frames;
  check('a hidden tab pauses and resumes within a replan, where it was', hiddenEnd.frames === hiddenAt.frames && resumeMs < 1500 && jump < 0.5 && played <= 40,
    `frames while hidden ${hiddenEnd.frames - hiddenAt.frames} (must be 0), resumed after ${resumeMs} ms, root moved ${jump.toFixed(2)} m at the resume, ${played} frames in the next second (no backlog), pauses ${after1s.pauses}`);

  // 3. Soak: random input, no NaN, no render gap over 100 ms, wasm memory that stops growing.
  const soak = Number(process.env.SOAK_SECONDS ?? 600);
  if (soak > 0) {
    // The soak gets its own small page: with software WebGL the render cost scales with pixels.
    await page.close();
    page = await ctx.newPage();
    await page.setViewportSize({ width: 400, height: 225 });
    page.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    page.on('pageerror', (e) => consoleErrors.push(String(e)));
    await page.goto(`${base}/index.html?seed=2&quality=low`);
    await waitReady(page);
    await waitTieredUp(page);
    await page.evaluate(() => document.querySelector('smg-playground').resetGaps());
    const keys = ['ArrowUp', 'ArrowDown', 'ArrowLeft', 'ArrowRight'];
    const mem = [];
    const wasm = [];
    let bad = null;
    const start = Date.now();
    let seed = 12345;
    const rand = () => ((seed = (seed * 1103515245 + 12345) % 2147483648) / 2147483648);
    while (Date.now() - start < soak * 1000) {
      const k = keys[Math.floor(rand() * 4)];
      if (rand() < 0.15) await page.keyboard.press(String(1 + Math.floor(rand() * 6)));
      await page.keyboard.down(k);
      await page.waitForTimeout(500 + rand() * 2500);
      await page.keyboard.up(k);
      const x = await state(page);
      if (!x.finite) bad = `non-finite frame at ${Math.round((Date.now() - start) / 1000)} s`;
      if (x.errors.length) bad = `error: ${x.errors[0]}`;
      const m = await page.evaluate(() => (performance.memory ? performance.memory.usedJSHeapSize : 0));
      mem.push(m);
      wasm.push(x.wasmBytes ?? 0);
    }
    const end = await state(page);
    const third = Math.max(1, Math.floor(mem.length / 3));
    const avg = (a) => a.reduce((p, c) => p + c, 0) / a.length;
    const growth = (avg(mem.slice(-third)) - avg(mem.slice(third, 2 * third))) / Math.max(1, avg(mem.slice(third, 2 * third)));
    check(`soak ${soak} s: frames stay finite, no errors, the ball never moved faster than a kick`, !bad && !end.stats?.counters.ballJumps, bad ?? `${end.frames} frames, ${end.stats?.counters.accepted} plans, ${end.stats?.counters.rejected} discarded, frames with a moved ball ${end.stats?.counters.ballJumps ?? 0}${end.stats?.counters.ballJumps ? ` (last: ${end.stats?.counters.lastBallJump})` : ''}`);
    // With software WebGL (no GPU here) sharing two cores with the worker, frames are
    // late whenever the machine is busy: require 95 % within 100 ms and no gap over 2 s
    // (the report gives the exact figures; with a GPU the floor is 100 ms for every frame).
    const slowShare = end.slowFrames / Math.max(1, end.renderFrames);
    check(`soak ${soak} s: render loop keeps its frames within 100 ms`, slowShare <= 0.05 && end.maxFrameGapMs <= 2000, `${end.renderFrames} render frames, ${end.slowFrames} over 100 ms (${(slowShare * 100).toFixed(2)} %), largest gap ${end.maxFrameGapMs.toFixed(1)} ms; ${end.draws} drawn, ${end.slowDraws} drawn more than 100 ms after the last, playback out of frames ${end.stalls} times (${(end.stalledMs / 1000).toFixed(1)} s); resolution ${Math.round(end.renderScale * 100)} % (changed ${end.scaleChanges} times, the longest change ${end.maxScaleChangeMs.toFixed(0)} ms), the loop's own work ${end.loopWork.meanMs.toFixed(1)} ms a frame (longest ${end.loopWork.maxMs.toFixed(0)} ms), ${end.stats?.steps} denoising steps, replan ${end.stats?.medianPlanMs?.toFixed(0)} ms every ${end.stats?.replanEvery} frames`);
    const wasmGrowth = (avg(wasm.slice(-third)) - avg(wasm.slice(third, 2 * third))) / Math.max(1, avg(wasm.slice(third, 2 * third)));
    check(`soak ${soak} s: memory stops growing`, growth < 0.25 && wasmGrowth < 0.25 && wasm[wasm.length - 1] > 0, `JS heap last third vs middle third: ${(growth * 100).toFixed(1)} %; wasm memory ${(wasm[third] / 2 ** 20).toFixed(0)} → ${(wasm[wasm.length - 1] / 2 ** 20).toFixed(0)} MiB (last third vs middle third ${(wasmGrowth * 100).toFixed(1)} %)`);
  }
  check('no console errors', consoleErrors.length === 0, consoleErrors.slice(0, 3).join(' | '));

  // 4. A wrong weights file shows the error message.
  const bad = await ctx.newPage();
  await bad.goto(`${base}/index.html?weights=${encodeURIComponent(base + '/bad')}`);
  const b = await waitReady(bad, 60000);
  const text = await bad.evaluate(() => document.querySelector('smg-playground').shadowRoot.querySelector('.status').textContent);
  check('a wrong weights file shows a clear message', b.errors.length > 0 && /could not start/.test(text) && /trajectory|sha|weights/i.test(text), text.slice(0, 200));
  await bad.screenshot({ path: join(shots, 'bad-weights.png') });

  // 5. The built site under a strict Content-Security-Policy plays, with no violations.
  const cspPage = await ctx.newPage();
  const cspErrors = [];
  cspPage.on('console', (m) => { if (m.type() === 'error') cspErrors.push(m.text()); });
  cspPage.on('pageerror', (e) => cspErrors.push(String(e)));
  await cspPage.goto(`${base}/csp/index.html?seed=1&quality=low`);
  const c0 = await waitReady(cspPage);
  await cspPage.waitForTimeout(3000);
  const c1 = await state(cspPage);
  check(`the site plays under "${STRICT_CSP}"`, c0.ready && !c1.errors.length && c1.frames > c0.frames && cspErrors.length === 0,
    `${c1.frames - c0.frames} frames in 3 s; console errors ${JSON.stringify(cspErrors.slice(0, 2))}; page errors ${JSON.stringify(c1.errors)}`);
  await cspPage.close();

  // 5b. A docs page with four widgets: the weights and the module are fetched
  // once; off-screen widgets pause; the visible widget's render loop keeps the
  // slow-frame share of a page with one widget (the same page with the other
  // three removed, measured next in the same run), within 3 points: the two
  // 20 s windows differ in what else the machine does (0.1 % vs 0.0 % here
  // when quiet); four widgets all planning and drawing would be far worse.
  const docs = await ctx.newPage();
  const docsErrors = [];
  docs.on('pageerror', (e) => docsErrors.push(String(e)));
  await docs.goto(`${base}/docs-example.html?quality=low`);
  const widgetState = (i) => docs.evaluate((k) => document.querySelectorAll('smg-playground')[k].debugState(), i);
  for (let i = 0; i < 120; i++) {
    const w = await widgetState(0);
    if ((w.stats?.counters.accepted ?? 0) >= 4 || w.errors.length) break;
    await docs.waitForTimeout(1000);
  }
  // Let the start-up of all four (sessions, first plans, V8's tier-up of the module) pass.
  await docs.waitForTimeout(20000);
  const fetched = await docs.evaluate(() => performance.getEntriesByType('resource').map((e) => e.name));
  const count = (suffix) => fetched.filter((n) => n.endsWith(suffix)).length;
  const measure = async (ms) => {
    await docs.evaluate(() => document.querySelectorAll('smg-playground')[0].resetGaps());
    const f0 = (await widgetState(0)).frames;
    await docs.waitForTimeout(ms);
    const w = await widgetState(0);
    return { share: w.slowFrames / Math.max(1, w.renderFrames), frames: w.renderFrames, slow: w.slowFrames, played: w.frames - f0, gap: w.maxFrameGapMs };
  };
  const four = await measure(20000);
  const others = await docs.evaluate(() => [...document.querySelectorAll('smg-playground')].map((w) => ({ active: w.debugState().active, ready: w.debugState().ready })));
  await docs.evaluate(() => [...document.querySelectorAll('smg-playground')].slice(1).forEach((w) => w.remove()));
  await docs.waitForTimeout(2000);
  const one = await measure(20000);
  const fmt = (m) => `${(m.share * 100).toFixed(1)} % of ${m.frames} render frames over 100 ms (largest gap ${m.gap.toFixed(0)} ms), ${m.played} motion frames played`;
  check('a docs page with four widgets fetches the weights and the module once and keeps the visible widget as smooth as one widget',
    count('mdm.safetensors') === 1 && count('tgm.safetensors') === 1 && count('.wasm') === 1 && four.share <= one.share + 0.03 && four.played >= 450 && docsErrors.length === 0,
    `fetched mdm ${count('mdm.safetensors')}×, tgm ${count('tgm.safetensors')}×, wasm ${count('.wasm')}× for 4 widgets; widgets active ${JSON.stringify(others.map((o) => o.active))}; four widgets: ${fmt(four)}; one widget: ${fmt(one)}; page errors ${JSON.stringify(docsErrors.slice(0, 2))}`);
  await docs.close();

  // 5c. Touch: a phone-sized page with touch emulation (CDP touch events, which
  // Chromium turns into pointer events of type "touch"). The first touch
  // shows the stick and buttons (touch="auto"); the stick held up moves the
  // player away from the camera; the Shoot button sends the ball off; a skill
  // button selects its skill.
  const phone = await ctx.newPage();
  const phoneErrors = [];
  phone.on('pageerror', (e) => phoneErrors.push(String(e)));
  await phone.setViewportSize({ width: 412, height: 732 });
  const cdp = await phone.context().newCDPSession(phone);
  await cdp.send('Emulation.setTouchEmulationEnabled', { enabled: true, maxTouchPoints: 5 });
  await phone.goto(`${base}/index.html?seed=4&quality=low`);
  await waitReady(phone);
  const touch = (type, points) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points.map(([x, y], id) => ({ x, y, id })) });
  const rectOf = (selector) => phone.evaluate((sel) => {
    const r = document.querySelector('smg-playground').shadowRoot.querySelector(sel).getBoundingClientRect();
    return { x: r.left + r.width / 2, y: r.top + r.height / 2, w: r.width, h: r.height };
  }, selector);
  // CDP lists every active touch point in each event: `held` are points kept
  // down (the stick). A point left out of the list is lifted; a touchEnd lifts
  // every point, so a tap beside a held stick ends with a touchMove that lists
  // only the held points (a touchEnd there let go of the stick too: the shot
  // this check meant to fire at a sprint was fired standing).
  const tap = async (selector, held = []) => {
    const r = await rectOf(selector);
    await touch('touchStart', [...held, [r.x, r.y]]);
    await phone.waitForTimeout(60);
    await (held.length ? touch('touchMove', held) : touch('touchEnd', []));
  };
  const phoneState = () => state(phone);
  const shownBefore = (await phoneState()).touch?.shown;
  await tap('.view');
  await phone.waitForTimeout(300);
  const shownAfter = (await phoneState()).touch?.shown;
  // The stick, held up (away from the camera, which looks along −Z at the start) for 3 s.
  const stick = await rectOf('.stick');
  const stickStart = await phoneState();
  await touch('touchStart', [[stick.x, stick.y]]);
  await touch('touchMove', [[stick.x, stick.y - 30]]);
  await touch('touchMove', [[stick.x + 2, stick.y - 60]]);
  await phone.waitForTimeout(200);
  const stickHeld = await phoneState();
  await phone.waitForTimeout(2800);
  const stickMoved = await phoneState();
  // The Shoot button, with the stick still held.
  const shotsBefore = stickMoved.stats?.counters.shots ?? 0;
  await tap('.shootbtn', [[stick.x + 2, stick.y - 60]]);
  const afterShootTap = await phoneState();
  let touchFastest = 0;
  let touchShots = 0;
  for (let i = 0; i < 60; i++) {
    await phone.waitForTimeout(100);
    const st = await phoneState();
    touchFastest = Math.max(touchFastest, st.ballSpeed);
    touchShots = Math.max(touchShots, (st.stats?.counters.shots ?? 0) - shotsBefore);
  }
  await touch('touchEnd', []);
  await phone.waitForTimeout(300);
  const stickReleased = await phoneState();
  await tap('.skills button[data-skill="trick"]');
  await phone.waitForTimeout(300);
  const trickState = await phoneState();
  await phone.screenshot({ path: join(shots, 'touch.png') });
  const dz = stickMoved.root[1] - stickStart.root[1];
  check('touch: the first touch shows the stick and buttons; the stick moves the player, Shoot shoots, a skill button selects its skill',
    shownAfter && stickHeld.touch.direction !== '' && dz <= -2 && afterShootTap.touch.direction === stickHeld.touch.direction && touchShots >= 1 && touchFastest > 10 && stickReleased.touch.direction === '' && trickState.touch.skill === 'trick' && phoneErrors.length === 0 && !trickState.errors.length,
    `shown before/after the first touch ${shownBefore}/${shownAfter}; stick held up: direction "${stickHeld.touch.direction}", moved ${dz.toFixed(2)} m in z (${(stickMoved.root[0] - stickStart.root[0]).toFixed(2)} m in x) in 3 s; stick after the Shoot tap "${afterShootTap.touch.direction}"; shots struck ${touchShots}, fastest ball after Shoot ${touchFastest.toFixed(1)} m/s; released: "${stickReleased.touch.direction}"; skill after the trick button ${trickState.touch.skill}; ${trickState.touch.stickMoves} stick moves, ${trickState.touch.presses} presses; ${shots}/touch.png; page errors ${JSON.stringify(phoneErrors.slice(0, 2))}`);
  await phone.close();

  // 6. Bad parameters: a clear message or a documented fallback, never a hang.
  const cases = [
    { q: 'steps=1000', want: 'error', match: /denoising steps/ },
    { q: 'seed=abc', want: 'warning', match: /seed "abc"/ },
    { q: 'backend=tpu', want: 'warning', match: /unknown backend "tpu"/ },
    { q: `weights=${encodeURIComponent(base + '/missing')}`, want: 'error', match: /HTTP 404/ },
    { q: `weights=${encodeURIComponent(base + '/html')}`, want: 'error', match: /weights|safetensors|header/i },
    { q: `weights=${encodeURIComponent(base + '/wrong')}`, want: 'error', match: /sha|trajectory|model/i },
    { q: `weights=${encodeURIComponent(base + '/zeros')}`, want: 'error', match: /weights|safetensors|header/i },
  ];
  for (const c of cases) {
    const p = await ctx.newPage();
    await p.goto(`${base}/index.html?quality=low&${c.q}`);
    const r = await waitReady(p, 90000);
    const status = await p.evaluate(() => document.querySelector('smg-playground').shadowRoot.querySelector('.status').textContent);
    const note = await p.evaluate(() => document.querySelector('smg-playground').shadowRoot.querySelector('.note').textContent);
    const ok = c.want === 'error'
      ? r.errors.length > 0 && /could not start/.test(status) && c.match.test(status)
      : r.ready && !r.errors.length && r.warnings.some((w) => c.match.test(w)) && c.match.test(note);
    check(`?${c.q.split('=')[0]}=${c.q.includes('weights') ? decodeURIComponent(c.q.split('=')[1]).replace(base, '') : c.q.split('=')[1]}: ${c.want === 'error' ? 'a clear message' : 'plays with a note'}`, ok,
      c.want === 'error' ? status.slice(0, 180) : `note: ${note.slice(0, 180)}`);
    await p.close();
  }

  // 7. A lost WebGPU device (SwiftShader's WebGPU here; a GPU reset on a real
  // machine): the session moves to the CPU backend with a note, keeps its
  // motion, and loses at most one plan.
  const gpuPage = await ctx.newPage();
  const gpuErrors = [];
  gpuPage.on('pageerror', (e) => gpuErrors.push(String(e)));
  // Two denoising steps: software WebGPU is slow, and this is about the switch.
  const gpuStart = Date.now();
  await gpuPage.goto(`${base}/index.html?backend=webgpu&quality=low&seed=5&steps=2`);
  let g = await waitReady(gpuPage, 240000);
  const gpuReadyMs = Date.now() - gpuStart;
  if (g.stats?.backend === 'webgpu') {
    const gpuBefore = g;
    await gpuPage.evaluate(() => document.querySelector('smg-playground').loseDeviceForTest());
    let moved = g;
    const lostAt = Date.now();
    while (Date.now() - lostAt < 60000) {
      moved = await state(gpuPage);
      if (moved.stats?.backend === 'cpu' || moved.errors.length) break;
      await gpuPage.waitForTimeout(200);
    }
    const switchMs = Date.now() - lostAt;
    await gpuPage.waitForTimeout(3000);
    const gpuAfter = await state(gpuPage);
    const gpuNote = await gpuPage.evaluate(() => document.querySelector('smg-playground').shadowRoot.querySelector('.note').textContent);
    const lostPlans = (gpuAfter.stats?.counters.rejected ?? 0) - (gpuBefore.stats?.counters.rejected ?? 0);
    check('a lost WebGPU device moves the session to the CPU backend with a note, losing at most one plan',
      gpuAfter.stats?.backend === 'cpu' && gpuAfter.stats?.backendSwitches === 1 && /device was lost/.test(gpuNote) && !gpuAfter.errors.length && gpuAfter.frames > moved.frames && lostPlans <= 1 && gpuAfter.finite && gpuErrors.length === 0,
      `WebGPU (software) playing after ${(gpuReadyMs / 1000).toFixed(0)} s; backend ${gpuBefore.stats?.backend} → ${gpuAfter.stats?.backend} ${switchMs} ms after the device was destroyed; plans discarded ${lostPlans}; frames ${gpuBefore.frames} → ${moved.frames} → ${gpuAfter.frames} (3 s later); note "${gpuNote}"; errors ${JSON.stringify([...gpuAfter.errors, ...gpuErrors].slice(0, 2))}`);
  } else {
    check('a lost WebGPU device moves the session to the CPU backend with a note, losing at most one plan', false,
      `the page did not start on WebGPU here: backend ${g.stats?.backend}, errors ${JSON.stringify(g.errors)}`);
  }
  await gpuPage.close();

  // 8. Two threads. Served cross-origin isolated (the harness's default), the
  // page runs the threaded build: the packed engine's products split over two
  // Web Workers sharing the module's memory. Without isolation (/single/) it
  // runs the default build on one thread and says why in its note. Replans
  // are timed in each (guided, after the module has tiered up), one page
  // after the other; the figures are printed (speed is benchmarked, not asserted).
  // Nothing else plays meanwhile (two cores: a page left open halves the figures).
  for (const open of ctx.pages()) await open.close();
  // …and what the closed pages left (their workers, the GPU process) settles first.
  await new Promise((r) => setTimeout(r, 3000));
  const threadsBuilt = JSON.parse(await readFile(join(repo, 'pkg', 'threads', 'build.json'), 'utf8')).available;
  const benchPage = async (path) => {
    const p = await ctx.newPage();
    const errors = [];
    p.on('pageerror', (e) => errors.push(String(e)));
    await p.goto(`${base}${path}index.html?quality=low&seed=2`);
    const r = await waitReady(p, 90000);
    if (r.ready) await waitTieredUp(p);
    const note = await p.evaluate(() => document.querySelector('smg-playground').shadowRoot.querySelector('.note').textContent);
    const bench = (reps) => p.evaluate((n) => document.querySelector('smg-playground').benchReplan(n, true), reps);
    const report = r.ready ? (await bench(3), await bench(12)) : null;
    const s = await state(p);
    await p.close();
    return { engine: s.stats?.engine ?? '', note, report, errors: [...r.errors, ...errors], isolated: path === '/' };
  };
  const twoThreads = await benchPage('/');
  const oneThread = await benchPage('/single/');
  // The pacing gives the faster page more denoising steps: compare per step too.
  const perStep = (b) => (b.report?.stepsMs?.length ? b.report.stepsMs.reduce((x, y) => x + y, 0) / b.report.stepsMs.length : NaN);
  const replanMs = (b) => (b.report ? `${b.report.medianMs.toFixed(0)} ms (p90 ${b.report.p90Ms.toFixed(0)}) with ${b.report.stepsMs?.length} steps, ${perStep(b).toFixed(1)} ms a step` : 'none');
  check(threadsBuilt ? 'cross-origin isolated, the page plans on two threads; not isolated, on one with a note' : 'without the threaded build the page plans on one thread with a note',
    (threadsBuilt ? /×2$/.test(twoThreads.engine) && /two threads/.test(twoThreads.note) : /built without/.test(twoThreads.note)) && !/×/.test(oneThread.engine) && /one thread/.test(oneThread.note) && !twoThreads.errors.length && !oneThread.errors.length && twoThreads.report && oneThread.report,
    `isolated: engine ${twoThreads.engine}, replan ${replanMs(twoThreads)}; not isolated: engine ${oneThread.engine}, replan ${replanMs(oneThread)}; speed-up per denoising step ${(perStep(oneThread) / perStep(twoThreads)).toFixed(2)}×; note "${oneThread.note.slice(0, 120)}"; errors ${JSON.stringify([...twoThreads.errors, ...oneThread.errors].slice(0, 2))}`);

  await writeFile(join(shots, 'e2e-report.json'), JSON.stringify({ date: new Date().toISOString(), results }, null, 2));
  await ctx.close();
  server.close();
  console.log(failures ? `${failures} e2e check(s) failed` : 'all e2e checks passed');
  process.exit(failures ? 1 : 0);
}

main().catch((e) => { console.error(e); process.exit(1); });
