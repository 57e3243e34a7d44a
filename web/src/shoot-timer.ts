// How long a press of the shoot key keeps the shoot skill. A shot struck in
// time keeps it for SHOOT_MS; a ball still out of the feet's reach by then
// keeps it until a strike (the controller's shot counter moves) and
// SHOOT_FOLLOW_THROUGH_MS after it, up to SHOOT_LATEST_MS after the press:
// a press is not lost to a ball running ahead.

/** How long the shoot skill lasts when the shot is struck in time, ms. */
export const SHOOT_MS = 2500;
/** After a strike later than that, how long the skill stays, ms. */
export const SHOOT_FOLLOW_THROUGH_MS = 800;
/** The longest a press waits for a strike, ms. */
export const SHOOT_LATEST_MS = 5000;

export class ShootTimer {
  /** The end if a shot has been struck (0: not shooting). */
  private until = 0;
  /** The end while none has (0: struck, or not shooting). */
  private latest = 0;
  private shotsAtPress = 0;
  private shotsNow = 0;

  /** Whether the shoot skill is held by a press. */
  get active(): boolean { return this.until > 0; }

  /** The shoot key went down at `nowMs`. */
  press(nowMs: number) {
    this.until = nowMs + SHOOT_MS;
    this.latest = nowMs + SHOOT_LATEST_MS;
    this.shotsAtPress = this.shotsNow;
  }

  /** Another skill was chosen: the press no longer holds. */
  cancel() { this.until = 0; this.latest = 0; }

  /** The controller's running count of shots struck, seen at `nowMs`. */
  noteShots(shots: number, nowMs: number) {
    if (this.latest && shots > this.shotsAtPress) {
      this.until = Math.max(this.until, nowMs + SHOOT_FOLLOW_THROUGH_MS);
      this.latest = 0;
    }
    this.shotsNow = shots;
  }

  /** True once, when a press's shoot skill ends at `nowMs`. */
  expired(nowMs: number): boolean {
    if (!this.until) return false;
    if (nowMs <= (this.latest || this.until)) return false;
    this.cancel();
    return true;
  }
}
