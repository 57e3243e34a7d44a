// Runs bench.js in headless Chromium for each engine and prints a Markdown
// table. Serves the repository root with COOP/COEP (so threads work).
//   cd bench/ort_web && npm install && node run.mjs [--reps 20]
// Needs bench/out/*.onnx (python3 bench/onnx_models.py), pkg/ and weights/
// (./scripts/build-web.sh).
import { createServer } from 'node:http';
import { readFile, mkdtemp } from 'node:fs/promises';
import { existsSync } from 'node:fs';
import { join, extname, resolve, dirname } from 'node:path';
import { tmpdir } from 'node:os';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');
const repsArg = process.argv.indexOf('--reps');
const reps = repsArg > 0 ? Number(process.argv[repsArg + 1]) : 20;
const only = process.env.ENGINES?.split(',');
const MIME = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.json': 'application/json' };

const server = createServer(async (req, res) => {
  let path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  // wasm-bindgen-rayon's workers import the threaded build by its folder (pkg/threads/index.js).
  if (path.endsWith('/')) path += existsSync(join(root, path, 'index.html')) ? 'index.html' : 'index.js';
  const file = join(root, path);
  if (!file.startsWith(root) || !existsSync(file)) { res.writeHead(404); return res.end(); }
  const body = await readFile(file);
  res.writeHead(200, { 'content-type': MIME[extname(file)] ?? 'application/octet-stream', 'cross-origin-opener-policy': 'same-origin', 'cross-origin-embedder-policy': 'require-corp', 'cross-origin-resource-policy': 'same-origin' });
  res.end(body);
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const base = `http://127.0.0.1:${server.address().port}`;

const runs = [
  ['ort-wasm', 1, 'onnxruntime-web wasm SIMD, 1 thread'],
  ['ort-wasm', 2, 'onnxruntime-web wasm SIMD, 2 threads (COOP/COEP)'],
  ['smg-cpu', 1, 'smg wasm, packed engine (SIMD128), 1 thread'],
  ['smg-threads', 2, 'smg wasm threaded build, 2 threads, in a worker (guided, 8 steps)'],
  ['alternate', 1, 'alternating in one page: onnxruntime-web 1 thread (unguided) / smg wasm (guided)'],
  ['alternate-threads', 1, 'alternating in one page: onnxruntime-web 1 thread (unguided) / smg wasm threaded build, 2 threads, in a worker (guided)'],
  ['alternate-threads', 1, 'the same with 200 ms idle before each replan', '&gap=200'],
  ['ort-webgpu', 1, 'onnxruntime-web WebGPU (SwiftShader)'],
  ['smg-webgpu', 1, 'smg wasm, burn-wgpu WebGPU (SwiftShader)'],
].filter(([e]) => !only || only.includes(e));

console.log(`| engine (headless Chromium, this machine) | ms per replan, median / p90 | guided (2 of 8 steps), median / p90 |\n|---|---|---|`);
for (const [engine, threads, label, extra = ''] of runs) {
  const ctx = await chromium.launchPersistentContext(await mkdtemp(join(tmpdir(), 'smg-bench-')), {
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: ['--no-sandbox', '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run', '--enable-unsafe-webgpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
  });
  const page = await ctx.newPage();
  const slow = engine.endsWith('webgpu');
  await page.goto(`${base}/bench/ort_web/index.html?engine=${engine}&threads=${threads}&reps=${slow ? 2 : reps}${extra}`);
  await page.waitForFunction(() => window.__result, null, { timeout: 900000 });
  const r = await page.evaluate(() => window.__result);
  await ctx.close();
  if (r.error) { console.log(`| ${label} | error: ${r.error.split('\n')[0]} | |`); continue; }
  if (r.smg) {
    console.log(`| ${label}${r.smgEngine ? ` [${r.smgEngine}]` : ""} | ${r.median.toFixed(1)} / ${r.p90.toFixed(1)} vs ${r.smg.median.toFixed(1)} / ${r.smg.p90.toFixed(1)} (median ratio ${r.ratio.toFixed(2)}) | |`);
    continue;
  }
  const guided = r.guidedMedian ? `${r.guidedMedian.toFixed(1)} / ${r.guidedP90.toFixed(1)}` : '–';
  console.log(`| ${label}${threads > 1 && !r.crossOriginIsolated ? ' (not isolated!)' : ''} | ${r.median.toFixed(1)} / ${r.p90.toFixed(1)} | ${guided} |`);
}
server.close();
