// The inference worker: loads the wasm module and the weights, picks the
// backend, and plays frames on request so the page never waits for a replan.
import init, { Playground } from '../../pkg/smg_wasm.js';
import { SKILLS, type Frame, type FromWorker, type Stats, type ToWorker } from './protocol';

/** When this worker started running (epoch ms), for the start-up report. */
const bootAt = performance.timeOrigin + performance.now();
let pg: Playground | null = null;
/** The module's linear memory (its size is reported with every batch). */
let wasmMemory: WebAssembly.Memory | null = null;
let busy = false;
const queue: ToWorker[] = [];
const post = (m: FromWorker) => (self as unknown as Worker).postMessage(m);

/** Frames from the packed Float64Array (crates/smg-wasm/src/session.rs pack_frames). */
function unpack(a: Float64Array, stride: number): Frame[] {
  const out: Frame[] = [];
  for (let o = 0; o + stride <= a.length; o += stride) {
    const s = (k: number, n: number) => Array.from(a.subarray(o + k, o + k + n));
    out.push({
      index: a[o], origin: [a[o + 1], a[o + 2]],
      joints: s(3, 72), rotations: s(75, 96),
      ball: s(171, 3) as [number, number, number], ballRotation: s(174, 4) as [number, number, number, number],
      ballVelocity: s(178, 3) as [number, number, number],
      contacts: a[o + 181], ballControlled: a[o + 182] > 0.5, skill: SKILLS[a[o + 183]] ?? 'dribble',
    });
  }
  return out;
}

async function fetchWithProgress(url: string, file: string): Promise<Uint8Array> {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`could not load ${file}: HTTP ${res.status} (${url})`);
  const total = Number(res.headers.get('content-length') ?? 0);
  if (!res.body) return new Uint8Array(await res.arrayBuffer());
  const reader = res.body.getReader();
  const parts: Uint8Array[] = [];
  let loaded = 0;
  let reported = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    parts.push(value);
    loaded += value.length;
    // About ten updates per file, not one per network chunk: each one costs
    // the page's thread a message and a text change while it sets up the scene.
    if (loaded - reported >= Math.max(1 << 20, total / 10) || loaded === total) {
      reported = loaded;
      post({ type: 'progress', file, loaded, total });
    }
  }
  const out = new Uint8Array(loaded);
  let o = 0;
  for (const p of parts) { out.set(p, o); o += p.length; }
  return out;
}

async function manifestSha(base: string, model: string): Promise<string | undefined> {
  try {
    const r = await fetch(`${base}/${model}.manifest.json`);
    if (!r.ok) return undefined;
    return (await r.json()).sha256 as string | undefined;
  } catch { return undefined; }
}

/** 'auto': WebGPU on a hardware adapter; the CPU backend when there is none or it is a software fallback. */
async function chooseBackend(wanted: 'auto' | 'cpu' | 'webgpu'): Promise<{ backend: 'cpu' | 'webgpu'; note: string }> {
  const gpu = (navigator as unknown as { gpu?: { requestAdapter(): Promise<any> } }).gpu;
  if (wanted === 'cpu') return { backend: 'cpu', note: 'CPU backend (chosen)' };
  if (!gpu) {
    if (wanted === 'webgpu') throw new Error('this browser has no WebGPU (navigator.gpu is missing); remove backend=webgpu to use the CPU backend');
    return { backend: 'cpu', note: 'CPU backend: this browser has no WebGPU' };
  }
  const adapter = await gpu.requestAdapter();
  if (!adapter) {
    if (wanted === 'webgpu') throw new Error('WebGPU has no adapter here; remove backend=webgpu to use the CPU backend');
    return { backend: 'cpu', note: 'CPU backend: no WebGPU adapter' };
  }
  const fallback = Boolean(adapter.info?.isFallbackAdapter ?? adapter.isFallbackAdapter);
  if (wanted === 'webgpu') return { backend: 'webgpu', note: fallback ? 'WebGPU on a software adapter (slow; chosen)' : 'WebGPU' };
  if (fallback) return { backend: 'cpu', note: 'CPU backend: the WebGPU adapter is a software fallback, which is slower here' };
  return { backend: 'webgpu', note: 'WebGPU' };
}

async function handle(m: ToWorker) {
  switch (m.type) {
    case 'init': {
      // Compile the wasm, fetch the weights and their manifests, and ask for
      // a WebGPU adapter all at once; then build the session.
      const t0 = performance.now();
      // The page sets up its scene only now, so the two do not fight over
      // the CPU (and the page's thread) while the worker starts.
      post({ type: 'booted' });
      let wasmMs = 0;
      let weightsMs = 0;
      const [, [tgmSha256, mdmSha256], [tgm, mdm], choice] = await Promise.all([
        init().then((exports) => { wasmMemory = exports.memory; wasmMs = performance.now() - t0; }),
        Promise.all([manifestSha(m.weightsBase, 'tgm'), manifestSha(m.weightsBase, 'mdm')]),
        Promise.all([
          fetchWithProgress(`${m.weightsBase}/tgm.safetensors`, 'tgm.safetensors'),
          fetchWithProgress(`${m.weightsBase}/mdm.safetensors`, 'mdm.safetensors'),
        ]).then((w) => { weightsMs = performance.now() - t0; return w; }),
        chooseBackend(m.backend),
      ]);
      const t1 = performance.now();
      pg = await Playground.create(tgm, mdm, choice.backend, { ...m.options, tgmSha256, mdmSha256 });
      // On WebGPU the first replan compiles the shaders: do it now, not in
      // the first frames the player sees.
      const warmUpMs = choice.backend === 'webgpu' ? await pg.warmUp() : 0;
      const createMs = performance.now() - t1;
      post({ type: 'ready', backend: choice.backend, note: choice.note, startup: { bootAt, initAt: performance.timeOrigin + t0, wasmMs, weightsMs, createMs, warmUpMs } });
      break;
    }
    case 'input':
      // Replans from a frame just ahead of the one on screen: the frames
      // generated beyond it are replaced (the page drops its copies).
      pg?.setInputAt(m.direction, m.skill, m.shown);
      break;
    case 'need': {
      if (!pg) return;
      const t0 = performance.now();
      const packed = await pg.advance(m.count);
      const frames = unpack(packed, Playground.frameStride());
      const stats = JSON.parse(pg.stats()) as Stats;
      post({ type: 'frames', frames, stats, workerMs: performance.now() - t0, wasmBytes: wasmMemory?.buffer.byteLength ?? 0 });
      break;
    }
    case 'bvh':
      if (pg) post({ type: 'bvh', text: pg.exportBvh(m.seconds) });
      break;
  }
}

async function pump() {
  if (busy) return;
  busy = true;
  while (queue.length) {
    const m = queue.shift()!;
    try {
      await handle(m);
    } catch (e) {
      post({ type: 'error', message: e instanceof Error ? e.message : String(e) });
    }
  }
  busy = false;
}

self.onmessage = (e: MessageEvent<ToWorker>) => {
  // Inputs jump the queue so a key takes effect before more frames are made.
  if (e.data.type === 'input') queue.unshift(e.data); else queue.push(e.data);
  void pump();
};
