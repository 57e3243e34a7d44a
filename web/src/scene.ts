// The three.js scene: a pitch with markings and goals, the player as a
// skinned body (or, as a view, capsule bones with joints and a head), a
// spinning ball, shadows, a following orbit camera.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import type { Frame } from './protocol';
import { HOME_KIT, PlayerBody } from './body';
import { FollowCamera, type CameraPose, type CameraPresetName } from './camera';
const HEAD = 15;
const CONTACT_JOINTS = [7, 8, 10, 11];

function pitchTexture(): THREE.CanvasTexture {
  const c = document.createElement('canvas');
  c.width = 1024; c.height = 1536;
  const g = c.getContext('2d')!;
  for (let i = 0; i < 12; i++) { g.fillStyle = i % 2 ? '#2f7d3a' : '#358a41'; g.fillRect(0, (i * c.height) / 12, c.width, c.height / 12); }
  g.strokeStyle = 'rgba(255,255,255,0.9)'; g.lineWidth = 6;
  const s = c.width / 68; // px per metre (68 × 105 m pitch)
  g.strokeRect(3, 3, c.width - 6, c.height - 6);
  g.beginPath(); g.moveTo(0, c.height / 2); g.lineTo(c.width, c.height / 2); g.stroke();
  g.beginPath(); g.arc(c.width / 2, c.height / 2, 9.15 * s, 0, Math.PI * 2); g.stroke();
  for (const y of [0, c.height]) {
    const dir = y === 0 ? 1 : -1;
    g.strokeRect(c.width / 2 - 20.16 * s, y, 40.32 * s, dir * 16.5 * s);
    g.strokeRect(c.width / 2 - 9.16 * s, y, 18.32 * s, dir * 5.5 * s);
  }
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  t.anisotropy = 4;
  return t;
}

function ballTexture(): THREE.CanvasTexture {
  const c = document.createElement('canvas');
  c.width = 256; c.height = 128;
  const g = c.getContext('2d')!;
  g.fillStyle = '#f4f4f4'; g.fillRect(0, 0, 256, 128);
  g.fillStyle = '#111';
  for (let i = 0; i < 6; i++) for (let j = 0; j < 3; j++) {
    g.beginPath(); g.arc(20 + i * 43 + (j % 2) * 21, 20 + j * 44, 11, 0, Math.PI * 2); g.fill();
  }
  const t = new THREE.CanvasTexture(c);
  t.colorSpace = THREE.SRGBColorSpace;
  return t;
}

/** Goal sizes, m (as in crates/smg-physics/src/goal.rs). */
const GOAL = { width: 7.32, height: 2.44, post: 0.06, depth: 2.0 };

/** Posts, crossbar and a net behind the line (the net towards +z). */
function goalMesh(low: boolean): THREE.Group {
  const g = new THREE.Group();
  const white = low ? new THREE.MeshLambertMaterial({ color: '#f4f4f4' }) : new THREE.MeshStandardMaterial({ color: '#f4f4f4', roughness: 0.35 });
  const half = GOAL.width / 2 + GOAL.post;
  const top = GOAL.height + GOAL.post;
  for (const side of [-1, 1]) {
    const post = new THREE.Mesh(new THREE.CylinderGeometry(GOAL.post, GOAL.post, top + GOAL.post, 10), white);
    post.position.set(side * half, (top + GOAL.post) / 2, 0);
    post.castShadow = true;
    g.add(post);
  }
  const bar = new THREE.Mesh(new THREE.CylinderGeometry(GOAL.post, GOAL.post, 2 * half + 2 * GOAL.post, 10), white);
  bar.rotation.z = Math.PI / 2;
  bar.position.set(0, top, 0);
  bar.castShadow = true;
  g.add(bar);
  // The net: a mesh of lines over the back, the sides and the roof.
  const pts: number[] = [];
  const line = (a: number[], b: number[]) => pts.push(...a, ...b);
  const w = GOAL.width / 2, h = GOAL.height, d = GOAL.depth, step = 0.25;
  for (let x = -w; x <= w + 1e-6; x += step) { line([x, 0, d], [x, h, d]); line([x, h, 0], [x, h, d]); }
  for (let y = 0; y <= h + 1e-6; y += step) { line([-w, y, d], [w, y, d]); for (const sx of [-w, w]) line([sx, y, 0], [sx, y, d]); }
  for (let z = 0; z <= d + 1e-6; z += step) { line([-w, h, z], [w, h, z]); for (const sx of [-w, w]) line([sx, 0, z], [sx, h, z]); }
  const net = new THREE.LineSegments(new THREE.BufferGeometry().setAttribute('position', new THREE.Float32BufferAttribute(pts, 3)), new THREE.LineBasicMaterial({ color: '#e8e8e8', transparent: true, opacity: 0.55 }));
  g.add(net);
  return g;
}

type MaterialOptions = { color?: string; map?: THREE.Texture; roughness: number };

/** A material; low quality: Lambert shading, far cheaper to compile and to draw with software WebGL. */
function makeMaterial(low: boolean, o: MaterialOptions): THREE.Material {
  return low ? new THREE.MeshLambertMaterial({ color: o.color, map: o.map }) : new THREE.MeshStandardMaterial(o);
}

export class PlayScene {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly camera = new THREE.PerspectiveCamera(50, 1, 0.05, 300);
  readonly controls: OrbitControls;
  private joints: THREE.Mesh[] = [];
  private bones: THREE.Mesh[] = [];
  /** Each joint's parent, from the wasm module (`setSkeleton`). */
  private parents: number[] = [];
  private head: THREE.Mesh;
  private ball: THREE.Mesh;
  private pitch: THREE.Mesh;
  /** The pitch tile and its goals, moved together under the player. */
  private field = new THREE.Group();
  private light: THREE.DirectionalLight;
  /** Behind the direction of travel, eased; steps aside while the user orbits. */
  readonly follow = new FollowCamera();
  private lastFrame?: Frame;

  private pixelRatio: number;
  private dirty = true;
  /** WebGL context losses and restorations seen (three.js rebuilds its GPU state on a restore). */
  contextLosses = 0;
  contextRestores = 0;
  /** The skinned player (made at the first frame, from its bone lengths). */
  private body?: PlayerBody;
  /** 'body' (the skinned player) or 'skeleton' (capsule bones and joints). */
  private view: 'body' | 'skeleton' = 'body';

  constructor(private host: HTMLElement, private low = false) {
    this.renderer = new THREE.WebGLRenderer({ antialias: !low, powerPreference: 'high-performance' });
    this.pixelRatio = low ? 1 : Math.min(window.devicePixelRatio, 1.5);
    this.renderer.setPixelRatio(this.pixelRatio);
    this.renderer.shadowMap.enabled = !low;
    this.renderer.shadowMap.type = THREE.PCFSoftShadowMap;
    host.appendChild(this.renderer.domElement);
    // A lost context (a GPU reset, too many contexts on a page): three.js
    // stops drawing and, when the browser restores it, uploads everything
    // again; draw the current frame at once then.
    this.renderer.domElement.addEventListener('webglcontextlost', () => { this.contextLosses++; });
    this.renderer.domElement.addEventListener('webglcontextrestored', () => { this.contextRestores++; this.dirty = true; });
    this.scene.background = new THREE.Color('#9cc7e6');
    this.scene.fog = new THREE.Fog('#9cc7e6', 40, 120);
    this.scene.add(new THREE.HemisphereLight('#dfefff', '#2b4a2b', 1.2));
    this.light = new THREE.DirectionalLight('#ffffff', 2.2);
    this.light.position.set(6, 12, 8);
    this.light.castShadow = true;
    this.light.shadow.mapSize.set(1024, 1024);
    const sc = this.light.shadow.camera as THREE.OrthographicCamera;
    sc.left = -8; sc.right = 8; sc.top = 8; sc.bottom = -8; sc.near = 1; sc.far = 40;
    this.scene.add(this.light, this.light.target);

    const material = (o: MaterialOptions) => makeMaterial(low, o);
    this.pitch = new THREE.Mesh(new THREE.PlaneGeometry(68, 105), material({ map: pitchTexture(), roughness: 0.95 }));
    this.pitch.rotation.x = -Math.PI / 2;
    this.pitch.receiveShadow = true;
    this.field.add(this.pitch);
    // Grass beyond the lines to the horizon (it fades into the fog), drawn
    // first and without depth so the pitch always lies on top of it.
    const runOff = material({ color: '#2f7d3a', roughness: 1 });
    runOff.depthWrite = false;
    const surround = new THREE.Mesh(new THREE.PlaneGeometry(600, 600), runOff);
    surround.rotation.x = -Math.PI / 2;
    surround.position.y = -0.01;
    surround.renderOrder = -1;
    this.field.add(surround);
    // A goal at each end (crates/smg-physics/src/goal.rs has the same sizes).
    for (const end of [-1, 1]) {
      const g = goalMesh(low);
      g.position.set(0, 0, end * 52.5);
      if (end < 0) g.rotation.y = Math.PI;
      this.field.add(g);
    }
    this.scene.add(this.field);

    const skin = material({ color: '#e0b089', roughness: 0.6 });
    this.head = new THREE.Mesh(new THREE.SphereGeometry(0.11, 20, 14), skin);
    this.head.castShadow = true;
    this.scene.add(this.head);
    this.ball = new THREE.Mesh(new THREE.SphereGeometry(0.11, 24, 16), material({ map: ballTexture(), roughness: 0.4 }));
    this.ball.castShadow = true;
    this.scene.add(this.ball);

    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.enableDamping = true;
    this.controls.maxPolarAngle = Math.PI * 0.48;
    this.controls.minDistance = 2; this.controls.maxDistance = 30;
    // Drag or wheel: the user holds the camera; following resumes a few seconds after.
    this.controls.addEventListener('start', () => this.follow.beginManual());
    this.controls.addEventListener('end', () => this.follow.endManual());
    this.placeCamera(this.follow.pose());
    this.applyView();
    this.resize();
  }

  /** Renders at `scale` × the device resolution (dynamic resolution). */
  setRenderScale(scale: number) {
    this.renderer.setPixelRatio(this.pixelRatio * scale);
    this.resize();
  }

  resize() {
    this.dirty = true;
    const w = this.host.clientWidth || 640, h = this.host.clientHeight || 360;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  /** The skeleton view's joints and bones, for the module's joint parents
   *  (`Contract.parents`; −1 for the root). Called once, before the first frame. */
  setSkeleton(parents: number[]) {
    if (this.parents.length) return;
    this.parents = parents;
    const material = (o: MaterialOptions) => makeMaterial(this.low, o);
    const skin = material({ color: '#e0b089', roughness: 0.6 });
    const kit = material({ color: '#c8102e', roughness: 0.5 });
    const jointGeo = new THREE.SphereGeometry(0.035, 12, 8);
    for (let j = 0; j < parents.length; j++) {
      const m = new THREE.Mesh(jointGeo, material({ color: '#222', roughness: 0.4 }));
      m.castShadow = true;
      this.joints.push(m); this.scene.add(m);
      if (parents[j] >= 0) {
        const bone = new THREE.Mesh(new THREE.CapsuleGeometry(j >= 16 || j === 15 ? 0.035 : 0.05, 1, 4, 10), j >= 18 ? skin : kit);
        bone.castShadow = true;
        this.bones.push(bone); this.scene.add(bone);
      }
    }
    this.applyView();
  }

  /** Shows a frame (play coordinates + origin = world; the pitch repeats every
   *  105 m); `playedS`: the play time since the frame shown before (more than
   *  one frame's when a slow display skips frames), which the camera follows on. */
  show(f: Frame, playedS = 1 / 30) {
    this.poseFrame(f);
    // Follow the player; keep the pitch under them (it tiles every 105 m).
    const [ox, oz] = f.origin;
    const root = new THREE.Vector3(f.joints[0] + ox, f.joints[1], f.joints[2] + oz);
    const before = this.controls.target.clone();
    const pose = this.follow.update(playedS, root.x, root.z, this.currentPose());
    if (this.follow.manualActive) {
      // Held by the user: the camera keeps its angle and moves with the player.
      this.controls.target.set(...pose.target);
      this.camera.position.add(this.controls.target.clone().sub(before));
    } else {
      this.placeCamera(pose);
    }
    this.field.position.set(Math.round(root.x / 68) * 68, 0, Math.round(root.z / 105) * 105);
    this.light.position.set(root.x + 6, 12, root.z + 8);
    this.light.target.position.set(root.x, 0, root.z);
  }

  /** Poses the body (or the skeleton) and the ball for a frame; the camera stays. */
  private poseFrame(f: Frame) {
    this.dirty = true;
    const [ox, oz] = f.origin;
    const p = (j: number) => new THREE.Vector3(f.joints[j * 3] + ox, f.joints[j * 3 + 1], f.joints[j * 3 + 2] + oz);
    if (!this.body) {
      this.body = new PlayerBody(f, this.parents, HOME_KIT, this.low);
      this.scene.add(this.body.mesh);
      this.applyView();
    }
    if (this.view === 'body') this.body.pose(f, f.origin);
    else this.showSkeleton(f, p);
    this.ball.position.set(f.ball[0] + ox, f.ball[1], f.ball[2] + oz);
    this.ball.quaternion.set(f.ballRotation[0], f.ballRotation[1], f.ballRotation[2], f.ballRotation[3]);
    this.lastFrame = f;
  }

  private placeCamera(pose: CameraPose) {
    this.camera.position.set(...pose.position);
    this.controls.target.set(...pose.target);
    this.camera.lookAt(this.controls.target);
  }

  private currentPose(): CameraPose {
    const c = this.camera.position, t = this.controls.target;
    return { position: [c.x, c.y, c.z], target: [t.x, t.y, t.z] };
  }

  /** The camera's preset: close (default) or wide. */
  setCameraPreset(preset: CameraPresetName) {
    this.follow.setPreset(preset);
    this.dirty = true;
  }

  /** The camera's ground heading (rad; π looks along world −Z): the arrows are relative to it. */
  get cameraHeading(): number {
    const c = this.camera.position, t = this.controls.target;
    return Math.atan2(t.x - c.x, t.z - c.z);
  }

  /** Switches between the skinned body and the capsule skeleton. */
  setView(view: 'body' | 'skeleton') {
    this.view = view;
    this.applyView();
    // The same frame in the other view: the camera does not advance.
    if (this.lastFrame) this.poseFrame(this.lastFrame);
  }

  get currentView(): 'body' | 'skeleton' { return this.view; }

  private applyView() {
    const skeleton = this.view === 'skeleton';
    if (this.body) this.body.mesh.visible = !skeleton;
    for (const m of [...this.joints, ...this.bones, this.head]) m.visible = skeleton;
    this.dirty = true;
  }

  private showSkeleton(f: Frame, p: (j: number) => THREE.Vector3) {
    const up = new THREE.Vector3(0, 1, 0);
    let b = 0;
    for (let j = 0; j < this.parents.length; j++) {
      const pj = p(j);
      this.joints[j].position.copy(pj);
      const contact = CONTACT_JOINTS.indexOf(j);
      (this.joints[j].material as THREE.MeshLambertMaterial | THREE.MeshStandardMaterial).color.set(contact >= 0 && (f.contacts >> contact) & 1 ? '#ffd400' : '#222');
      if (this.parents[j] >= 0) {
        const pp = p(this.parents[j]);
        const bone = this.bones[b++];
        const d = pj.clone().sub(pp);
        const len = Math.max(d.length(), 1e-4);
        bone.position.copy(pp).addScaledVector(d, 0.5);
        bone.quaternion.setFromUnitVectors(up, d.clone().divideScalar(len));
        const r = (bone.geometry as THREE.CapsuleGeometry).parameters.radius;
        bone.scale.set(1, Math.max(len - 2 * r, 0.001), 1);
      }
    }
    const h = p(HEAD);
    const q = new THREE.Quaternion(f.rotations[HEAD * 4], f.rotations[HEAD * 4 + 1], f.rotations[HEAD * 4 + 2], f.rotations[HEAD * 4 + 3]);
    this.head.position.copy(h).add(new THREE.Vector3(0, 0.09, 0.02).applyQuaternion(q));
  }

  /**
   * The current frame as a PNG at `scale` × the device resolution, whatever
   * the dynamic resolution is now (for the picture button and docs).
   */
  snapshot(scale = 1): Promise<Blob> {
    const now = this.renderer.getPixelRatio();
    this.renderer.setPixelRatio(this.pixelRatio * scale);
    this.resize();
    this.renderer.render(this.scene, this.camera);
    // toBlob copies the drawing buffer now, before this task ends and it is cleared.
    const png = new Promise<Blob>((ok, fail) => this.renderer.domElement.toBlob((b) => (b ? ok(b) : fail(new Error('the canvas gave no image'))), 'image/png'));
    this.renderer.setPixelRatio(now);
    this.resize();
    return png;
  }

  /**
   * Draw cost of the two views: `rounds` rounds of `perRound` draws of the
   * current frame in each view, interleaved (so background work weighs on
   * both alike), each draw waited for with a one-pixel read-back. Returns
   * the mean ms per draw; the view shown before is restored.
   */
  measureDraw(rounds = 8, perRound = 4): { bodyMs: number; skeletonMs: number } {
    const gl = this.renderer.getContext();
    const pixel = new Uint8Array(4);
    const was = this.view;
    const total = { body: 0, skeleton: 0 };
    for (let r = 0; r < rounds; r++) {
      for (const v of ['body', 'skeleton'] as const) {
        this.setView(v);
        this.renderer.render(this.scene, this.camera);
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
        const t0 = performance.now();
        for (let i = 0; i < perRound; i++) {
          this.renderer.render(this.scene, this.camera);
          gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
        }
        total[v] += performance.now() - t0;
      }
    }
    this.setView(was);
    const n = rounds * perRound;
    return { bodyMs: total.body / n, skeletonMs: total.skeleton / n };
  }

  /** Draws when something changed (a new frame, the camera, the size); returns whether it drew. */
  render(): boolean {
    const moved = this.controls.update();
    if (!moved && !this.dirty) return false;
    this.renderer.render(this.scene, this.camera);
    this.dirty = false;
    return true;
  }

  dispose() {
    this.body?.dispose();
    this.renderer.dispose();
    this.renderer.domElement.remove();
  }
}
