// Dynamic resolution: keeps the render loop's frames short on slow renderers
// (software WebGL on a machine without a GPU, where the cost of a frame scales
// with its pixels) by lowering the canvas's resolution, and raises it again
// when frames are fast. On a hardware GPU it stays at full resolution.

/** Options of {@link RenderGovernor}; all times in ms. */
export interface GovernorOptions {
  /** Lowest render scale (fraction of the CSS-pixel resolution). */
  min: number;
  /** Highest render scale. */
  max: number;
  /** A one-second window whose 90th-percentile frame interval is above this lowers the scale. */
  slowMs: number;
  /** Windows in a row below this raise it (3 at first; see `RenderGovernor`). */
  fastMs: number;
}

export const DEFAULT_GOVERNOR: GovernorOptions = { min: 0.3, max: 1, slowMs: 40, fastMs: 24 };

/**
 * Chooses the render scale from the intervals between animation frames.
 * Each change reallocates the drawing buffer (tens of ms with software WebGL),
 * so the scale moves in 5 % steps, and every step down doubles the fast
 * windows needed before the next step up (3, 6, 12, … up to 60): a machine
 * that cannot hold a resolution stops trying it every few seconds.
 */
export class RenderGovernor {
  /** The current render scale. */
  scale: number;
  private window: number[] = [];
  private windowStart = -1;
  private fastWindows = 0;
  private fastNeeded = 3;
  /** How many times the scale changed. */
  changes = 0;

  constructor(private options: GovernorOptions = DEFAULT_GOVERNOR) {
    this.scale = options.max;
  }

  /**
   * Feeds the interval before the frame at `now`; returns the new scale when
   * it changes, otherwise null. Intervals over a second (a hidden tab) are ignored.
   */
  frame(now: number, intervalMs: number): number | null {
    if (this.windowStart < 0) this.windowStart = now;
    if (intervalMs < 1000) this.window.push(intervalMs);
    if (now - this.windowStart < 1000 || this.window.length < 8) return null;
    const sorted = this.window.sort((a, b) => a - b);
    const p90 = sorted[Math.min(sorted.length - 1, Math.floor(sorted.length * 0.9))];
    this.window = [];
    this.windowStart = now;
    const { min, max, slowMs, fastMs } = this.options;
    let next = this.scale;
    if (p90 > slowMs) {
      // Slow: step down at once, more when far off.
      next = Math.max(min, round5(this.scale * (p90 > 2 * slowMs ? 0.7 : 0.85)));
      this.fastWindows = 0;
      if (next < this.scale) this.fastNeeded = Math.min(60, this.fastNeeded * 2);
    } else if (p90 < fastMs) {
      if (++this.fastWindows >= this.fastNeeded) {
        next = Math.min(max, round5(this.scale * 1.1 + 0.025));
        this.fastWindows = 0;
      }
    } else {
      this.fastWindows = 0;
    }
    if (Math.abs(next - this.scale) < 1e-3) return null;
    this.scale = next;
    this.changes++;
    return next;
  }
}

/** Rounds down to a multiple of 0.05. */
function round5(x: number): number {
  return Math.floor(x * 20 + 1e-6) / 20;
}
