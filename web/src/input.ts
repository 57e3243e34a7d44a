// Keyboard and gamepad → direction name and skill. All speed logic (hold
// time → speed) lives in Rust; the page only says what is held.
//
// The arrows are camera-relative: ↑ runs away from the camera. The camera's
// heading is taken when the first arrow goes down and kept while any arrow
// is held, so a held key keeps one world direction while the follow camera
// swings round behind the player (no running in circles).
import { SKILLS, type Skill } from './protocol';
import { worldDirection } from './camera';
import type { HeldArrows } from './touch';
import { ShootTimer } from './shoot-timer';

const ARROWS = ['ArrowUp', 'ArrowDown', 'ArrowLeft', 'ArrowRight'];

export class Controls {
  private held = new Set<string>();
  skill: Skill;
  private shot = new ShootTimer();
  private baseSkill: Skill;
  /** The camera heading taken when the first arrow went down (undefined: none held). */
  private latched?: number;
  onChange: () => void = () => {};
  /** The camera's heading now (rad, camera.ts `headingOf`); π looks along world −Z. */
  cameraHeading: () => number = () => Math.PI;

  constructor(skill: Skill) { this.skill = skill; this.baseSkill = skill; }

  /** Handles a key; returns true when it was ours. */
  key(e: KeyboardEvent, down: boolean): boolean {
    if (ARROWS.includes(e.key)) {
      if (down) this.held.add(e.key); else this.held.delete(e.key);
      this.onChange();
      return true;
    }
    if (!down) return false;
    const n = Number(e.key);
    if (n >= 1 && n <= 6) { this.setSkill(SKILLS[n - 1]); return true; }
    if (e.key === ' ' || e.key === 's' || e.key === 'S') { this.shoot(); return true; }
    return false;
  }

  setSkill(s: Skill) { this.skill = s; this.baseSkill = s; this.shot.cancel(); this.onChange(); }

  /** The shoot key: the shoot skill until the shot is struck and played out
   *  (shoot-timer.ts), then back to the selected skill. */
  shoot() { this.skill = 'shoot'; this.shot.press(performance.now()); this.onChange(); }

  /** The controller's running count of shots struck (each stats update). */
  noteShots(shots: number) { this.shot.noteShots(shots, performance.now()); }

  releaseAll() { this.held.clear(); this.onChange(); }

  /** Holds the arrows of another source (the touch stick: `source` "stick"),
   *  as if they were keys; calls onChange only when the direction changed. */
  setHeld(arrows: HeldArrows, source: string) {
    const was = this.direction();
    for (const [k, on] of [['Up', arrows.up], ['Down', arrows.down], ['Left', arrows.left], ['Right', arrows.right]] as const) {
      if (on) this.held.add(`${source}${k}`); else this.held.delete(`${source}${k}`);
    }
    if (was !== this.direction()) this.onChange();
  }

  tick() {
    if (this.shot.expired(performance.now())) { this.skill = this.baseSkill; this.onChange(); }
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    for (const p of pads) {
      if (!p) continue;
      const [x, y] = [p.axes[0] ?? 0, p.axes[1] ?? 0];
      const was = this.direction();
      this.held.delete('padUp'); this.held.delete('padDown'); this.held.delete('padLeft'); this.held.delete('padRight');
      if (y < -0.4) this.held.add('padUp');
      if (y > 0.4) this.held.add('padDown');
      if (x < -0.4) this.held.add('padLeft');
      if (x > 0.4) this.held.add('padRight');
      if (p.buttons[0]?.pressed && !this.shot.active) this.shoot();
      if (was !== this.direction()) this.onChange();
      break;
    }
  }

  /** The world direction of what is held ("up" is world −Z: crates/smg-runtime/src/input.rs). */
  direction(): string {
    const h = (k: string) => this.held.has(`Arrow${k}`) || this.held.has(`pad${k}`) || this.held.has(`stick${k}`);
    if (!this.held.size) {
      this.latched = undefined;
      return '';
    }
    this.latched ??= this.cameraHeading();
    return worldDirection(h('Up'), h('Down'), h('Left'), h('Right'), this.latched);
  }
}
