// Shared by the end-to-end tests (playground.mjs) and the hour-long soak
// (soak.mjs): the static server for web/dist (with the hostile weight
// folders and the strict-CSP path the e2e uses), headless Chromium, and
// the widget's debug state.
import { createServer } from 'node:http';
import { readFile, mkdtemp, writeFile } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { join, extname, resolve, dirname } from 'node:path';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import { createRequire } from 'node:module';

const here = dirname(fileURLToPath(import.meta.url));
export const repo = resolve(here, '../..');
const require = createRequire(join(repo, 'web', 'package.json'));
const { chromium } = require('playwright-core');
const MIME = { '.svg': 'image/svg+xml', '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json', '.css': 'text/css', '.safetensors': 'application/octet-stream', '.png': 'image/png' };
/** The policy of issue 15: what an embedding site with a strict CSP allows. */
export const STRICT_CSP = "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; worker-src 'self'";

/** The headers that make a page cross-origin isolated (SharedArrayBuffer, so the threaded build). */
export const ISOLATION = { 'cross-origin-opener-policy': 'same-origin', 'cross-origin-embedder-policy': 'require-corp' };

/** Serves the built site in `dist` on a free port, cross-origin isolated
 *  (`ISOLATION`) except under `/single/…`; `/csp/…` adds the strict policy,
 *  `/missing|html|zeros|wrong/…` and `/bad/…` serve hostile weights. */
export async function serve(dist) {
  const server = createServer(async (req, res) => {
    const url = new URL(req.url, 'http://x');
    let path = decodeURIComponent(url.pathname);
    // Hostile weight folders for the bad-parameter cases.
    const hostile = /^\/(missing|html|zeros|wrong)\/(.*)$/.exec(path);
    if (hostile) {
      const [, kind, name] = hostile;
      if (kind === 'missing') { res.writeHead(404); return res.end('not found'); }
      if (kind === 'html') { res.writeHead(200, { 'content-type': 'text/html' }); return res.end('<!doctype html><title>Not the weights</title><p>A web page, not a weights file.</p>'); }
      const real = await readFile(join(dist, 'weights', name));
      const body = kind === 'zeros' && name.endsWith('.safetensors') ? Buffer.alloc(real.length)
        : kind === 'wrong' && name === 'tgm.safetensors' ? await readFile(join(dist, 'weights', 'mdm.safetensors')) : real;
      res.writeHead(200, { 'content-type': MIME[extname(name)] ?? 'application/octet-stream', 'content-length': body.length });
      return res.end(body);
    }
    // The built site under a strict Content-Security-Policy.
    const csp = path.startsWith('/csp/');
    if (csp) path = path.slice(4);
    // The same site without cross-origin isolation (one thread).
    const single = path.startsWith('/single/');
    if (single) path = path.slice(7);
    if (path.startsWith('/bad/')) {
      // A wrong weights file: the first 4 KB of the real one (truncated).
      const real = await readFile(join(dist, 'weights', path.slice(5)));
      const body = path.endsWith('tgm.safetensors') ? real.subarray(0, 4096) : real;
      res.writeHead(200, { 'content-type': MIME[extname(path)] ?? 'application/octet-stream', 'content-length': body.length });
      return res.end(body);
    }
    if (path.endsWith('/')) path += 'index.html';
    const file = join(dist, path);
    if (!file.startsWith(dist) || !existsSync(file)) { res.writeHead(404); return res.end('not found'); }
    const body = await readFile(file);
    const headers = { 'content-type': MIME[extname(file)] ?? 'application/octet-stream', 'content-length': body.length, ...(single ? {} : ISOLATION) };
    if (csp) headers['content-security-policy'] = STRICT_CSP;
    res.writeHead(200, headers);
    res.end(body);
  });
  await new Promise((r) => server.listen(0, '127.0.0.1', r));
  return { server, base: `http://127.0.0.1:${server.address().port}` };
}

/** Headless Chromium with WebGPU enabled and SwiftShader for WebGL. */
export async function launch(extraArgs = []) {
  const userDataDir = await mkdtemp(join(tmpdir(), 'smg-chromium-'));
  return chromium.launchPersistentContext(userDataDir, {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    viewport: { width: 960, height: 540 },
    args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--enable-unsafe-webgpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', ...extraArgs],
  });
}

export const state = (page) => page.evaluate(() => document.querySelector('smg-playground').debugState());

/** Saves the frame on screen at full resolution (the widget's picture API: no HUD, no dynamic resolution). */
export async function snap(page, shots, name) {
  const png = await page.evaluate(async () => {
    const blob = await document.querySelector('smg-playground').snapshot(1);
    return Array.from(new Uint8Array(await blob.arrayBuffer()));
  });
  await writeFile(join(shots, name), Buffer.from(png));
  return png.length;
}

export async function waitReady(page, timeoutMs = 120000) {
  const t0 = Date.now();
  for (;;) {
    const s = await state(page);
    if (s.errors.length) return s;
    if (s.ready && s.frames >= 0) return s;
    if (Date.now() - t0 > timeoutMs) return s;
    await page.waitForTimeout(100);
  }
}

/** Waits (up to `seconds`) until the page has accepted `plans` plans: by then V8 has
 *  tiered the wasm module up, so what follows measures behaviour, not start-up. */
export async function waitTieredUp(page, plans = 4, seconds = 90) {
  for (let i = 0; i < seconds; i++) {
    const w = await state(page);
    if ((w.stats?.counters.accepted ?? 0) >= plans || w.errors.length) return w;
    await page.waitForTimeout(1000);
  }
  return state(page);
}
