// The inference worker: loads the wasm module and the weights, picks the
// backend, and plays frames on request so the page never waits for a replan.
import type { Playground, ReplanInterrupt } from '../../pkg/smg_wasm.js';
import type * as Glue from '../../pkg/smg_wasm.js';
import type { Contract, FromWorker, Stats, ToWorker } from './protocol';

/** When this worker started running (epoch ms), for the start-up report. */
const bootAt = performance.timeOrigin + performance.now();
let pg: Playground | null = null;
/** Stops a replan under way when an input arrives (the session's `ReplanInterrupt`). */
let interrupt: ReplanInterrupt | null = null;
/** The module's linear memory (its size is reported with every batch). */
let wasmMemory: WebAssembly.Memory | null = null;
let busy = false;
/** The backend the session runs on now, and the weight bytes (kept to rebuild on the CPU). */
let backend: 'cpu' | 'webgpu' = 'cpu';
let weights: { tgm: ArrayBuffer; mdm: ArrayBuffer } | null = null;
/** Why the WebGPU device was lost (null while it is not). */
let lostReason: string | null = null;
/** The GPU devices this worker made (wgpu asks through navigator.gpu). */
const devices: { destroy(): void; lost: Promise<unknown> }[] = [];

/** Watches every GPU device wgpu creates here for loss (a GPU reset, a driver update, `destroy()`). */
function watchDevices() {
  // eslint-disable-next-line @typescript-eslint/no-explicit-any
  const gpu = (navigator as any).gpu;
  if (!gpu) return;
  const requestAdapter = gpu.requestAdapter.bind(gpu);
  // eslint-disable-next-line @typescript-eslint/no-explicit-any
  gpu.requestAdapter = async (options?: unknown): Promise<any> => {
    const adapter = await requestAdapter(options);
    if (!adapter) return adapter;
    const requestDevice = adapter.requestDevice.bind(adapter);
    // eslint-disable-next-line @typescript-eslint/no-explicit-any
    adapter.requestDevice = async (descriptor?: unknown): Promise<any> => {
      const device = await requestDevice(descriptor);
      devices.push(device);
      device.lost.then((info: { reason?: string; message?: string }) => {
        lostReason = info.message || info.reason || 'unknown reason';
      });
      return device;
    };
    return adapter;
  };
}
watchDevices();

/** After a lost device: the same session, its models loaded again on the CPU. */
function moveToCpu() {
  if (!pg || !weights) return;
  pg.switchToCpu(new Uint8Array(weights.tgm), new Uint8Array(weights.mdm));
  backend = 'cpu';
  post({ type: 'notice', message: `the WebGPU device was lost (${lostReason}): switched to the CPU backend` });
}
const queue: ToWorker[] = [];
const post = (m: FromWorker, transfer: Transferable[] = []) => (self as unknown as Worker).postMessage(m, transfer);

async function handle(m: ToWorker) {
  switch (m.type) {
    case 'init': {
      // The page compiled the module and fetched the weights (once for all
      // its widgets); instantiate, ask for a WebGPU adapter, build the session.
      const t0 = performance.now();
      const choice = m.choice;
      // The page compiled the build its choice needs: the threaded one shares
      // its memory with the rayon pool's workers, started here.
      const glue: typeof Glue = choice.threads
        ? ((await import('../../pkg/threads/index.js')) as unknown as typeof Glue)
        : await import('../../pkg/smg_wasm.js');
      const exports = await glue.default({ module_or_path: m.module });
      wasmMemory = exports.memory;
      if (choice.threads) await (glue as unknown as { initThreadPool(n: number): Promise<void> }).initThreadPool(2);
      const wasmMs = performance.now() - t0;
      const t1 = performance.now();
      const w = m.weights;
      backend = choice.backend;
      weights = { tgm: w.tgm, mdm: w.mdm };
      pg = await glue.Playground.create(new Uint8Array(w.tgm), new Uint8Array(w.mdm), choice.backend, { ...m.options, tgmSha256: w.tgmSha256, mdmSha256: w.mdmSha256 });
      interrupt = pg.replanInterrupt();
      // On WebGPU the first replan compiles the shaders: do it now, not in
      // the first frames the player sees.
      const warmUpMs = choice.backend === 'webgpu' ? await pg.warmUp() : 0;
      const createMs = performance.now() - t1;
      const contract = glue.Playground.contract() as Contract;
      post({ type: 'ready', backend: choice.backend, note: choice.note, startup: { bootAt, initAt: performance.timeOrigin + t0, wasmMs, createMs, warmUpMs }, contract });
      break;
    }
    case 'input': {
      // Replans from a frame just ahead of the one on screen: the frames
      // generated beyond it are replaced (the page drops its copies). The
      // page played on while the message waited here (behind a replan in
      // progress): count those frames in.
      const waitedMs = Math.max(0, performance.timeOrigin + performance.now() - m.sentAt);
      const playedMeanwhile = Number.isFinite(waitedMs) ? Math.ceil(waitedMs / (1000 / 30)) : 0;
      // (At most the frames the session keeps snapshots of: SNAPSHOT_FRAMES in session.rs.)
      pg?.setInputAt(m.direction, m.skill, m.shown + Math.min(playedMeanwhile, 90));
      break;
    }
    case 'need': {
      if (!pg) return;
      const t0 = performance.now();
      if (lostReason !== null && backend === 'webgpu') moveToCpu();
      let packed: Float64Array;
      try {
        packed = await pg.advance(m.count);
      } catch (e) {
        // Lost in the middle of a replan: once more on the CPU.
        if (lostReason === null || backend !== 'webgpu') throw e;
        moveToCpu();
        packed = await pg.advance(m.count);
      }
      const stats = JSON.parse(pg.stats()) as Stats;
      post({ type: 'frames', packed, stats, workerMs: performance.now() - t0, wasmBytes: wasmMemory?.buffer.byteLength ?? 0 }, [packed.buffer]);
      break;
    }
    case 'bvh':
      if (pg) post({ type: 'bvh', text: pg.exportBvh(m.seconds) });
      break;
    case 'bench':
      if (pg) post({ type: 'bench', report: JSON.parse(await pg.benchReplan(m.reps, m.guided)) });
      break;
    case 'loseDevice':
      // A test hook: what a GPU reset between two replans does (the loss
      // is signalled before the next request is handled).
      for (const d of devices) d.destroy();
      await Promise.all(devices.map((d) => d.lost));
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

// The page sets up its scene once the worker runs (so the two do not start
// at the very same moment on a machine with few cores).
post({ type: 'booted' });

self.onmessage = (e: MessageEvent<ToWorker>) => {
  // Inputs jump the queue so a key takes effect before more frames are made,
  // and stop a replan under way (the session yields between its denoising
  // steps, so this runs during one): the stale plan is steered at once.
  // Several inputs keep their order (a key released then the next pressed:
  // the press must win), ahead of everything else.
  if (e.data.type === 'input') {
    const firstOther = queue.findIndex((q) => q.type !== 'input');
    queue.splice(firstOther === -1 ? queue.length : firstOther, 0, e.data);
    if (busy) interrupt?.request();
  } else queue.push(e.data);
  void pump();
};
