// Keyboard and gamepad → direction name and skill. All speed logic (hold
// time → speed) lives in Rust; the page only says what is held.
import { SKILLS, type Skill } from './protocol';

const ARROWS = ['ArrowUp', 'ArrowDown', 'ArrowLeft', 'ArrowRight'];

export function directionName(up: boolean, down: boolean, left: boolean, right: boolean): string {
  const v = (down ? 1 : 0) - (up ? 1 : 0);
  const h = (right ? 1 : 0) - (left ? 1 : 0);
  const ns = v < 0 ? 'up' : v > 0 ? 'down' : '';
  const ew = h > 0 ? 'right' : h < 0 ? 'left' : '';
  return ns && ew ? `${ns}-${ew}` : ns || ew;
}

export class Controls {
  private held = new Set<string>();
  skill: Skill;
  private shootUntil = 0;
  private baseSkill: Skill;
  onChange: () => void = () => {};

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

  setSkill(s: Skill) { this.skill = s; this.baseSkill = s; this.shootUntil = 0; this.onChange(); }

  /** The shoot key: shoot for 2.5 s, then back to the selected skill. */
  shoot() { this.skill = 'shoot'; this.shootUntil = performance.now() + 2500; this.onChange(); }

  releaseAll() { this.held.clear(); this.onChange(); }

  tick() {
    if (this.shootUntil && performance.now() > this.shootUntil) { this.shootUntil = 0; this.skill = this.baseSkill; this.onChange(); }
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
      if (p.buttons[0]?.pressed && !this.shootUntil) this.shoot();
      if (was !== this.direction()) this.onChange();
      break;
    }
  }

  direction(): string {
    const h = (k: string) => this.held.has(`Arrow${k}`) || this.held.has(`pad${k}`);
    return directionName(h('Up'), h('Down'), h('Left'), h('Right'));
  }
}
