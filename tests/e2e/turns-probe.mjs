// A probe, not a test: the five 90° turns of playground.mjs section 2b on
// their own (about a minute after ./scripts/build-web.sh), with the sampled
// path, frame indices and queue length written to target/e2e/turns.json.
// Run: node tests/e2e/turns-probe.mjs
import { writeFile, mkdir } from 'node:fs/promises';
import { join } from 'node:path';
import { repo, serve, launch, waitReady, waitTieredUp } from './harness.mjs';
import { turnLatency } from './latency.mjs';

const { server, base } = await serve(join(repo, 'web', 'dist'));
const ctx = await launch();
const page = await ctx.newPage();
await page.goto(`${base}/index.html?seed=1&quality=low`);
await waitReady(page);
// As the e2e: let V8 tier the module up first.
await waitTieredUp(page);
await page.keyboard.down('ArrowUp');
await page.waitForTimeout(3000);
await page.keyboard.up('ArrowUp');
const r = await turnLatency(page);
const { samples, changes, released, ...figures } = r;
console.log(JSON.stringify(figures));
await mkdir(join(repo, 'target', 'e2e'), { recursive: true });
await writeFile(join(repo, 'target', 'e2e', 'turns.json'), JSON.stringify({ samples, changes, released }));
await ctx.browser().close();
server.close();
