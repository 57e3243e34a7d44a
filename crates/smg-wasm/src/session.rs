//! A playground session independent of JavaScript: weights in, frames out.
//! The wasm bindings ([`crate::bindings`]) wrap it; native tests drive it
//! directly, so the page and the command line play the same way.

use crate::pacing::{Pace, Pacing, Timing};
use burn::tensor::Device;
use serde::{Deserialize, Serialize};
use smg_core::{Skill, JOINT_COUNT};
use smg_runtime::bvh::write_bvh;
use smg_runtime::input::{ControlInput, Direction8};
use smg_runtime::plan::PlanTimings;
use smg_runtime::sampler::Pause;
use smg_runtime::GuidanceOptions;
use smg_runtime::{
    Controller, ControllerOptions, Counters, GuidanceSchedule, Planner, PlannerError,
    PlannerOptions, StartMotion,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Options a page passes when it creates a session (all optional; a missing
/// one takes its value from [`SessionOptions::default`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, rename_all = "camelCase")]
pub struct SessionOptions {
    /// Seed of the plans' noise.
    pub seed: u64,
    /// Frames per plan (k); default 15.
    pub replan_every: Option<usize>,
    /// Grow k when replans are slow (after the steps, if they adapt, reach their floor):
    /// k = clamp(⌈median replan ms / (0.7 × 33.3 ms)⌉, k, 40), so a replan takes at most
    /// 70 % of the frames its predecessor covers ([`crate::pacing`]; the page turns this on).
    pub adaptive_replan: bool,
    /// Denoising steps; default the model's (8). Pinning them turns `adaptive_steps` off.
    pub steps: Option<usize>,
    /// Halve the steps (down to 2) when replans are slow and double them back when
    /// they are fast ([`crate::pacing`]), so the page keeps up on a slow machine.
    pub adaptive_steps: bool,
    /// Guidance schedule: "end2" (default), "none", "start1+end1", ...
    pub guidance: Option<String>,
    /// Gradient variant: "x0" (default) or "xt".
    pub gradient: Option<String>,
    /// Use the trajectory model (default); false: straight-line trajectories (the ablation).
    pub use_tgm: bool,
    /// Classifier-free guidance scale on the skill (`smg_runtime::SkillGuidance`;
    /// 0–8; 1 is off; default the runtime's, 2.5), for a motion model trained with skill dropout.
    pub skill_guidance: Option<f32>,
    /// Hold planted feet in place by leg IK (`smg_runtime::foot_lock`); default on.
    pub foot_lock: bool,
    /// Expected SHA-256 of the trajectory weights (from the manifest).
    pub tgm_sha256: Option<String>,
    /// Expected SHA-256 of the motion weights.
    pub mdm_sha256: Option<String>,
}

impl Default for SessionOptions {
    fn default() -> Self {
        SessionOptions {
            seed: 0,
            replan_every: None,
            adaptive_replan: false,
            steps: None,
            adaptive_steps: false,
            guidance: None,
            gradient: None,
            use_tgm: true,
            skill_guidance: None,
            foot_lock: true,
            tgm_sha256: None,
            mdm_sha256: None,
        }
    }
}

/// Errors of a session.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// Bad options.
    #[error("options: {0}")]
    Options(String),
    /// The planner failed (weights refused, device read failed).
    #[error(transparent)]
    Planner(#[from] PlannerError),
}

/// One frame as the page draws it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct FrameOut {
    /// Frame number.
    pub index: u64,
    /// 24 joint positions, x y z each (world, metres, relative to `origin`).
    pub joints: Vec<f32>,
    /// 24 global joint rotations as quaternions x y z w.
    pub rotations: Vec<f32>,
    /// Ball centre.
    pub ball: [f32; 3],
    /// Ball orientation quaternion x y z w.
    pub ball_rotation: [f32; 4],
    /// Ball velocity, m/s.
    pub ball_velocity: [f32; 3],
    /// Contact bits: l/r ankle, l/r foot on the ground, l/r foot on the ball.
    pub contacts: u8,
    /// World offset of the play origin (x, z).
    pub origin: [f64; 2],
    /// Skill name.
    pub skill: String,
    /// Whether the model drives the ball this frame.
    pub ball_controlled: bool,
}

/// Where each field of a frame sits in [`pack_frames`]'s flat array: the
/// offset of its first number within a frame. The page reads the frames
/// through this (exported by `Playground.contract()`), not through numbers
/// of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct FrameLayout {
    /// Numbers per frame.
    pub stride: usize,
    /// The frame number.
    pub index: usize,
    /// World offset of the play origin, x and z.
    pub origin: usize,
    /// 24 joint positions, x y z each.
    pub joints: usize,
    /// 24 global joint rotations, quaternions x y z w.
    pub rotations: usize,
    /// Ball centre, x y z.
    pub ball: usize,
    /// Ball orientation, quaternion x y z w.
    pub ball_rotation: usize,
    /// Ball velocity, x y z (m/s).
    pub ball_velocity: usize,
    /// Contact bits.
    pub contacts: usize,
    /// 1 where the model drives the ball.
    pub ball_controlled: usize,
    /// The skill's index in [`Skill::ALL`].
    pub skill: usize,
}

/// The layout [`pack_frames`] writes.
pub const FRAME_LAYOUT: FrameLayout = FrameLayout {
    index: 0,
    origin: 1,
    joints: 3,
    rotations: 3 + 72,
    ball: 3 + 72 + 96,
    ball_rotation: 3 + 72 + 96 + 3,
    ball_velocity: 3 + 72 + 96 + 3 + 4,
    contacts: 3 + 72 + 96 + 3 + 4 + 3,
    ball_controlled: 3 + 72 + 96 + 3 + 4 + 3 + 1,
    skill: 3 + 72 + 96 + 3 + 4 + 3 + 2,
    stride: 3 + 72 + 96 + 3 + 4 + 3 + 3,
};

/// Frames as one flat f64 array (what crosses into JavaScript: one typed
/// array per batch), laid out as [`FRAME_LAYOUT`] says.
pub fn pack_frames(frames: &[FrameOut]) -> Vec<f64> {
    let l = FRAME_LAYOUT;
    let mut out = vec![0.0f64; frames.len() * l.stride];
    for (f, o) in frames.iter().zip(out.chunks_exact_mut(l.stride)) {
        let mut put = |at: usize, values: &[f32]| {
            for (d, v) in o[at..at + values.len()].iter_mut().zip(values) {
                *d = *v as f64;
            }
        };
        put(l.joints, &f.joints);
        put(l.rotations, &f.rotations);
        put(l.ball, &f.ball);
        put(l.ball_rotation, &f.ball_rotation);
        put(l.ball_velocity, &f.ball_velocity);
        o[l.index] = f.index as f64;
        o[l.origin..l.origin + 2].copy_from_slice(&f.origin);
        o[l.contacts] = f.contacts as f64;
        o[l.ball_controlled] = f.ball_controlled as u8 as f64;
        o[l.skill] = f.skill.parse::<Skill>().map(|s| s.index()).unwrap_or(0) as f64;
    }
    out
}

/// Frames of controller snapshots a session keeps for splicing (3 s).
pub const SNAPSHOT_FRAMES: usize = 90;

/// Figures the HUD shows.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct SessionStats {
    /// Backend name.
    pub backend: String,
    /// Counters of the controller.
    pub counters: Counters,
    /// The last replan's timings.
    pub last_plan: Option<PlanTimings>,
    /// Median of the last 20 replans, ms.
    pub median_plan_ms: f64,
    /// Current speed command, m/s.
    pub speed: f32,
    /// Current skill.
    pub skill: String,
    /// Frames per plan now (k).
    pub replan_every: usize,
    /// What runs the networks: `packed <kernel>` (the CPU engine; `×n` when
    /// its products are split over n threads) or `burn`.
    pub engine: String,
    /// Denoising steps per replan now.
    pub steps: usize,
    /// Input changes that rewound the session to a frame not yet shown.
    pub splices: u64,
    /// Generated frames those rewinds replaced.
    pub replaced_frames: u64,
    /// Times the session moved to another device (a lost WebGPU device).
    pub backend_switches: u64,
    /// Replans stopped part-way by an input that made them stale ([`ReplanInterrupt`]).
    pub interrupted_plans: u64,
}

/// Timings of [`Session::bench_replans`], ms.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct BenchReport {
    /// Replans timed.
    pub reps: usize,
    /// Whether the guided steps ran.
    pub guided: bool,
    /// What runs the networks.
    pub engine: String,
    /// Median and 90th percentile of a whole replan.
    pub median_ms: f64,
    /// 90th percentile of a whole replan.
    pub p90_ms: f64,
    /// Median of the trajectory model (with its read).
    pub tgm_ms: f64,
    /// Median of each denoising step, in order.
    pub steps_ms: Vec<f64>,
    /// Median of the final read and decode.
    pub read_ms: f64,
}

fn median_p90(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    if v.is_empty() {
        return (0.0, 0.0);
    }
    (v[v.len() / 2], v[(v.len() * 9 / 10).min(v.len() - 1)])
}

/// A playground session.
pub struct Session {
    planner: Planner,
    controller: Controller,
    /// The controller as it was before each of the last frames it played
    /// (oldest first): what [`Session::splice`] rewinds to.
    snapshots: std::collections::VecDeque<Controller>,
    splices: u64,
    replaced_frames: u64,
    pacing: Pacing,
    backend: String,
    /// Times the session moved to another device (a lost WebGPU device).
    backend_switches: u64,
    last_plan: Option<PlanTimings>,
    /// The last 20 replans at the current steps.
    recent: Vec<PlanTimings>,
    /// A splice is waiting for the page: the next advance stops before it replans.
    deliver_before_replan: bool,
    /// Raised by the page's worker when an input arrives during a replan.
    interrupt: ReplanInterrupt,
    /// Replans stopped since the last accepted plan: after
    /// [`MAX_INTERRUPTS_IN_A_ROW`] the next one runs to the end whatever
    /// arrives, so a stream of inputs cannot starve the page.
    interrupts_in_a_row: u32,
    interrupted_plans: u64,
}

/// Time the page needs around the replan after a splice, ms: the steered
/// frames travel to the page, its request for the next frames back, the new
/// plan's frames to the page again, each waiting for the page's thread to be
/// free between two draws (up to ~100 ms each with software WebGL). Without
/// it the page ran out of frames for 0.3–0.4 s after most turns.
pub const SPLICE_MESSAGES_MS: f64 = 200.0;

/// Replans an input may stop one after the other before one must finish.
pub const MAX_INTERRUPTS_IN_A_ROW: u32 = 3;

/// A flag shared between the session and whoever receives the page's
/// inputs: raised when an input arrives while a replan runs, it stops that
/// replan at its next denoising step (the page's worker lets messages in
/// between the steps), so the input is applied, and the stale plan steered,
/// within one step instead of after the whole replan. The session lowers it
/// when it applies an input. After [`MAX_INTERRUPTS_IN_A_ROW`] stopped
/// replans the next one is not stopped.
#[derive(Clone, Debug, Default)]
pub struct ReplanInterrupt(Arc<AtomicBool>);

impl ReplanInterrupt {
    /// Asks the replan under way (if any) to stop at its next step.
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether a stop is asked for.
    pub fn is_requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    fn clear(&self) {
        self.0.store(false, Ordering::Relaxed);
    }
}

/// The sampler's pause in a session: yields to the page's event loop (the
/// worker's messages), then goes on unless an input asked to stop a replan
/// that may be stopped.
struct InputPause {
    interrupt: ReplanInterrupt,
    stoppable: bool,
}

impl Pause for InputPause {
    async fn go_on(&mut self) -> bool {
        if !self.stoppable {
            return true;
        }
        next_task().await;
        !self.interrupt.is_requested()
    }
}

/// Waits for the event loop's next task (`setTimeout(0)`), so the messages
/// that arrived meanwhile are handled.
#[cfg(target_arch = "wasm32")]
async fn next_task() {
    use wasm_bindgen::{JsCast, JsValue};
    let promise = js_sys::Promise::new(&mut |resolve, _reject| {
        let global = js_sys::global();
        let set_timeout = js_sys::Reflect::get(&global, &JsValue::from_str("setTimeout"))
            .ok()
            .and_then(|f| f.dyn_into::<js_sys::Function>().ok());
        let _ = match set_timeout {
            Some(f) => f.call2(&global, &resolve, &JsValue::from(0)),
            None => resolve.call0(&JsValue::NULL),
        };
    });
    let _ = wasm_bindgen_futures::JsFuture::from(promise).await;
}

/// Natively nothing else runs on the thread: nothing to wait for.
#[cfg(not(target_arch = "wasm32"))]
async fn next_task() {}

/// Frames between the one on screen when an input is handled and the first
/// one its splice replaces (the messages to and from the worker).
pub const MESSAGE_FRAMES: u64 = 2;

/// Parses a direction name (`up`, `up-right`, …) or an empty string/`none`.
pub fn parse_direction(name: &str) -> Result<Option<Direction8>, String> {
    let n = name.trim().to_ascii_lowercase();
    if n.is_empty() || n == "none" {
        return Ok(None);
    }
    serde_json::from_value(serde_json::Value::String(n.clone())).map(Some).map_err(|_| format!("unknown direction {name:?} (up, up-right, right, down-right, down, down-left, left, up-left)"))
}

impl Session {
    /// Loads both weight files onto `device` and starts from the standing motion.
    pub fn new(
        tgm: &[u8],
        mdm: &[u8],
        options: &SessionOptions,
        device: &Device,
        backend: &str,
    ) -> Result<Self, SessionError> {
        let mut g = GuidanceOptions::default();
        if let Some(s) = &options.guidance {
            g.schedule = s
                .parse::<GuidanceSchedule>()
                .map_err(SessionError::Options)?;
        }
        if let Some(v) = &options.gradient {
            g.variant = v.parse().map_err(SessionError::Options)?;
        }
        let mut popts = PlannerOptions {
            steps: options.steps,
            guidance: g,
            use_tgm: options.use_tgm,
            ..Default::default()
        };
        if let Some(scale) = options.skill_guidance {
            if !(0.0..=8.0).contains(&scale) {
                return Err(SessionError::Options(format!(
                    "skillGuidance must be 0–8 (1 is off), got {scale}"
                )));
            }
            popts.skill_guidance.scale = scale;
        }
        let planner = Planner::from_bytes(
            tgm,
            mdm,
            (options.tgm_sha256.as_deref(), options.mdm_sha256.as_deref()),
            device,
            popts,
        )?;
        let k = options.replan_every.unwrap_or(15);
        if !(1..=45).contains(&k) {
            return Err(SessionError::Options(format!(
                "replanEvery must be 1–45 frames, got {k}"
            )));
        }
        let mut controller = Controller::new(
            &StartMotion::standing(),
            planner.skeleton().clone(),
            ControllerOptions {
                replan_every: k,
                seed: options.seed,
                foot_lock: smg_runtime::FootLockOptions {
                    enabled: options.foot_lock,
                    ..Default::default()
                },
                ..Default::default()
            },
        );
        controller.set_replan_on_change(options.adaptive_replan);
        let pacing = Pacing::new(
            k,
            planner.trained_steps(),
            options.adaptive_steps && options.steps.is_none(),
            options.adaptive_replan,
        );
        Ok(Session {
            planner,
            controller,
            snapshots: std::collections::VecDeque::new(),
            splices: 0,
            replaced_frames: 0,
            pacing,
            backend: backend.to_string(),
            backend_switches: 0,
            last_plan: None,
            recent: Vec::new(),
            deliver_before_replan: false,
            interrupt: ReplanInterrupt::default(),
            interrupts_in_a_row: 0,
            interrupted_plans: 0,
        })
    }

    /// Moves the session to another device (after a lost WebGPU device, to
    /// the CPU): the models load again from the weight bytes onto `device`
    /// with the planner's current options (steps and guidance as paced);
    /// the controller, its queued plan and the played frames stay as they
    /// are, so play continues from the frame it reached. On an error the
    /// session keeps its old planner.
    pub fn switch_backend(
        &mut self,
        tgm: &[u8],
        mdm: &[u8],
        device: &Device,
        backend: &str,
    ) -> Result<(), SessionError> {
        let planner = Planner::from_bytes(tgm, mdm, (None, None), device, *self.planner.options())?;
        self.planner = planner;
        self.backend = backend.to_string();
        self.backend_switches += 1;
        // Timings from the old device say nothing about the new one.
        self.recent.clear();
        Ok(())
    }

    /// Sets the held direction (or none) and the skill by name.
    pub fn set_input(&mut self, direction: &str, skill: &str) -> Result<(), String> {
        let direction = parse_direction(direction)?;
        let skill: Skill = skill
            .parse()
            .map_err(|e: smg_core::skill::UnknownLabel| e.to_string())?;
        self.controller.set_input(ControlInput { direction, skill });
        Ok(())
    }

    /// Plays `n` frames, replanning whenever one is due (awaiting the device).
    pub async fn advance(&mut self, n: usize) -> Result<Vec<FrameOut>, SessionError> {
        let mut out = Vec::with_capacity(n);
        for _ in 0..n {
            if self.deliver_before_replan && !out.is_empty() && self.controller.needs_plan() {
                // Spliced: the page gets the steered frames now, the new plan next.
                break;
            }
            if self.snapshots.len() == SNAPSHOT_FRAMES {
                self.snapshots.pop_front();
            }
            let snapshot = self.controller.snapshot();
            self.snapshots.push_back(snapshot);
            if self.controller.needs_plan() {
                let req = self.controller.plan_request();
                let mut pause = InputPause {
                    interrupt: self.interrupt.clone(),
                    stoppable: self.interrupts_in_a_row < MAX_INTERRUPTS_IN_A_ROW,
                };
                let plan = match self.planner.plan_with_pause(&req, &mut pause).await {
                    Err(PlannerError::Interrupted) => {
                        // The input waiting is applied next (its splice
                        // steers the plan in play); this frame is not played.
                        self.snapshots.pop_back();
                        self.interrupted_plans += 1;
                        self.interrupts_in_a_row += 1;
                        break;
                    }
                    plan => plan?,
                };
                self.interrupts_in_a_row = 0;
                if self.recent.len() == 20 {
                    self.recent.remove(0);
                }
                self.recent.push(plan.timings.clone());
                self.last_plan = Some(plan.timings.clone());
                let _ = self.controller.accept(plan);
                self.repace()?;
            }
            let f = self.controller.advance();
            let globals = smg_core::forward_kinematics(self.planner.skeleton(), &f.state.pose);
            out.push(FrameOut {
                index: f.index,
                joints: f.joints.iter().flat_map(|j| j.to_array()).collect(),
                rotations: globals
                    .rotations
                    .iter()
                    .flat_map(|q| q.to_array())
                    .collect(),
                ball: f.state.ball_position.to_array(),
                ball_rotation: f.state.ball_rotation.to_array(),
                ball_velocity: f.state.ball_velocity.to_array(),
                contacts: f.state.contacts.to_bits(),
                origin: [f.origin.x, f.origin.y],
                skill: f.skill.name().to_string(),
                ball_controlled: f.ball_controlled,
            });
        }
        self.deliver_before_replan = false;
        Ok(out)
    }

    /// Sets the input as [`Session::set_input`] does, and makes it take
    /// effect just after `shown`, the frame on screen now, rather than after
    /// every frame already generated. The frames from `shown` +
    /// [`MESSAGE_FRAMES`] on are replaced: until a plan made with the new
    /// input can be ready ([`Session::splice_margin`] frames later) they come
    /// from the plan in play, turned towards the new arrows
    /// (`smg_runtime::steer`), and the next [`Session::advance`] returns them
    /// before it replans. Returns the index of the first replaced frame, or
    /// `None` when no generated frame lies that far ahead.
    pub fn set_input_at(
        &mut self,
        direction: &str,
        skill: &str,
        shown: u64,
    ) -> Result<Option<u64>, String> {
        let first = shown + MESSAGE_FRAMES;
        let replan_at = first + self.splice_margin();
        self.set_input_from(direction, skill, first, replan_at)
    }

    /// [`Session::set_input_at`] with the first replaced frame and the frame
    /// of the new plan given (the margin depends on measured replan times;
    /// this does not, so a test or a replay reproduces a session exactly).
    pub fn set_input_from(
        &mut self,
        direction: &str,
        skill: &str,
        first: u64,
        replan_at: u64,
    ) -> Result<Option<u64>, String> {
        let before = *self.controller.input();
        self.set_input(direction, skill)?;
        self.interrupt.clear();
        if *self.controller.input() == before {
            return Ok(None);
        }
        let input = *self.controller.input();
        let spliced = self.splice(first);
        // The rewound controller held the old input: give it the new one.
        self.controller.set_input(input);
        // With nothing generated to replace (the page is about to run out),
        // a stale plan that can be steered still gives steered frames now.
        let steer_now = spliced.is_none() && self.controller.steering_possible();
        if spliced.is_some() {
            // The page has frames up to `first`: the stale plan, steered,
            // fills the time until the new plan can be ready.
            self.controller.request_replan_at(replan_at);
        } else if steer_now {
            let next = self.controller.next_frame();
            self.controller
                .request_replan_at(next + replan_at.saturating_sub(first));
        } else {
            // Nothing to replace or steer: plan with the new input at once.
            self.controller.request_replan();
        }
        self.deliver_before_replan = spliced.is_some() || steer_now;
        Ok(spliced)
    }

    /// Frames from the first replaced frame to the first frame of the plan
    /// made with the new input: enough for that replan (1.25 median replans,
    /// for the slower ones) and for the round trips around it
    /// ([`SPLICE_MESSAGES_MS`]). The time the input waited in the worker's
    /// queue is not in it: the worker adds the frames played meanwhile to
    /// `shown` (web/src/worker.ts).
    pub fn splice_margin(&self) -> u64 {
        let frame_ms = 1000.0 / smg_core::FPS as f64;
        let ms = 1.25 * self.median_plan_ms() + SPLICE_MESSAGES_MS;
        ((ms / frame_ms).ceil() as u64).clamp(1, 28)
    }

    /// Rewinds to the state before frame `first` if that frame was generated
    /// and its snapshot is kept; returns `first` then, else `None`.
    pub fn splice(&mut self, first: u64) -> Option<u64> {
        let next = self.controller.next_frame();
        if first >= next {
            return None;
        }
        let pos = self
            .snapshots
            .iter()
            .position(|c| c.next_frame() == first)?;
        let restored = self.snapshots.drain(pos..).next()?;
        self.controller.restore(restored);
        self.splices += 1;
        self.replaced_frames += next - first;
        Some(first)
    }

    fn repace(&mut self) -> Result<(), SessionError> {
        let now = Pace {
            steps: self.planner.steps(),
            replan_every: self.controller.options().replan_every,
        };
        let median_ms = self.median_plan_ms();
        let steps_ms = median_p90(
            self.recent
                .iter()
                .map(|t| t.mdm_steps_ms.iter().sum())
                .collect(),
        )
        .0;
        let step_share = if median_ms > 0.0 {
            steps_ms / median_ms
        } else {
            0.0
        };
        let next = self.pacing.next(
            now,
            Timing {
                median_ms,
                step_share,
                samples: self.recent.len(),
            },
        );
        if next.steps != now.steps {
            let options = PlannerOptions {
                steps: Some(next.steps),
                ..*self.planner.options()
            };
            self.planner.set_options(options)?;
            // The old timings were for the old steps.
            self.recent.clear();
        }
        if next.replan_every != now.replan_every {
            self.controller.set_replan_every(next.replan_every);
        }
        Ok(())
    }

    /// Median of the recent replans, ms (0 before the first).
    fn median_plan_ms(&self) -> f64 {
        median_p90(self.recent.iter().map(|t| t.total_ms).collect()).0
    }

    /// The HUD's figures.
    pub fn stats(&self) -> SessionStats {
        SessionStats {
            backend: self.backend.clone(),
            counters: self.controller.counters().clone(),
            last_plan: self.last_plan.clone(),
            // Right after the steps change there is no timing at the new steps yet: show the last replan's.
            median_plan_ms: if self.recent.is_empty() {
                self.last_plan.as_ref().map_or(0.0, |p| p.total_ms)
            } else {
                self.median_plan_ms()
            },
            speed: self.controller.velocities().0.length(),
            skill: self.controller.input().skill.name().to_string(),
            replan_every: self.controller.options().replan_every,
            engine: self.engine(),
            steps: self.planner.steps(),
            splices: self.splices,
            replaced_frames: self.replaced_frames,
            backend_switches: self.backend_switches,
            interrupted_plans: self.interrupted_plans,
        }
    }

    /// The flag that stops a replan made stale by an input (see
    /// [`ReplanInterrupt`]); the page's worker raises it when an input
    /// arrives while [`Session::advance`] runs.
    pub fn interrupt(&self) -> ReplanInterrupt {
        self.interrupt.clone()
    }

    /// What runs the networks: `packed <kernel>` or `burn`.
    pub fn engine(&self) -> String {
        match (self.planner.packed_kernel(), smg_packed::threads()) {
            (Some(k), 1) => format!("packed {}", k.name()),
            (Some(k), n) => format!("packed {} ×{n}", k.name()),
            (None, _) => "burn".into(),
        }
    }

    /// Runs one replan from the current state and throws it away, so that the
    /// first real one does not pay for shader compilation (WebGPU) or
    /// first-touch allocations; the session's motion is not changed.
    pub async fn warm_up(&mut self) -> Result<f64, SessionError> {
        let req = self.controller.preview_request();
        let plan = self.planner.plan(&req).await?;
        Ok(plan.timings.total_ms)
    }

    /// Times `reps` replans from the current state (after 2 untimed ones),
    /// with or without the guided steps; the session's motion is not changed.
    pub async fn bench_replans(
        &mut self,
        reps: usize,
        guided: bool,
    ) -> Result<BenchReport, SessionError> {
        let saved = *self.planner.options();
        let mut opts = saved;
        if !guided {
            opts.guidance.schedule = GuidanceSchedule::NONE;
        }
        self.planner.set_options(opts)?;
        let mut runs = Vec::new();
        let mut failure = None;
        for i in 0..reps.clamp(1, 200) + 2 {
            let mut req = self.controller.preview_request();
            req.seed = i as u64;
            match self.planner.plan(&req).await {
                Ok(plan) if i >= 2 => runs.push(plan.timings),
                Ok(_) => {}
                Err(e) => {
                    failure = Some(e);
                    break;
                }
            }
        }
        self.planner.set_options(saved)?;
        if let Some(e) = failure {
            return Err(e.into());
        }
        let pick = |f: &dyn Fn(&PlanTimings) -> f64| median_p90(runs.iter().map(f).collect());
        let steps = runs.first().map_or(0, |r| r.mdm_steps_ms.len());
        Ok(BenchReport {
            reps: runs.len(),
            guided,
            engine: self.engine(),
            median_ms: pick(&|t| t.total_ms).0,
            p90_ms: pick(&|t| t.total_ms).1,
            tgm_ms: pick(&|t| t.tgm_ms).0,
            steps_ms: (0..steps)
                .map(|k| pick(&|t| t.mdm_steps_ms.get(k).copied().unwrap_or(0.0)).0)
                .collect(),
            read_ms: pick(&|t| t.read_ms).0,
        })
    }

    /// The last `seconds` of play as BVH text.
    pub fn export_bvh(&self, seconds: f32) -> String {
        let frames: Vec<_> = self.controller.recording().cloned().collect();
        let keep = ((seconds.max(0.0) * smg_core::FPS) as usize).min(frames.len());
        write_bvh(self.planner.skeleton(), &frames[frames.len() - keep..])
    }
}

/// Joints per frame in [`FrameOut::joints`].
pub const JOINTS: usize = JOINT_COUNT;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_frame_layout_tiles_the_stride_and_pack_frames_follows_it() {
        let l = FRAME_LAYOUT;
        let fields = [
            (l.index, 1),
            (l.origin, 2),
            (l.joints, JOINT_COUNT * 3),
            (l.rotations, JOINT_COUNT * 4),
            (l.ball, 3),
            (l.ball_rotation, 4),
            (l.ball_velocity, 3),
            (l.contacts, 1),
            (l.ball_controlled, 1),
            (l.skill, 1),
        ];
        let mut at = 0;
        for (offset, len) in fields {
            assert_eq!(offset, at, "fields in order, no gaps");
            at += len;
        }
        assert_eq!(at, l.stride);
        let frame = FrameOut {
            index: 7,
            joints: (0..72).map(|i| i as f32).collect(),
            rotations: (0..96).map(|i| -(i as f32)).collect(),
            ball: [1.0, 2.0, 3.0],
            ball_rotation: [0.0, 0.0, 0.0, 1.0],
            ball_velocity: [4.0, 5.0, 6.0],
            contacts: 5,
            origin: [10.0, 20.0],
            skill: "celebrate".into(),
            ball_controlled: true,
        };
        let packed = pack_frames(&[frame.clone(), frame]);
        assert_eq!(packed.len(), 2 * l.stride);
        let o = &packed[l.stride..];
        assert_eq!(o[l.index], 7.0);
        assert_eq!(&o[l.origin..l.origin + 2], &[10.0, 20.0]);
        assert_eq!(o[l.joints + 71], 71.0);
        assert_eq!(o[l.rotations + 95], -95.0);
        assert_eq!(o[l.ball_velocity + 2], 6.0);
        assert_eq!(o[l.contacts], 5.0);
        assert_eq!(o[l.ball_controlled], 1.0);
        assert_eq!(Skill::ALL[o[l.skill] as usize].name(), "celebrate");
    }
}
