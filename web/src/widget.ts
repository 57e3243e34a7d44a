// <smg-playground>: the playground as a custom element (shadow DOM).
// Attributes: skill, autoplay, height, controls (on/off), backend
// (auto/cpu/webgpu), weights (base URL), seed, steps, skill-guidance (the
// classifier-free skill guidance scale, 1 = off, default 2.5), view (body/skeleton),
// camera (close/wide), global-keys, touch (auto/on/off: the virtual stick
// and buttons; auto shows them on touch screens and at the first touch).
import { PlayScene } from './scene';
import { Controls } from './input';
import { TOUCH_STYLE, TouchControls, isTouchScreen } from './touch';
import { RenderGovernor } from './render-governor';
import { SKILLS, unpackFrames, type Contract, type Frame, type FromWorker, type Skill, type Startup, type Stats, type ToWorker } from './protocol';
import { planGate, sharedModule, sharedWeights } from './shared';
import { chooseBackend } from './backend';
import { PageTelemetry } from './telemetry';

const STYLE = `
:host { display: block; position: relative; height: 480px; background: #0e1a12; color: #f2f2f2; font: 13px system-ui, sans-serif; outline: none; }
.view { position: absolute; inset: 0; }
.hud { position: absolute; left: 8px; top: 8px; background: rgba(0,0,0,0.55); padding: 6px 9px; border-radius: 6px; line-height: 1.45; pointer-events: none; white-space: pre; font-variant-numeric: tabular-nums; }
.bar { position: absolute; right: 8px; top: 8px; display: flex; gap: 6px; }
button { background: rgba(0,0,0,0.6); color: #fff; border: 1px solid #777; border-radius: 5px; padding: 4px 8px; cursor: pointer; font: inherit; }
.help { position: absolute; inset: 12% 15%; background: rgba(0,0,0,0.85); border-radius: 10px; padding: 16px 22px; line-height: 1.7; display: none; }
.help.show { display: block; }
.status { position: absolute; inset: 0; display: flex; align-items: center; justify-content: center; text-align: center; padding: 24px; background: rgba(8,16,10,0.92); font-size: 15px; }
.status.hidden { display: none; }
.status.error { color: #ffb3b3; }
.note { position: absolute; left: 8px; bottom: 8px; background: rgba(0,0,0,0.55); padding: 4px 8px; border-radius: 5px; font-size: 12px; }
kbd { border: 1px solid #aaa; border-radius: 3px; padding: 0 4px; }
.note.top { bottom: auto; top: 64px; right: 8px; }
${TOUCH_STYLE}`;

const HELP = `<b>SMGDiff playground</b><br>
<kbd>←</kbd><kbd>↑</kbd><kbd>→</kbd><kbd>↓</kbd> move, relative to the camera (hold longer = faster, up to a sprint) ·
<kbd>1</kbd> dribble <kbd>2</kbd> trick <kbd>3</kbd> shoot <kbd>4</kbd> stand <kbd>5</kbd> celebrate <kbd>6</kbd> move without the ball ·
<kbd>Space</kbd> or <kbd>S</kbd> shoot now · <kbd>E</kbd> engine figures · <kbd>K</kbd> skeleton view · <kbd>C</kbd> close or wide camera · <kbd>H</kbd> or <kbd>?</kbd> this help · drag to orbit, wheel to zoom (the camera follows again a few seconds later) · a gamepad works too (stick + A); on a touch screen, the stick bottom left and the shoot and skill buttons bottom right.<br>
Goals stand at both ends of the pitch (105 m apart); a goal or a lost ball brings a new ball to the feet.<br>
Every frame is generated live: a trajectory diffusion model and a motion diffusion model with contact guidance (8 denoising steps, respaced to 4 or 2 when the machine is slow), in Rust compiled to WebAssembly.`;

function download(blob: Blob, name: string) {
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

export class SmgPlayground extends HTMLElement {
  static observedAttributes = ['skill', 'height', 'controls'];
  private root: ShadowRoot;
  private scene?: PlayScene;
  private worker?: Worker;
  private controls?: Controls;
  private touch?: TouchControls;
  /** The last input sent to the worker ("direction/skill"). */
  private lastInput = '';
  private queue: Frame[] = [];
  /** Queued frames dropped because an input change replaced them. */
  private replacedInPage = 0;
  private pending = false;
  private last?: Frame;
  private stats?: Stats;
  private ready = false;
  /** The wasm module's frame layout, skeleton and skill names (from the ready message). */
  private contract?: Contract;
  private raf = 0;
  /** Frame intervals, draws, loop work and stalls (web/src/telemetry.ts). */
  private telemetry = new PageTelemetry();
  private governor = new RenderGovernor();
  private shown?: Frame;
  private hudAt = 0;
  private sceneMs = 0;
  private startedAt = performance.now();
  private firstFrameMs = 0;
  private startup: Startup | null = null;
  private readyMs = 0;
  /** When the shared module and weights were there (ms from the start). */
  private loadMs = 0;
  private sceneTimer = 0;
  private firstBatchMs = 0;
  private errors: string[] = [];
  /** Parameters that were not understood and the fallback taken (shown in the note). */
  private warnings: string[] = [];
  /** The worker's note at start-up (the backend it chose and why). */
  private readyNote = '';
  /** Whether the HUD shows the engine figures (key E, or the help panel's button). */
  private showEngine = false;
  private workerMs = 0;
  /** The worker's wasm linear memory, bytes (from its last batch). */
  private wasmBytes = 0;
  private autoplayT = 0;
  private autoplayDirection?: string;
  private playClock = 0;
  private hud!: HTMLDivElement;
  private status!: HTMLDivElement;
  private note!: HTMLDivElement;
  private help!: HTMLDivElement;
  private onWindowKey = (e: KeyboardEvent) => this.onKey(e, e.type === 'keydown');
  private intersection?: IntersectionObserver;
  /** Whether any of the element is in the viewport. */
  private onScreen = true;
  /** Animation frames skipped while off screen or hidden. */
  private pausedFrames = 0;
  /** Times the widget paused (off screen or hidden) and resumed. */
  private pauses = 0;
  private wasActive = true;

  constructor() {
    super();
    this.root = this.attachShadow({ mode: 'open' });
  }

  connectedCallback() {
    this.style.height = this.getAttribute('height') ?? '';
    // A constructed stylesheet, not a <style> element: pages with a strict
    // Content-Security-Policy (no 'unsafe-inline' styles) allow it.
    if ('adoptedStyleSheets' in this.root && typeof CSSStyleSheet !== 'undefined' && 'replaceSync' in CSSStyleSheet.prototype) {
      const sheet = new CSSStyleSheet();
      sheet.replaceSync(STYLE);
      this.root.adoptedStyleSheets = [sheet];
    }
    const fallbackStyle = this.root.adoptedStyleSheets?.length ? '' : `<style>${STYLE}</style>`;
    this.root.innerHTML = `${fallbackStyle}<div class="view"></div><div class="hud"></div>
      <div class="bar"><button class="png" title="Download this frame as a PNG at full resolution">PNG</button><button class="bvh" title="Download the last 10 s as BVH">BVH</button><button class="helpbtn">?</button></div>
      <div class="help">${HELP}</div><div class="note"></div><div class="status">Loading the playground…</div>`;
    this.hud = this.root.querySelector('.hud')!;
    this.status = this.root.querySelector('.status')!;
    this.note = this.root.querySelector('.note')!;
    this.help = this.root.querySelector('.help')!;
    // The worker first; the scene (shaders, shadow maps: heavy with software
    // WebGL) once the worker runs, so the wasm compiles and the weights
    // download while the scene is being set up.
    this.startWorker();
    this.sceneTimer = window.setTimeout(() => this.createScene(), 1500);
    const skill = (SKILLS as readonly string[]).includes(this.getAttribute('skill') ?? '') ? (this.getAttribute('skill') as Skill) : 'dribble';
    this.controls = new Controls(skill);
    this.controls.onChange = () => { this.sendInput(); this.touch?.refresh(); };
    this.controls.cameraHeading = () => this.scene?.cameraHeading ?? Math.PI;
    this.root.querySelector('.helpbtn')!.addEventListener('click', () => this.help.classList.toggle('show'));
    this.root.querySelector('.bvh')!.addEventListener('click', () => this.post({ type: 'bvh', seconds: 10 }));
    this.root.querySelector('.png')!.addEventListener('click', () => void this.snapshot().then((b) => download(b, 'smgdiff-playground.png')).catch((e) => console.warn(e)));
    if (this.controlsOn()) this.setUpTouch();
    if (this.controlsOn()) {
      this.tabIndex = 0;
      if (this.hasAttribute('global-keys')) {
        window.addEventListener('keydown', this.onWindowKey);
        window.addEventListener('keyup', this.onWindowKey);
      } else {
        this.addEventListener('keydown', (e) => this.onKey(e, true));
        this.addEventListener('keyup', (e) => this.onKey(e, false));
        this.addEventListener('blur', () => this.controls?.releaseAll());
      }
    }
    new ResizeObserver(() => this.scene?.resize()).observe(this);
    // Off screen (scrolled away on a docs page) or in a background tab, the
    // widget neither plans nor draws; it resumes where it was.
    this.intersection = new IntersectionObserver((entries) => {
      for (const e of entries) this.onScreen = e.isIntersecting;
    });
    this.intersection.observe(this);
    // The first frames are asked for with the init message (startWorker).
    this.pending = true;
    this.raf = requestAnimationFrame((t) => this.loop(t));
  }

  disconnectedCallback() {
    cancelAnimationFrame(this.raf);
    planGate.release(this);
    this.intersection?.disconnect();
    window.clearTimeout(this.sceneTimer);
    this.worker?.terminate();
    this.scene?.dispose();
    window.removeEventListener('keydown', this.onWindowKey);
    window.removeEventListener('keyup', this.onWindowKey);
  }

  attributeChangedCallback(name: string, _old: string | null, value: string | null) {
    if (name === 'height') this.style.height = value ?? '';
    if (name === 'skill' && value && this.controls && (SKILLS as readonly string[]).includes(value)) this.controls.setSkill(value as Skill);
  }

  private controlsOn() { return (this.getAttribute('controls') ?? 'on') !== 'off'; }

  /** The touch stick and buttons: shown with touch="on", or with "auto" (the
   *  default) on a touch screen or from the first touch on the widget. */
  private setUpTouch() {
    const mode = this.getAttribute('touch') ?? 'auto';
    if (mode === 'off' || !this.controls) return;
    if (!['auto', 'on'].includes(mode)) this.warnings.push(`unknown touch "${mode}" (auto, on or off): using auto`);
    this.touch = new TouchControls(this.root, this.controls, SKILLS);
    this.showTouch(mode === 'on' || isTouchScreen());
    this.addEventListener('pointerdown', (e) => { if (e.pointerType === 'touch') this.showTouch(true); });
  }

  /** Shows the touch layer; the note moves to the top, out of the thumbs' way. */
  private showTouch(on: boolean) {
    this.touch?.show(on);
    this.note.classList.toggle('top', on);
  }

  private post(m: ToWorker) { this.worker?.postMessage(m); }

  private createScene() {
    window.clearTimeout(this.sceneTimer);
    if (this.scene || this.errors.length) return;
    const view = this.root.querySelector('.view') as HTMLDivElement;
    try {
      const quality = this.getAttribute('quality') ?? new URLSearchParams(location.search).get('quality') ?? 'high';
      const s0 = performance.now();
      this.scene = new PlayScene(view, quality === 'low');
      if (this.contract) this.scene.setSkeleton(this.contract.parents);
      if (this.getAttribute('view') === 'skeleton') this.scene.setView('skeleton');
      if (this.getAttribute('camera') === 'wide') this.scene.setCameraPreset('wide');
      this.scene.resize();
      this.sceneMs = performance.now() - s0;
    } catch (e) {
      this.worker?.terminate();
      this.fail(`WebGL is not available for rendering: ${e instanceof Error ? e.message : e}`);
    }
  }

  private startWorker() {
    const worker = new Worker(new URL('./worker.ts', import.meta.url), { type: 'module' });
    this.worker = worker;
    worker.onerror = (e) => this.fail(`the inference worker failed to start: ${e.message || 'unknown error'}`);
    worker.onmessage = (e: MessageEvent<FromWorker>) => this.onMessage(e.data);
    const params = new URLSearchParams(location.search);
    const base = this.getAttribute('weights') ?? params.get('weights') ?? new URL('./weights', document.baseURI).href.replace(/\/$/, '');
    const wantedBackend = this.getAttribute('backend') ?? params.get('backend') ?? 'auto';
    const backend = (['auto', 'cpu', 'webgpu'].includes(wantedBackend) ? wantedBackend : 'auto') as 'auto' | 'cpu' | 'webgpu';
    if (backend !== wantedBackend) this.warnings.push(`unknown backend "${wantedBackend}" (auto, cpu or webgpu): using auto`);
    const seed = this.integerParam('seed', params, 0) ?? 0;
    const steps = this.integerParam('steps', params, 1);
    const skillGuidance = this.numberParam('skill-guidance', params, 0, 8);
    const footLock = this.onOffParam('foot-lock', params);
    // The module and the weights come from the page's shared cache: fetched
    // and compiled once however many widgets the page has.
    const progress = (file: string, loaded: number, total: number) => {
      if (!this.ready && !this.errors.length) this.status.textContent = `Loading ${file}: ${(loaded / 1e6).toFixed(1)}${total ? ` / ${(total / 1e6).toFixed(1)}` : ''} MB`;
    };
    // The backend decides which build to compile (the threaded CPU one where it can run).
    const module = chooseBackend(backend).then((choice) => sharedModule(choice.threads).then((m) => ({ choice, module: m })));
    Promise.all([module, sharedWeights(base, progress)])
      .then(([{ choice, module }, weights]) => {
        this.loadMs = performance.now() - this.startedAt;
        this.post({ type: 'init', module, weights, choice, options: { seed, adaptiveReplan: true, adaptiveSteps: true, steps, skillGuidance, ...(footLock === undefined ? {} : { footLock }) } });
        // The first frames: the worker plans them right after the session exists.
        this.post({ type: 'need', count: 10 });
      })
      .catch((e) => this.fail(e instanceof Error ? e.message : String(e)));
  }

  /** An integer attribute or URL parameter ≥ `min`; anything else is
   *  ignored with a warning in the note (the default applies). */
  private integerParam(name: string, params: URLSearchParams, min: number): number | undefined {
    const raw = this.getAttribute(name) ?? params.get(name);
    if (raw === null || raw === '') return undefined;
    const v = Number(raw);
    if (Number.isInteger(v) && v >= min) return v;
    this.warnings.push(`${name} "${raw}" is not a whole number ≥ ${min}: using the default`);
    return undefined;
  }

  /** An on/off attribute or URL parameter; undefined (the default) when absent or not understood. */
  private onOffParam(name: string, params: URLSearchParams): boolean | undefined {
    const raw = this.getAttribute(name) ?? params.get(name);
    if (raw === null || raw === '') return undefined;
    if (raw === 'on') return true;
    if (raw === 'off') return false;
    this.warnings.push(`${name} "${raw}" is not on or off: using the default`);
    return undefined;
  }

  private numberParam(name: string, params: URLSearchParams, min: number, max: number): number | undefined {
    const raw = this.getAttribute(name) ?? params.get(name);
    if (raw === null || raw === '') return undefined;
    const v = Number(raw);
    if (Number.isFinite(v) && v >= min && v <= max) return v;
    this.warnings.push(`${name} "${raw}" is not a number from ${min} to ${max}: using the default`);
    return undefined;
  }

  private onMessage(m: FromWorker) {
    switch (m.type) {
      case 'booted':
        this.createScene();
        break;
      case 'ready':
        this.ready = true;
        this.contract = m.contract;
        this.scene?.setSkeleton(m.contract.parents);
        this.startup = m.startup;
        this.readyMs = performance.now() - this.startedAt;
        this.readyNote = m.note;
        this.note.textContent = [m.note, ...this.warnings].join(' · ');
        this.status.textContent = 'Generating the first frames…';
        this.sendInput();
        this.request();
        break;
      case 'frames':
        this.pending = false;
        planGate.release(this);
        this.workerMs = m.workerMs;
        this.wasmBytes = m.wasmBytes;
        this.enqueue(this.contract ? unpackFrames(m.packed, this.contract) : []);
        this.stats = m.stats;
        this.controls?.noteShots(m.stats.counters.shots);
        if (!this.firstFrameMs) {
          this.firstFrameMs = performance.now() - this.startedAt;
          this.firstBatchMs = m.workerMs;
          this.status.classList.add('hidden');
        }
        break;
      case 'bvh':
        download(new Blob([m.text], { type: 'text/plain' }), 'smgdiff-playground.bvh');
        break;
      case 'bench':
        this.benchWaiting.shift()?.(m.report);
        break;
      case 'notice':
        this.warnings.push(m.message);
        this.note.textContent = [this.readyNote, ...this.warnings].join(' · ');
        break;
      case 'error':
        this.fail(m.message);
        break;
    }
  }

  private fail(message: string) {
    planGate.release(this);
    this.errors.push(message);
    this.status.classList.remove('hidden');
    this.status.classList.add('error');
    this.status.textContent = `The playground could not start: ${message}`;
    this.dispatchEvent(new CustomEvent('smg-error', { detail: message }));
  }

  private onKey(e: KeyboardEvent, down: boolean) {
    if (down && (e.key === 'h' || e.key === 'H' || e.key === '?')) { this.help.classList.toggle('show'); return; }
    if (down && (e.key === 'e' || e.key === 'E')) { this.showEngine = !this.showEngine; this.hudAt = 0; return; }
    if (down && (e.key === 'k' || e.key === 'K')) { this.scene?.setView(this.scene.currentView === 'body' ? 'skeleton' : 'body'); return; }
    if (down && (e.key === 'c' || e.key === 'C')) { this.scene?.setCameraPreset(this.scene.follow.preset === 'close' ? 'wide' : 'close'); return; }
    if (this.controls?.key(e, down)) e.preventDefault();
  }

  private sendInput(direction = this.controls?.direction()) {
    if (!this.ready || !this.controls || direction === undefined) return;
    // Key repeats and gamepad polls repeat the input: only a change splices.
    const input = `${direction}/${this.controls.skill}`;
    if (input === this.lastInput) return;
    this.lastInput = input;
    this.post({ type: 'input', direction, skill: this.controls.skill, shown: this.last?.index ?? 0, sentAt: performance.timeOrigin + performance.now() });
    // The spliced frames are replanned at once, not when the queue next runs low.
    this.request(true);
  }

  /** Frames from the worker: a batch that starts at or before the queue's
   *  end replaces the queued frames from its first index on (an input
   *  change spliced there); frames already shown are dropped. */
  private enqueue(frames: Frame[]) {
    const shown = this.last?.index ?? -1;
    const fresh = frames.filter((f) => f.index > shown);
    if (!fresh.length) return;
    const from = fresh[0].index;
    const keep = this.queue.findIndex((f) => f.index >= from);
    if (keep >= 0) {
      this.replacedInPage += this.queue.length - keep;
      this.queue.length = keep;
    }
    this.queue.push(...fresh);
  }

  /** Frames to keep queued: enough to hide the next replan (measured), at
   *  least 6, at most 20 — deeper only delays nothing now that input
   *  changes splice, but starves less on a slow machine. */
  private queueTarget(): number {
    const ms = this.stats?.medianPlanMs ?? 0;
    return Math.max(6, Math.min(20, Math.ceil((1.5 * ms) / (1000 / 30)) + 3));
  }

  /** Asks the worker for frames when the queue runs low, through the page's
   *  planning gate (widgets on screen together take turns on a small machine). */
  private request(now = false) {
    if (!this.ready || this.pending || (!now && this.queue.length > this.queueTarget())) return;
    this.pending = true;
    planGate.request(this, () => this.post({ type: 'need', count: 10 }));
  }

  private autoplay(dt: number) {
    if (!this.hasAttribute('autoplay') || !this.controls) return;
    this.autoplayT += dt;
    const dirs = ['right', 'up-right', 'up', 'left', 'down', ''];
    const d = dirs[Math.floor(this.autoplayT / 2.5) % dirs.length];
    if (d !== this.autoplayDirection) { this.autoplayDirection = d; this.sendInput(d); }
  }

  /** Whether the widget plays: on screen in a visible tab. */
  private active(): boolean {
    return this.onScreen && document.visibilityState !== 'hidden';
  }

  private loop(t: number) {
    this.raf = requestAnimationFrame((x) => this.loop(x));
    if (!this.active()) {
      // Paused: no plans requested, nothing drawn, no time accumulated.
      if (this.wasActive) this.pauses++;
      this.wasActive = false;
      this.pausedFrames++;
      this.telemetry.pause();
      return;
    }
    if (!this.wasActive) {
      // Resume where it was: the queued frames continue the motion shown.
      this.wasActive = true;
      this.playClock = 0;
      this.sendInput();
    }
    const workStart = performance.now();
    // A long gap (the tab came back, the machine stalled) does not play a
    // backlog of frames at once: at most a tenth of a second catches up.
    const dt = this.telemetry.frame(t);
    this.controls?.tick();
    this.autoplay(dt);
    // Play queued frames at 30 Hz.
    this.playClock += dt;
    while (this.playClock >= 1 / 30 && this.queue.length) {
      this.playClock -= 1 / 30;
      this.last = this.queue.shift();
    }
    // Out of frames (the worker is behind): hold the last one and play on
    // from there, instead of skipping frames to catch up when they arrive.
    this.telemetry.playback(this.firstFrameMs > 0 && this.playClock >= 1 / 30 && !this.queue.length, dt);
    if (!this.queue.length) this.playClock = Math.min(this.playClock, 1 / 30);
    this.request();
    if (this.last && this.scene && this.last !== this.shown) {
      // Frames played since the one drawn before (a display slower than
      // 30 Hz draws every other one): the camera's clock keeps play time.
      const played = this.shown ? Math.min(6, Math.max(1, this.last.index - this.shown.index)) : 1;
      this.scene.show(this.last, played / 30);
      this.shown = this.last;
    }
    if (this.scene && dt > 0) {
      const scale = this.governor.frame(t, dt * 1000);
      if (scale !== null) {
        const c0 = performance.now();
        this.scene.setRenderScale(scale);
        this.telemetry.scaleChangeWork.add(performance.now() - c0);
      }
    }
    // The scene draws only what changed: until the first frames arrive, the
    // empty pitch once, leaving the CPU to the worker (software WebGL would
    // otherwise compete with it).
    if (this.scene) {
      const r0 = performance.now();
      if (this.scene.render()) this.telemetry.drew(t);
      this.telemetry.renderWork.add(performance.now() - r0);
    }
    // The HUD four times a second: a text change every frame costs a paint.
    if (this.stats && this.last && t - this.hudAt > 250) {
      this.hudAt = t;
      const s = this.stats;
      const c = s.counters;
      const player =
        `${this.controls?.skill ?? s.skill}   ${s.speed.toFixed(1)} m/s\n` +
        `shots ${c.shots}   goals ${c.goals}${c.lastShotMps ? `   last shot ${c.lastShotMps.toFixed(0)} m/s` : ''}`;
      const engine = this.showEngine
        ? `\n\nbackend ${s.backend}${s.engine && s.engine !== 'burn' ? ` (${s.engine})` : ''}   replan ${s.medianPlanMs.toFixed(0)} ms, ${s.steps ?? '?'} steps, every ${s.replanEvery} frames\n` +
          `fps ${this.telemetry.fps.toFixed(0)}   resolution ${Math.round(this.governor.scale * 100)} %\n` +
          `plans ${c.accepted} (discarded ${c.rejected})   buffer ${this.queue.length}   splices ${s.splices ?? 0}`
        : '';
      this.hud.textContent = player + engine;
    }
    this.telemetry.loopWork.add(performance.now() - workStart);
  }

  private benchWaiting: ((report: Record<string, unknown>) => void)[] = [];

  /** For tests and tools: times `reps` replans in the worker from the
   *  current state (the session's `benchReplan`; the motion is left alone). */
  benchReplan(reps = 10, guided = true): Promise<Record<string, unknown>> {
    return new Promise((resolve) => {
      this.benchWaiting.push(resolve);
      this.post({ type: 'bench', reps, guided });
    });
  }

  /** State for tests and tools: the last shown frame, figures, errors. */
  debugState() {
    const f = this.last;
    const world = (x: number, z: number) => (f ? [x + f.origin[0], z + f.origin[1]] : [0, 0]);
    return {
      ready: this.ready,
      frames: f?.index ?? -1,
      root: f ? [...world(f.joints[0], f.joints[2]), f.joints[1]] : null,
      ball: f ? [...world(f.ball[0], f.ball[2]), f.ball[1]] : null,
      ballSpeed: f ? Math.hypot(...f.ballVelocity) : 0,
      ballControlled: f?.ballControlled ?? false,
      finite: f ? f.joints.every(Number.isFinite) && f.ball.every(Number.isFinite) : true,
      stats: this.stats ?? null,
      firstFrameMs: this.firstFrameMs,
      startup: this.startup
        ? { ...this.startup, weightsMs: this.loadMs, sceneMs: this.sceneMs, workerBootMs: this.startup.bootAt - performance.timeOrigin - this.startedAt, initMs: this.startup.initAt - performance.timeOrigin - this.startedAt, readyMs: this.readyMs, firstBatchMs: this.firstBatchMs }
        : null,
      ...this.telemetry.report(),
      renderScale: this.governor.scale,
      scaleChanges: this.governor.changes,
      workerMs: this.workerMs,
      wasmBytes: this.wasmBytes,
      queued: this.queue.length,
      replacedInPage: this.replacedInPage,
      pauses: this.pauses,
      pausedFrames: this.pausedFrames,
      active: this.active(),
      errors: [...this.errors],
      warnings: [...this.warnings],
      hud: this.hud?.textContent ?? '',
      view: this.scene?.currentView ?? null,
      webgl: this.scene ? { losses: this.scene.contextLosses, restores: this.scene.contextRestores, lost: this.scene.renderer.getContext().isContextLost() } : null,
      touch: this.touch ? { shown: this.touch.shown, stickMoves: this.touch.stickMoves, presses: this.touch.presses, direction: this.controls?.direction() ?? '', skill: this.controls?.skill ?? null } : null,
      camera: this.scene ? { heading: this.scene.cameraHeading, preset: this.scene.follow.preset, manual: this.scene.follow.manualActive, position: this.scene.camera.position.toArray() } : null,
    };
  }

  /** The current frame as a PNG at full resolution (the dynamic resolution aside). */
  snapshot(scale = 1): Promise<Blob> {
    if (!this.scene) return Promise.reject(new Error('the scene is not ready'));
    return this.scene.snapshot(scale);
  }

  /** Mean ms per draw of the skinned body and of the capsule skeleton, at the current size and resolution (for the e2e's draw-cost figures). */
  measureDraw(rounds?: number, perRound?: number): { bodyMs: number; skeletonMs: number; width: number; height: number } | null {
    if (!this.scene) return null;
    // At full resolution, whatever the dynamic resolution is now.
    this.scene.setRenderScale(1);
    const c = this.scene.renderer.domElement;
    const r = { ...this.scene.measureDraw(rounds, perRound), width: c.width, height: c.height };
    this.scene.setRenderScale(this.governor.scale);
    return r;
  }

  /** A test hook: destroys the worker's WebGPU device, as a GPU reset would (the session moves to the CPU). */
  loseDeviceForTest() {
    this.post({ type: 'loseDevice' });
  }

  /** Clears the frame-gap record (for soak tests). */
  resetGaps() {
    this.telemetry.reset();
  }
}

if (!customElements.get('smg-playground')) customElements.define('smg-playground', SmgPlayground);
