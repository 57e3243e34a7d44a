// What the widgets of one page share: the compiled wasm module and the
// weight files (fetched and compiled once per page, however many widgets),
// and a gate that lets only as many workers plan at once as the machine has
// cores for (one on a 2-core machine), so widgets on screen together take
// turns instead of fighting over the CPU.
import wasmUrl from '../../pkg/smg_wasm_bg.wasm?url';

/** The bytes of both models and their manifests' SHA-256 (undefined when a manifest is missing). */
export interface WeightFiles {
  tgm: ArrayBuffer;
  mdm: ArrayBuffer;
  tgmSha256?: string;
  mdmSha256?: string;
}

/** Progress of one file download, bytes. */
export type Progress = (file: string, loaded: number, total: number) => void;

const modulePromises = new Map<boolean, Promise<WebAssembly.Module>>();
const weightPromises = new Map<string, Promise<WeightFiles>>();
const listeners = new Map<string, Set<Progress>>();

/** The wasm module (the threaded build with `threads`), compiled once per
 *  page (a `WebAssembly.Module` can be posted to every worker). */
export function sharedModule(threads = false): Promise<WebAssembly.Module> {
  let p = modulePromises.get(threads);
  if (!p) {
    p = (async () => {
      const url = threads ? await threadsWasmUrl() : wasmUrl;
      const res = await fetch(url);
      if (!res.ok) throw new Error(`could not load the wasm module: HTTP ${res.status} (${url})`);
      // Streaming compilation needs the application/wasm type; fall back to bytes.
      if ((res.headers.get('content-type') ?? '').startsWith('application/wasm')) return WebAssembly.compileStreaming(res);
      return WebAssembly.compile(await res.arrayBuffer());
    })();
    modulePromises.set(threads, p);
    // A failed compile is not cached: the next widget tries again.
    p.catch(() => modulePromises.delete(threads));
  }
  return p;
}

/** Where the threaded build's module is (a separate chunk: pages that do not use it never
 *  load it; `chooseBackend` asks for it only where it was built). */
async function threadsWasmUrl(): Promise<string> {
  return (await import('../../pkg/threads/smg_wasm_bg.wasm?url')).default;
}

async function fetchWithProgress(url: string, file: string, base: string): Promise<ArrayBuffer> {
  const res = await fetch(url);
  if (!res.ok) throw new Error(`could not load ${file}: HTTP ${res.status} (${url})`);
  const total = Number(res.headers.get('content-length') ?? 0);
  if (!res.body) return res.arrayBuffer();
  const reader = res.body.getReader();
  const parts: Uint8Array[] = [];
  let loaded = 0;
  let reported = 0;
  for (;;) {
    const { done, value } = await reader.read();
    if (done) break;
    parts.push(value);
    loaded += value.length;
    // About ten updates per file, not one per network chunk.
    if (loaded - reported >= Math.max(1 << 20, total / 10) || loaded === total) {
      reported = loaded;
      for (const l of listeners.get(base) ?? []) l(file, loaded, total);
    }
  }
  const out = new Uint8Array(loaded);
  let o = 0;
  for (const p of parts) { out.set(p, o); o += p.length; }
  return out.buffer;
}

async function manifestSha(base: string, model: string): Promise<string | undefined> {
  try {
    const r = await fetch(`${base}/${model}.manifest.json`);
    if (!r.ok) return undefined;
    return (await r.json()).sha256 as string | undefined;
  } catch { return undefined; }
}

/**
 * Both weight files under `base`, fetched once per page and base URL; each
 * caller gets the same buffers (posting them to a worker copies them).
 * `progress` hears about the downloads while they run.
 */
export function sharedWeights(base: string, progress?: Progress): Promise<WeightFiles> {
  if (progress) {
    if (!listeners.has(base)) listeners.set(base, new Set());
    listeners.get(base)!.add(progress);
  }
  let p = weightPromises.get(base);
  if (!p) {
    p = (async () => {
      const [tgmSha256, mdmSha256, tgm, mdm] = await Promise.all([
        manifestSha(base, 'tgm'),
        manifestSha(base, 'mdm'),
        fetchWithProgress(`${base}/tgm.safetensors`, 'tgm.safetensors', base),
        fetchWithProgress(`${base}/mdm.safetensors`, 'mdm.safetensors', base),
      ]);
      return { tgm, mdm, tgmSha256, mdmSha256 };
    })();
    weightPromises.set(base, p);
    // A failed download is not cached either.
    p.catch(() => weightPromises.delete(base));
    p.finally(() => listeners.delete(base)).catch(() => {});
  }
  return p;
}

/** How many widgets of a page may plan at once: half the cores, at least one. */
export function planSlots(cores = navigator.hardwareConcurrency || 2): number {
  return Math.max(1, Math.floor(cores / 2));
}

/**
 * A first-come, first-served gate over `slots` planning slots. A widget
 * asks before it sends its worker a request for frames and gives the slot
 * back when the frames arrive (or the worker fails, or the widget goes).
 */
export class PlanGate {
  private holders = new Set<object>();
  private waiting: { who: object; go: () => void }[] = [];
  constructor(readonly slots = planSlots()) {}

  /** Runs `go` now if a slot is free, else when one frees up (once per `who` while waiting). */
  request(who: object, go: () => void) {
    if (this.holders.has(who) || this.waiting.some((w) => w.who === who)) return;
    if (this.holders.size < this.slots) {
      this.holders.add(who);
      go();
    } else {
      this.waiting.push({ who, go });
    }
  }

  /** Gives back `who`'s slot (or its place in the line). */
  release(who: object) {
    this.waiting = this.waiting.filter((w) => w.who !== who);
    if (!this.holders.delete(who)) return;
    const next = this.waiting.shift();
    if (next) {
      this.holders.add(next.who);
      next.go();
    }
  }

  /** Widgets planning now and waiting to. */
  get load(): { planning: number; waiting: number } {
    return { planning: this.holders.size, waiting: this.waiting.length };
  }
}

/** The page's gate, shared by every widget on it. */
export const planGate = new PlanGate();
