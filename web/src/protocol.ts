// Messages between the page and the inference worker.
import type { WeightFiles } from './shared';
import type { BackendChoice } from './backend';

/** Where each field sits in a packed frame (crates/smg-wasm/src/session.rs FRAME_LAYOUT). */
export interface FrameLayout {
  stride: number;
  index: number;
  origin: number;
  joints: number;
  rotations: number;
  ball: number;
  ballRotation: number;
  ballVelocity: number;
  contacts: number;
  ballControlled: number;
  skill: number;
}

/** What the page and the wasm module agree on, from `Playground.contract()`:
 *  the frame layout, each joint's parent (−1: the root) and the skill names by index. */
export interface Contract {
  frameLayout: FrameLayout;
  parents: number[];
  skills: string[];
}

/** Frames from the packed Float64Array the worker transfers, read through the module's layout. */
export function unpackFrames(a: Float64Array, c: Contract): Frame[] {
  const l = c.frameLayout;
  const joints = c.parents.length;
  const out: Frame[] = [];
  for (let o = 0; o + l.stride <= a.length; o += l.stride) {
    const s = (k: number, n: number) => Array.from(a.subarray(o + k, o + k + n));
    out.push({
      index: a[o + l.index], origin: [a[o + l.origin], a[o + l.origin + 1]],
      joints: s(l.joints, joints * 3), rotations: s(l.rotations, joints * 4),
      ball: s(l.ball, 3) as [number, number, number],
      ballRotation: s(l.ballRotation, 4) as [number, number, number, number],
      ballVelocity: s(l.ballVelocity, 3) as [number, number, number],
      contacts: a[o + l.contacts], ballControlled: a[o + l.ballControlled] > 0.5,
      skill: c.skills[a[o + l.skill]] ?? 'dribble',
    });
  }
  return out;
}

/** One frame from the Rust side (see crates/smg-wasm/src/session.rs FrameOut). */
export interface Frame {
  index: number;
  joints: number[]; // 24 × xyz, play coordinates
  rotations: number[]; // 24 × xyzw, global
  ball: [number, number, number];
  ballRotation: [number, number, number, number];
  ballVelocity: [number, number, number];
  contacts: number;
  origin: [number, number];
  skill: string;
  ballControlled: boolean;
}

export interface Stats {
  backend: string;
  counters: { frames: number; requested: number; accepted: number; rejected: number; starved: number; ballReturns: number; recentred: number; lastRejection?: string | null; shots: number; goals: number; woodwork: number; lastShotMps: number; steeredFrames?: number; ballJumps?: number; lastBallJump?: string | null };
  lastPlan?: { uploadMs: number; totalMs: number; tgmMs: number; hfteMs: number; mdmStepsMs: number[]; guided: boolean[]; readMs: number } | null;
  medianPlanMs: number;
  replanEvery: number;
  speed: number;
  skill: string;
  engine?: string;
  /** Denoising steps per replan now (they adapt to the machine). */
  steps?: number;
  /** Input changes that replaced frames generated but not yet shown. */
  splices?: number;
  /** Frames those replaced. */
  replacedFrames?: number;
  /** Times the session moved to another device (a lost WebGPU device). */
  backendSwitches?: number;
  /** Replans stopped part-way by an input that made them stale. */
  interruptedPlans?: number;
}

/** Where the start-up time went in the worker, ms from the init message.
 *  (The page fetches the weights and compiles the module once for all its
 *  widgets before it sends the init message: web/src/shared.ts.) */
export interface Startup {
  /** When the worker script started (epoch ms). */
  bootAt: number;
  /** When the worker took the init message (epoch ms). */
  initAt: number;
  /** Until the compiled wasm module was instantiated. */
  wasmMs: number;
  /** Building the session (SHA-256 check, parsing, packing the weights), with the warm-up. */
  createMs: number;
  /** The thrown-away first replan on WebGPU (0 on the CPU). */
  warmUpMs: number;
}

export type ToWorker =
  /** `module`: the page's compiled wasm; `weights`: both files and their manifests' SHA-256. */
  /** `module`: the build `choice` needs (the threaded one when `choice.threads`). */
  | { type: 'init'; module: WebAssembly.Module; weights: WeightFiles; choice: BackendChoice; options: Record<string, unknown> }
  /** `shown`: the index of the frame on screen; frames generated beyond
   *  it and a replan's margin are replaced (a 'frames' reply restarts there). */
  /** `shown`: the frame on screen when sent; `sentAt`: when (ms since the epoch, performance.timeOrigin + now). */
  | { type: 'input'; direction: string; skill: string; shown: number; sentAt: number }
  | { type: 'need'; count: number }
  | { type: 'bvh'; seconds: number }
  /** Times `reps` replans from the current state (nothing played changes): the reply is a 'bench'. */
  | { type: 'bench'; reps: number; guided: boolean }
  /** A test hook: destroys the worker's WebGPU devices, as a GPU reset would. */
  | { type: 'loseDevice' };

export type FromWorker =
  | { type: 'booted' }
  /** `contract`: the module's frame layout, skeleton and skill names. */
  | { type: 'ready'; backend: string; note: string; startup: Startup; contract: Contract }
  /** `packed`: the frames, laid out as the contract says (its buffer is transferred, not copied);
   *  `wasmBytes`: the worker's wasm linear memory, bytes. */
  | { type: 'frames'; packed: Float64Array; stats: Stats; workerMs: number; wasmBytes: number }
  | { type: 'bvh'; text: string }
  /** `report`: `session::BenchReport` (median, p90, per step, ms). */
  | { type: 'bench'; report: Record<string, unknown> }
  /** Something the page should say, play going on (a lost device and the switch to the CPU). */
  | { type: 'notice'; message: string }
  | { type: 'error'; message: string };

export const SKILLS = ['dribble', 'trick', 'shoot', 'stand', 'celebrate', 'move'] as const;
export type Skill = (typeof SKILLS)[number];
