// Touch controls: a virtual stick (bottom left) and shoot / skill buttons
// (bottom right), drawn over the view on touch screens. The stick says which
// arrows it holds, exactly as the keyboard would (Controls.setHeld), so the
// camera-relative directions, the latching and all speed logic stay where
// they are. Pointer events only: one code path for touch, pen and mouse.

/** A skill name (protocol.ts `Skill`; kept a string here so this module has no imports). */
type Skill = string;

/** The arrows a stick deflection holds. */
export interface HeldArrows {
  up: boolean;
  down: boolean;
  left: boolean;
  right: boolean;
}

/** Share of the stick's radius inside which nothing is held. */
export const STICK_DEAD_ZONE = 0.28;

/** How far the knob may leave the centre, CSS px. */
export const STICK_RADIUS_PX = 52;

const NONE: HeldArrows = { up: false, down: false, left: false, right: false };

/**
 * Maps a stick deflection (screen px from the centre, y down) to arrows: none
 * inside the dead zone, else the nearest of the 8 directions (sectors of 45°),
 * so a diagonal holds two arrows as two keys would.
 */
export function stickArrows(dxPx: number, dyPx: number, radiusPx = STICK_RADIUS_PX): HeldArrows {
  const length = Math.hypot(dxPx, dyPx);
  if (!(length > STICK_DEAD_ZONE * radiusPx)) return NONE;
  // Angle clockwise from screen-up, in eighths of a turn.
  const sector = Math.round((Math.atan2(dxPx, -dyPx) / (Math.PI / 4) + 8)) % 8;
  return {
    up: sector === 7 || sector === 0 || sector === 1,
    right: sector === 1 || sector === 2 || sector === 3,
    down: sector === 3 || sector === 4 || sector === 5,
    left: sector === 5 || sector === 6 || sector === 7,
  };
}

/** Clamps a deflection to the stick's radius (where the knob is drawn). */
export function clampToRadius(dxPx: number, dyPx: number, radiusPx = STICK_RADIUS_PX): [number, number] {
  const length = Math.hypot(dxPx, dyPx);
  if (!(length > radiusPx)) return [dxPx, dyPx];
  return [(dxPx / length) * radiusPx, (dyPx / length) * radiusPx];
}

/** Whether the page runs on a touch screen (the touch controls' `auto`). */
export function isTouchScreen(): boolean {
  return typeof matchMedia === 'function' && matchMedia('(pointer: coarse)').matches;
}

/** CSS of the touch layer (added to the widget's shadow stylesheet). */
export const TOUCH_STYLE = `
.touch { position: absolute; inset: auto 0 0 0; height: 0; display: none; }
.touch.show { display: block; }
.stick { position: absolute; left: 22px; bottom: 22px; width: ${2 * STICK_RADIUS_PX + 40}px; height: ${2 * STICK_RADIUS_PX + 40}px; border-radius: 50%; background: rgba(255,255,255,0.10); border: 2px solid rgba(255,255,255,0.35); touch-action: none; }
.knob { position: absolute; left: 50%; top: 50%; width: 56px; height: 56px; margin: -28px 0 0 -28px; border-radius: 50%; background: rgba(255,255,255,0.55); pointer-events: none; }
.pads { position: absolute; right: 18px; bottom: 22px; display: flex; flex-direction: column; align-items: flex-end; gap: 10px; touch-action: none; }
.pads .shootbtn { width: 84px; height: 84px; border-radius: 50%; font-size: 16px; font-weight: 600; background: rgba(200,40,40,0.7); border-color: rgba(255,255,255,0.6); }
.pads .skills { display: grid; grid-template-columns: repeat(3, 56px); gap: 6px; }
.pads .skills button { height: 38px; padding: 0; font-size: 11px; }
.pads .skills button.on { background: rgba(40,120,220,0.8); border-color: #fff; }
`;

const SKILL_LABELS: Record<string, string> = {
  dribble: 'dribble', trick: 'trick', shoot: 'shoot', stand: 'stand', celebrate: 'celebrate', move: 'no ball',
};

/** What the touch layer drives (the widget's Controls). */
export interface TouchTarget {
  setHeld(arrows: HeldArrows, source: string): void;
  setSkill(skill: Skill): void;
  shoot(): void;
  readonly skill: Skill;
}

/** The stick and the buttons, built into `host` (the widget's shadow root). */
export class TouchControls {
  readonly element: HTMLDivElement;
  private knob: HTMLDivElement;
  private stick: HTMLDivElement;
  private skillButtons = new Map<Skill, HTMLButtonElement>();
  private pointer?: number;
  private centre: [number, number] = [0, 0];
  /** Stick and button presses so far (the debug state reports them). */
  stickMoves = 0;
  presses = 0;

  constructor(host: ShadowRoot | HTMLElement, private target: TouchTarget, skills: readonly Skill[]) {
    this.element = document.createElement('div');
    this.element.className = 'touch';
    this.element.innerHTML = `<div class="stick" aria-label="movement stick"><div class="knob"></div></div>
      <div class="pads"><div class="skills">${skills.filter((s) => s !== 'shoot').map((s) => `<button data-skill="${s}">${SKILL_LABELS[s] ?? s}</button>`).join('')}</div>
      <button class="shootbtn" aria-label="shoot">Shoot</button></div>`;
    host.appendChild(this.element);
    this.stick = this.element.querySelector('.stick')!;
    this.knob = this.element.querySelector('.knob')!;
    this.stick.addEventListener('pointerdown', (e) => this.down(e));
    this.stick.addEventListener('pointermove', (e) => this.move(e));
    for (const type of ['pointerup', 'pointercancel', 'lostpointercapture'] as const) this.stick.addEventListener(type, (e) => this.up(e));
    this.element.querySelector('.shootbtn')!.addEventListener('pointerdown', (e) => { e.preventDefault(); e.stopPropagation(); this.presses++; this.target.shoot(); });
    this.element.querySelectorAll<HTMLButtonElement>('.skills button').forEach((b) => {
      const skill = b.dataset.skill ?? '';
      this.skillButtons.set(skill, b);
      b.addEventListener('pointerdown', (e) => { e.preventDefault(); e.stopPropagation(); this.presses++; this.target.setSkill(skill); this.refresh(); });
    });
    this.refresh();
  }

  /** Shows or hides the layer. */
  show(on: boolean) { this.element.classList.toggle('show', on); }

  get shown() { return this.element.classList.contains('show'); }

  /** Marks the selected skill's button. */
  refresh() {
    for (const [skill, b] of this.skillButtons) b.classList.toggle('on', skill === this.target.skill);
  }

  private down(e: PointerEvent) {
    e.preventDefault();
    e.stopPropagation();
    if (this.pointer !== undefined) return;
    this.pointer = e.pointerId;
    this.stick.setPointerCapture?.(e.pointerId);
    const r = this.stick.getBoundingClientRect();
    this.centre = [r.left + r.width / 2, r.top + r.height / 2];
    this.move(e);
  }

  private move(e: PointerEvent) {
    if (e.pointerId !== this.pointer) return;
    e.preventDefault();
    const [dx, dy] = [e.clientX - this.centre[0], e.clientY - this.centre[1]];
    const [kx, ky] = clampToRadius(dx, dy);
    this.knob.style.transform = `translate(${kx}px, ${ky}px)`;
    this.stickMoves++;
    this.target.setHeld(stickArrows(dx, dy), 'stick');
  }

  private up(e: PointerEvent) {
    if (e.pointerId !== this.pointer) return;
    this.pointer = undefined;
    this.knob.style.transform = '';
    this.target.setHeld(NONE, 'stick');
  }
}
