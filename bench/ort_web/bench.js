// One replan = the TGM once + 8 MDM calls (batch 1), as in bench/ort_native.py.
// ?engine=ort-wasm|ort-webgpu|smg-cpu|smg-threads|smg-webgpu|alternate|alternate-threads &threads=N &reps=N
const params = new URLSearchParams(location.search);
const engine = params.get('engine') ?? 'ort-wasm';
const threads = Number(params.get('threads') ?? 1);
const reps = Number(params.get('reps') ?? 20);
const out = document.getElementById('out');

function stats(times) {
  const s = [...times].sort((a, b) => a - b);
  return { median: s[Math.floor(s.length / 2)], p90: s[Math.min(s.length - 1, Math.floor(s.length * 0.9))] };
}

function gaussian(n, seed) {
  let s = seed >>> 0 || 1;
  const u = () => { s ^= s << 13; s >>>= 0; s ^= s >> 17; s ^= s << 5; s >>>= 0; return (s + 0.5) / 4294967296; };
  const a = new Float32Array(n);
  for (let i = 0; i < n; i++) a[i] = Math.sqrt(-2 * Math.log(u())) * Math.cos(2 * Math.PI * u());
  return a;
}

function timeFeatures(t, d = 256) {
  const f = new Float32Array(d);
  for (let k = 0; k < d / 2; k++) {
    const w = Math.exp(-((2 * k) / d) * Math.log(10000));
    f[2 * k] = Math.sin(t * w);
    f[2 * k + 1] = Math.cos(t * w);
  }
  return f;
}

async function ortSessions() {
  const ort = await import('./node_modules/onnxruntime-web/dist/ort.all.min.mjs');
  ort.env.wasm.numThreads = threads;
  ort.env.wasm.wasmPaths = new URL('./node_modules/onnxruntime-web/dist/', location.href).href;
  const ep = engine === 'ort-webgpu' ? ['webgpu'] : ['wasm'];
  const opts = { executionProviders: ep, graphOptimizationLevel: 'all' };
  const tgm = await ort.InferenceSession.create('../out/tgm.onnx', opts);
  const mdm = await ort.InferenceSession.create('../out/mdm.onnx', opts);
  return { ort, tgm, mdm };
}

/** One ORT replan (TGM + 8 MDM calls); returns its milliseconds. */
async function ortReplan({ ort, tgm, mdm }, i) {
  const T = (data, dims) => new ort.Tensor('float32', data, dims);
  const skill = new Float32Array(6); skill[0] = 1;
  {
    const t0 = performance.now();
    const trajectory = Object.values(await tgm.run({ skill: T(skill, [1, 6]), past: T(gaussian(80, i + 1), [1, 10, 8]), goal: T(gaussian(8, i + 2), [1, 8]), noise: T(gaussian(360, i + 3), [1, 45, 8]) }))[0];
    let x = gaussian(45 * 168, i + 4);
    const past = T(gaussian(1680, i + 5), [1, 10, 168]);
    for (let k = 0; k < 8; k++) {
      const res = await mdm.run({ x_t: T(x, [1, 45, 168]), time: T(timeFeatures(7 - k), [1, 256]), skill: T(skill, [1, 6]), trajectory: T(trajectory.data, [1, 45, 8]), past });
      const x0 = Object.values(res)[0].data;
      const next = new Float32Array(x.length);
      for (let j = 0; j < x.length; j++) next[j] = 0.6 * x0[j] + 0.4 * x[j];
      x = next;
    }
    return performance.now() - t0;
  }
}

async function ortBench() {
  const sessions = await ortSessions();
  const times = [];
  for (let i = 0; i < reps + 2; i++) {
    const ms = await ortReplan(sessions, i);
    if (i >= 2) times.push(ms);
  }
  return { engine, threads, crossOriginIsolated, ...stats(times), reps };
}

async function smgPlayground(backend) {
  const { default: init, Playground } = await import(params.get('pkg') ?? '/pkg/smg_wasm.js');
  await init();
  const get = async (n) => new Uint8Array(await (await fetch(`/weights/${n}`)).arrayBuffer());
  const pg = await Playground.create(await get('tgm.safetensors'), await get('mdm.safetensors'), backend, { seed: 1 });
  pg.setInput('right', 'dribble');
  await pg.advance(20);
  return pg;
}

/** ORT and the project's replan alternately in one page, so slow drifts of
 *  the machine hit both alike; the project's replan is the full guided one. */
async function alternateBench() {
  const sessions = await ortSessions();
  const pg = await smgPlayground('cpu');
  const a = [], b = [];
  for (let i = 0; i < reps + 2; i++) {
    const ms = await ortReplan(sessions, i);
    const ours = await pg.warmUp();
    if (i >= 2) { a.push(ms); b.push(ours); }
  }
  return { engine, threads, crossOriginIsolated, ...stats(a), smg: stats(b), ratio: stats(b.map((v, i) => v / a[i])).median, reps };
}

/** The project's replan in a worker (smg-worker.js): the threaded build
 *  with `smgThreads` > 1 (the main thread may not block on its pool). */
async function smgWorker(smgThreads) {
  const w = new Worker('./smg-worker.js', { type: 'module' });
  const next = () => new Promise((resolve, reject) => {
    w.onmessage = (e) => (e.data.error ? reject(new Error(e.data.error)) : resolve(e.data));
  });
  let reply = next();
  w.postMessage({ init: { pkg: smgThreads > 1 ? '/pkg/threads/index.js' : '/pkg/smg_wasm.js', threads: smgThreads } });
  const { engine: smgEngine } = await reply;
  return { smgEngine, replan: async () => { reply = next(); w.postMessage({ replan: true }); return (await reply).ms; } };
}

/** As `alternateBench`, with the project's replan in a worker on two threads. */
async function alternateThreadsBench() {
  const sessions = await ortSessions();
  const smg = await smgWorker(2);
  // ?gap=ms: an idle pause before each engine's replan (to see whether one disturbs the next).
  const gap = Number(params.get('gap') ?? 0);
  const idle = () => new Promise((r) => setTimeout(r, gap));
  const a = [], b = [];
  for (let i = 0; i < reps + 2; i++) {
    if (gap) await idle();
    const ms = await ortReplan(sessions, i);
    if (gap) await idle();
    const ours = await smg.replan();
    if (i >= 2) { a.push(ms); b.push(ours); }
  }
  return { engine, threads, crossOriginIsolated, smgEngine: smg.smgEngine, ...stats(a), smg: stats(b), ratio: stats(b.map((v, i) => v / a[i])).median, reps };
}

/** The threaded build alone, in a worker (no onnxruntime-web in the page). */
async function smgThreadsBench() {
  const smg = await smgWorker(2);
  const times = [];
  for (let i = 0; i < reps + 2; i++) {
    const ms = await smg.replan();
    if (i >= 2) times.push(ms);
  }
  return { engine, threads: 2, crossOriginIsolated, smgEngine: smg.smgEngine, median: stats(times).median, p90: stats(times).p90, reps };
}

async function smgBench() {
  const pg = await smgPlayground(engine === 'smg-webgpu' ? 'webgpu' : 'cpu');
  const unguided = JSON.parse(await pg.benchReplan(reps, false));
  const guided = JSON.parse(await pg.benchReplan(reps, true));
  return { engine, threads: 1, crossOriginIsolated, median: unguided.medianMs, p90: unguided.p90Ms, guidedMedian: guided.medianMs, guidedP90: guided.p90Ms, detail: { unguided, guided }, reps };
}

(engine === 'alternate' ? alternateBench() : engine === 'alternate-threads' ? alternateThreadsBench() : engine === 'smg-threads' ? smgThreadsBench() : engine.startsWith('ort') ? ortBench() : smgBench())
  .then((r) => { window.__result = r; out.textContent = JSON.stringify(r, null, 1); })
  .catch((e) => { window.__result = { engine, error: String(e && e.stack || e) }; out.textContent = String(e); });
