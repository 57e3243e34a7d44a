// The follow camera: it stays behind the player's direction of travel,
// turning with a damped spring (no jolt when the player turns), steps aside
// while the user orbits it by hand and eases back to following after a few
// idle seconds. Two presets: close and wide. Pure arithmetic (no three.js),
// so it is unit-tested in node (web/test/camera.test.mjs).

/** How far behind and how high the camera sits, m. */
export interface CameraPreset {
  distanceM: number;
  heightM: number;
  /** Height of the point it looks at, m. */
  lookHeightM: number;
}

export const CAMERA_PRESETS = {
  close: { distanceM: 5.5, heightM: 2.4, lookHeightM: 1.0 },
  wide: { distanceM: 12, heightM: 5.5, lookHeightM: 0.8 },
} as const satisfies Record<string, CameraPreset>;

export type CameraPresetName = keyof typeof CAMERA_PRESETS;

/** Tuning of the follow behaviour. */
export interface FollowOptions {
  /** Below this ground speed (m/s) the camera keeps its heading. */
  minTravelMps: number;
  /** Time constant of the travel-direction estimate, s (smooths the body's sway). */
  travelSmoothingS: number;
  /** Spring stiffness (1/s²) and damping (1/s) of the heading. */
  stiffness: number;
  damping: number;
  /** Fastest heading change, rad/s. */
  maxTurnRadps: number;
  /** Idle seconds after a manual orbit before following resumes. */
  manualHoldS: number;
  /** Time constant of the return to the preset's distance and height, s. */
  returnS: number;
  /** Time constant of the look-at point following the pelvis, s. */
  targetSmoothingS: number;
}

export const DEFAULT_FOLLOW: FollowOptions = {
  minTravelMps: 0.8,
  travelSmoothingS: 0.35,
  stiffness: 6,
  damping: 4.9,
  maxTurnRadps: 1.6,
  manualHoldS: 4,
  returnS: 0.6,
  targetSmoothingS: 0.12,
};

/** A camera pose: where it is and what it looks at (world, m). */
export interface CameraPose {
  position: [number, number, number];
  target: [number, number, number];
}

/** Wraps an angle to (−π, π]. */
export function wrapAngle(a: number): number {
  const t = Math.PI * 2;
  let r = ((a + Math.PI) % t + t) % t - Math.PI;
  if (r <= -Math.PI) r += t;
  return r;
}

/** The ground heading (rad) of a direction (x, z): 0 is +Z, π/2 is +X. */
export function headingOf(x: number, z: number): number {
  return Math.atan2(x, z);
}

export class FollowCamera {
  /** Where the camera looks along the ground (rad, `headingOf`); it sits behind that. */
  heading: number;
  private headingRate = 0;
  private distanceM: number;
  private heightM: number;
  private travel: [number, number] = [0, 0];
  private lastRoot?: [number, number];
  private target?: [number, number, number];
  /** Seconds since the last manual orbit ended; Infinity when following. */
  private sinceManualS = Infinity;
  private manual = false;

  constructor(
    public preset: CameraPresetName = 'close',
    private opts: FollowOptions = DEFAULT_FOLLOW,
    initialHeading = Math.PI,
  ) {
    this.heading = initialHeading;
    this.distanceM = CAMERA_PRESETS[preset].distanceM;
    this.heightM = CAMERA_PRESETS[preset].heightM;
  }

  /** Whether the user is orbiting, or has been in the last `manualHoldS`. */
  get manualActive(): boolean {
    return this.manual || this.sinceManualS < this.opts.manualHoldS;
  }

  setPreset(p: CameraPresetName) {
    this.preset = p;
  }

  /** A manual orbit (drag or wheel) started. */
  beginManual() {
    this.manual = true;
  }

  /** A manual orbit ended: following resumes after the hold, from wherever the camera then is. */
  endManual() {
    this.manual = false;
    this.sinceManualS = 0;
  }

  /** Takes the heading, distance and height of a pose set by hand. */
  adopt(pose: CameraPose) {
    const dx = pose.target[0] - pose.position[0];
    const dz = pose.target[2] - pose.position[2];
    this.heading = headingOf(dx, dz);
    this.headingRate = 0;
    this.distanceM = Math.max(0.5, Math.hypot(dx, dz));
    this.heightM = pose.position[1];
  }

  /**
   * Advances `dtS` with the player's root at (x, z) (world, m) and returns
   * the camera pose. While a manual orbit holds, only `target` follows the
   * player (the caller translates the camera with it); `actual` is where
   * the camera is now, taken over when following resumes.
   */
  update(dtS: number, rootX: number, rootZ: number, actual?: CameraPose): CameraPose {
    const o = this.opts;
    const p = CAMERA_PRESETS[this.preset];
    if (this.lastRoot && dtS > 0) {
      const vx = (rootX - this.lastRoot[0]) / dtS, vz = (rootZ - this.lastRoot[1]) / dtS;
      // A jump (a restart, a recentring) is not travel.
      if (Math.hypot(vx, vz) < 15) {
        const a = 1 - Math.exp(-dtS / o.travelSmoothingS);
        this.travel = [this.travel[0] + a * (vx - this.travel[0]), this.travel[1] + a * (vz - this.travel[1])];
      }
    }
    this.lastRoot = [rootX, rootZ];
    const c = this.target ? 1 - Math.exp(-dtS / o.targetSmoothingS) : 1;
    const t = this.target ?? [rootX, p.lookHeightM, rootZ];
    this.target = [t[0] + c * (rootX - t[0]), t[1] + c * (p.lookHeightM - t[1]), t[2] + c * (rootZ - t[2])];
    const wasHolding = this.manualActive;
    if (!this.manual) this.sinceManualS += dtS;
    if (this.manualActive) return this.pose();
    if (wasHolding && actual) this.adopt(actual);
    this.sinceManualS = Infinity;
    const speed = Math.hypot(this.travel[0], this.travel[1]);
    const err = speed >= o.minTravelMps ? wrapAngle(headingOf(this.travel[0], this.travel[1]) - this.heading) : 0;
    // A damped spring on the heading: its rate changes smoothly, never in a step.
    this.headingRate += (o.stiffness * err - o.damping * this.headingRate) * dtS;
    this.headingRate = Math.max(-o.maxTurnRadps, Math.min(o.maxTurnRadps, this.headingRate));
    this.heading = wrapAngle(this.heading + this.headingRate * dtS);
    const b = 1 - Math.exp(-dtS / o.returnS);
    this.distanceM += b * (p.distanceM - this.distanceM);
    this.heightM += b * (p.heightM - this.heightM);
    return this.pose();
  }

  /** The pose for the current heading, distance and height. */
  pose(): CameraPose {
    const [tx, ty, tz] = this.target ?? [0, CAMERA_PRESETS[this.preset].lookHeightM, 0];
    const fx = Math.sin(this.heading), fz = Math.cos(this.heading);
    return { position: [tx - fx * this.distanceM, this.heightM, tz - fz * this.distanceM], target: [tx, ty, tz] };
  }
}

/**
 * Camera-relative arrows: the held keys (screen up/down/left/right) turned
 * into a world direction name ("up" is world −Z, "right" +X: see
 * crates/smg-runtime/src/input.rs) for a camera looking along `heading`,
 * rounded to the eight directions the runtime takes.
 */
export function worldDirection(up: boolean, down: boolean, left: boolean, right: boolean, heading: number): string {
  const sy = (up ? 1 : 0) - (down ? 1 : 0);
  const sx = (right ? 1 : 0) - (left ? 1 : 0);
  if (!sx && !sy) return '';
  // Forward on screen is the camera's heading; right is 90° clockwise from above.
  const fx = Math.sin(heading), fz = Math.cos(heading);
  const rx = -fz, rz = fx;
  const wx = sy * fx + sx * rx, wz = sy * fz + sx * rz;
  const a = Math.round(headingOf(wx, wz) / (Math.PI / 4));
  const names = ['down', 'down-right', 'right', 'up-right', 'up', 'up-left', 'left', 'down-left'];
  return names[((a % 8) + 8) % 8];
}
