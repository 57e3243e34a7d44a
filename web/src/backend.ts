// Which backend and which build of the module a page runs, decided once per
// page before the module is compiled: WebGPU on a hardware adapter, else the
// CPU backend, on two threads where the page is cross-origin isolated and the
// threaded build exists (scripts/build-web.sh), on one thread otherwise.
import threadsBuild from '../../pkg/threads/build.json';

/** The page's choice: the backend, whether the threaded CPU build runs it, and why. */
export interface BackendChoice {
  backend: 'cpu' | 'webgpu';
  threads: boolean;
  note: string;
}

/** The device: 'auto' is WebGPU on a hardware adapter; the CPU backend when there is none or it is a software fallback. */
async function chooseDevice(wanted: 'auto' | 'cpu' | 'webgpu'): Promise<{ backend: 'cpu' | 'webgpu'; note: string }> {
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


/** Whether SharedArrayBuffer threads can run here (cross-origin isolated, with a threaded build). */
export function threadsPossible(): { ok: boolean; why: string } {
  if (!(threadsBuild as { available: boolean }).available) return { ok: false, why: 'this site was built without the threaded module' };
  if (!self.crossOriginIsolated) return { ok: false, why: 'the page is not cross-origin isolated (serve it with Cross-Origin-Opener-Policy: same-origin and Cross-Origin-Embedder-Policy: require-corp for two)' };
  return { ok: true, why: '' };
}

const choices = new Map<string, Promise<BackendChoice>>();

/** The backend for `wanted`, asked once per page (every widget with the same wish shares it). */
export function chooseBackend(wanted: 'auto' | 'cpu' | 'webgpu'): Promise<BackendChoice> {
  let c = choices.get(wanted);
  if (!c) {
    c = chooseDevice(wanted).then(({ backend, note }) => {
      if (backend !== 'cpu') return { backend, threads: false, note };
      const t = threadsPossible();
      return { backend, threads: t.ok, note: t.ok ? `${note}; two threads` : `${note}; one thread: ${t.why}` };
    });
    choices.set(wanted, c);
    c.catch(() => choices.delete(wanted));
  }
  return c;
}
