// The project's replan in a Web Worker (as the page runs it), for bench.js:
// ?pkg=… chooses the build; `threads` > 1 starts the threaded build's pool.
// Messages: { init: { pkg, threads } } → { ready, engine }; { replan } → { ms }.
let pg = null;
self.onmessage = async (e) => {
  try {
    if (e.data.init) {
      const { pkg, threads } = e.data.init;
      const glue = await import(pkg);
      await glue.default();
      if (threads > 1) await glue.initThreadPool(threads);
      const get = async (n) => new Uint8Array(await (await fetch(`/weights/${n}`)).arrayBuffer());
      pg = await glue.Playground.create(await get('tgm.safetensors'), await get('mdm.safetensors'), 'cpu', { seed: 1 });
      pg.setInput('right', 'dribble');
      await pg.advance(20);
      self.postMessage({ ready: true, engine: JSON.parse(pg.stats()).engine });
    } else if (e.data.replan) {
      self.postMessage({ ms: await pg.warmUp() });
    }
  } catch (err) {
    self.postMessage({ error: String((err && err.stack) || err) });
  }
};
