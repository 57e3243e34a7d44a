// Page telemetry: how smoothly the widget plays (animation-frame and draw
// intervals, the work inside the render loop, playback stalls), for the HUD
// and for tests (`debugState()`). It measures; it decides nothing.

/** Count, sum, largest value and how many were over `limit`, of a series of ms. */
export class Tally {
  n = 0;
  sum = 0;
  max = 0;
  over = 0;
  constructor(private limit = Infinity) {}
  add(ms: number) {
    this.n++;
    this.sum += ms;
    this.max = Math.max(this.max, ms);
    if (ms > this.limit) this.over++;
  }
  get mean() {
    return this.sum / Math.max(1, this.n);
  }
}

/** An interval over this many ms counts as a slow frame (or draw). */
export const SLOW_FRAME_MS = 100;

/** The widget's playback figures since the start (or the last `reset`). */
export class PageTelemetry {
  /** Intervals between animation frames. */
  frames = new Tally(SLOW_FRAME_MS);
  /** Intervals between frames actually drawn (not every animation frame draws). */
  draws = new Tally(SLOW_FRAME_MS);
  /** Time spent inside the render-loop callback, and in drawing. */
  loopWork = new Tally();
  renderWork = new Tally();
  /** Time spent changing the render scale. */
  scaleChangeWork = new Tally();
  /** Animation frames per second, smoothed. */
  fps = 0;
  /** Times playback ran out of frames, and for how long in all. */
  stalls = 0;
  stalledMs = 0;
  private lastFrameAt = 0;
  private lastDrawAt = 0;
  private starving = false;

  /** An animation frame at `t` ms; returns the seconds since the previous one, at most 0.1
   *  (a long gap, such as a tab coming back, does not play a backlog at once), 0 for the first. */
  frame(t: number): number {
    const dt = this.lastFrameAt ? Math.min(0.1, (t - this.lastFrameAt) / 1000) : 0;
    if (this.lastFrameAt) {
      this.frames.add(t - this.lastFrameAt);
      this.fps = this.fps * 0.95 + (dt > 0 ? 1 / dt : 0) * 0.05;
    }
    this.lastFrameAt = t;
    return dt;
  }

  /** Playback paused (hidden tab, widget off screen): the next frame starts a new interval. */
  pause() {
    this.lastFrameAt = 0;
  }

  /** A frame drawn at `t` ms. */
  drew(t: number) {
    if (this.lastDrawAt) this.draws.add(t - this.lastDrawAt);
    this.lastDrawAt = t;
  }

  /** Whether playback is out of frames this animation frame, `dt` seconds long. */
  playback(starving: boolean, dt: number) {
    if (starving && !this.starving) this.stalls++;
    if (starving) this.stalledMs += dt * 1000;
    this.starving = starving;
  }

  /** Clears the intervals, work and stalls (for soak tests); fps goes on. */
  reset() {
    this.frames = new Tally(SLOW_FRAME_MS);
    this.draws = new Tally(SLOW_FRAME_MS);
    this.loopWork = new Tally();
    this.renderWork = new Tally();
    this.stalls = 0;
    this.stalledMs = 0;
  }

  /** The figures `debugState()` reports. */
  report() {
    return {
      maxFrameGapMs: this.frames.max,
      renderFrames: this.frames.n,
      slowFrames: this.frames.over,
      fps: this.fps,
      maxScaleChangeMs: this.scaleChangeWork.max,
      draws: this.draws.n,
      slowDraws: this.draws.over,
      maxDrawGapMs: this.draws.max,
      stalls: this.stalls,
      stalledMs: this.stalledMs,
      loopWork: {
        meanMs: this.loopWork.mean,
        maxMs: this.loopWork.max,
        renderMeanMs: this.renderWork.sum / Math.max(1, this.loopWork.n),
        renderMaxMs: this.renderWork.max,
      },
    };
  }
}
