//! The real-time controller: plays planned frames at 30 Hz, asks for a new
//! plan every k frames, blends each new plan in by inertialization, hands
//! the ball to the simulator when the model lets go of it, and keeps world
//! precision over long sessions by recentring.
//!
//! The controller itself never runs a network: [`Controller::plan_request`]
//! gives what a replan needs and [`Controller::accept`] takes the result, so
//! a replan can run synchronously ([`Controller::step_blocking`]), as an
//! async task, or in a Web Worker while frames keep playing.

use crate::foot_lock::{FootLock, FootLockOptions};
use crate::inertialize::{BlendState, Decay3, Inertializer, BLEND_TIME_S};
use crate::input::{ControlInput, InputState, Smoothing};
use crate::plan::{Plan, PlanRejection, PlannedFrame};
use crate::planner::{PlanRequest, Planner, PlannerError};
use crate::start::StartMotion;
use crate::steer::{plan_velocity, rotate_plan, steer_yaw, SteerOptions};
use glam::{DVec2, Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};
use smg_core::contact::ContactThresholds;
use smg_core::fk::forward_kinematics;
use smg_core::frame::BallEstimate;
use smg_core::FUTURE_FRAMES;
use smg_core::{
    FrameState, Skeleton, Skill, BALL_RADIUS, CONTROL_RADIUS, FPS, JOINT_COUNT, PAST_FRAMES,
};
use smg_physics::goal::{goal_of_tile, Goal, GOAL_WIDTH_M};
use smg_physics::{rolling_spin, BallParams, BallSim, BallState};
use std::collections::VecDeque;

/// Frames to wait after a discarded plan before asking again.
pub const RETRY_FRAMES: u64 = 5;

/// Frame time, seconds.
pub const DT: f32 = 1.0 / FPS;

/// Controller settings. Each field's default is [`ControllerOptions::default`]'s,
/// given in its doc comment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ControllerOptions {
    /// Frames played from each plan before the next replan (k; CAMDM: 15, range 4–30). Default 15.
    pub replan_every: usize,
    /// Seed of every plan's noise. Default 0.
    pub seed: u64,
    /// Ball simulator parameters. Default [`BallParams::grass`].
    pub ball: BallParams,
    /// Distance from the local origin at which play coordinates are recentred, m. Default 32.
    pub recentre_radius_m: f32,
    /// Seconds of played frames kept for export. Default 120.
    pub record_seconds: f32,
    /// A ball skill with the ball free and out of reach for this long brings the ball back, s.
    /// Default 2.5.
    pub ball_return_s: f32,
    /// How far ahead of the pelvis a brought-back ball is placed, m. Default 0.35.
    pub ball_return_ahead_m: f32,
    /// While the model controls the ball, keep it on the ground; its
    /// horizontal position still comes from the model. Lifts then come from
    /// strikes alone. It was needed while the planned ball was b' / w_b, which
    /// floated at 0.5–0.8 m; the settled ball (`smg_core::ball_decode`) rolls
    /// at the data's 0.11 m, and without the rule foot sliding and missed
    /// contacts are lower (docs/results.md, Table 5). Default off.
    pub ball_on_ground: bool,
    /// The shoot-strike rule and the shot assist.
    pub shot: ShotOptions,
    /// How far (horizontally) the free ball may be from where a plan puts the
    /// controlled ball for the model to take it over, m (infinite: the model
    /// takes any ball). Default 0.75.
    pub acquire_radius_m: f32,
    /// How far (horizontally) from the root the model's ball may be and stay
    /// the model's, m; beyond it the simulator takes the ball on with its
    /// played velocity. Near the 2 m control radius w_b and b' are both near 0,
    /// so the ball's direction is noise: a "controlled" ball hopped round the
    /// player at 50–110 m/s. Default 1.6 (w_b 0.2; the best of 1.5–1.8 on
    /// `smg eval`, docs/results.md).
    pub release_radius_m: f32,
    /// Keep every joint above the ground: when the model puts one below
    /// [`GROUND_TOLERANCE_M`], the whole body is lifted at once by the
    /// difference, and the lift eases back out over [`BLEND_TIME_S`]. Default on.
    pub ground_contact: bool,
    /// Turning the plan in play towards the arrows until a plan made with
    /// them arrives ([`crate::steer`]).
    pub steer: SteerOptions,
    /// Holding planted feet in place ([`crate::foot_lock`]). Default on.
    pub foot_lock: FootLockOptions,
    /// How the arrows become the target velocity ([`Smoothing::default`]).
    pub smoothing: Smoothing,
}

impl Default for ControllerOptions {
    fn default() -> Self {
        ControllerOptions {
            replan_every: 15,
            seed: 0,
            ball: BallParams::grass(),
            recentre_radius_m: 32.0,
            record_seconds: 120.0,
            ball_return_s: 2.5,
            ball_return_ahead_m: 0.35,
            ball_on_ground: false,
            shot: ShotOptions::default(),
            acquire_radius_m: 0.75,
            release_radius_m: 1.6,
            ground_contact: true,
            steer: SteerOptions::default(),
            foot_lock: FootLockOptions::default(),
            smoothing: Smoothing::default(),
        }
    }
}

/// The shoot-strike rule (in the shoot skill, a foot that meets the ball at
/// a kick's speed hands it to the simulator at shot speed; once the shot has
/// been held as long as the data's run-ups, a stride's speed will do) and the shot assist (as
/// football games have: a shot aimed near a goal in range goes inside its
/// posts). Each field's default is given in its doc comment.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct ShotOptions {
    /// A foot faster than this within `reach_m` of the ball strikes it, m/s
    /// (infinite: no strike rule at all, a shot leaves at the model's ball speed).
    /// Default 8: a kick's swing. A dribbling stride's swing foot, which
    /// passes a ball kept at the feet, moves at up to about twice the body's
    /// speed (4–7 m/s at 2–3.5 m/s); such a foot strikes only after
    /// `late_after_s`.
    pub foot_speed_mps: f32,
    /// After the shoot skill has been held this long, s, a foot faster than
    /// `late_foot_speed_mps` strikes too (infinite: never). Default 0, so a
    /// stride's speed strikes from the first frame: the shipped (v3) motion
    /// model dribbles its ball at its feet, so the ball leaves on the first
    /// step after the key (0.1 s on the page). A wait of 2 s gives the model's
    /// own run-up and kick time, which the evaluation's shoot windows reward
    /// (skill accuracy on 36 clips 69 % against 59 % at 0 s and 1 s), but the
    /// page's shot then leaves 2 s after the key (docs/results.md, "The
    /// continuity correction re-judged, and the strike's wait on 36 clips").
    pub late_after_s: f32,
    /// The strike's foot speed after `late_after_s`, m/s. Default 2.5.
    pub late_foot_speed_mps: f32,
    /// Whether the foot's speed is measured against the pelvis's (a running
    /// stride's swing foot moves at about the body's speed relative to the
    /// pelvis, a kick's far faster) rather than against the ground. Default off.
    pub relative_to_pelvis: bool,
    /// Strike reach, foot joint to ball centre, m. Default 0.3.
    pub reach_m: f32,
    /// Launch speed per m/s of foot speed. Default 6.
    pub speed_per_foot_speed: f32,
    /// Slowest launch, m/s. Default 15.
    pub min_speed_mps: f32,
    /// Fastest launch, m/s. Default 32.
    pub max_speed_mps: f32,
    /// Launch elevation above the ground, degrees. Default 10.
    pub elevation_deg: f32,
    /// How much of the direction comes from the swing of the foot; the rest
    /// is the player's aim (the held arrow, or the facing). Default 0.2.
    pub foot_share: f32,
    /// Shots aimed near a goal within range go inside its posts
    /// ([`Controller`]'s `assist_towards_goal`; false: where the arrow and the foot send them).
    /// Default on.
    pub assist: bool,
    /// Assist: the farthest a shot may be from the goal's centre, m. Default 35.
    pub assist_range_m: f32,
    /// Assist: the widest angle between the aim and the goal's centre, degrees. Default 25.
    pub assist_angle_deg: f32,
    /// The shot's approach: while the shoot skill waits for its strike with
    /// no arrow held and the ball it dribbled is farther from the root than
    /// `approach_from_m`, the plans walk the player to it at this speed, m/s
    /// (0: off; the plans stop where the arrows were let go). Default 2: a
    /// player let go of the arrows at a sprint with the ball 0.8 m ahead and
    /// pressed Shoot; the plans stopped him short of it and no foot reached it
    /// (a native replay of the page's splice: 4 of 10 such shots were lost
    /// with 2 denoising steps).
    pub approach_speed_mps: f32,
    /// The approach starts beyond this horizontal distance, root to ball, m.
    /// Default 0.5 (a ball at the feet is shot from where the player stands).
    pub approach_from_m: f32,
}

impl Default for ShotOptions {
    fn default() -> Self {
        ShotOptions {
            foot_speed_mps: 8.0,
            late_after_s: 0.0,
            late_foot_speed_mps: 2.5,
            relative_to_pelvis: false,
            reach_m: 0.3,
            speed_per_foot_speed: 6.0,
            min_speed_mps: 15.0,
            max_speed_mps: 32.0,
            elevation_deg: 10.0,
            foot_share: 0.2,
            assist: true,
            assist_range_m: 35.0,
            assist_angle_deg: 25.0,
            approach_speed_mps: 2.0,
            approach_from_m: 0.5,
        }
    }
}

/// Recentres remembered for plans still being made (one comes at most every
/// few seconds, a plan in well under one).
const KEPT_RECENTRES: usize = 4;

/// How far below the ground a joint centre may go before the body is lifted, m.
pub const GROUND_TOLERANCE_M: f32 = 0.02;

/// Running counts of what the controller did.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "camelCase")]
pub struct Counters {
    /// Frames played.
    pub frames: u64,
    /// Plans requested.
    pub requested: u64,
    /// Plans accepted.
    pub accepted: u64,
    /// Plans discarded by the safety check (NaN/Inf, exploding values) or as stale.
    pub rejected: u64,
    /// The last reason a plan was discarded.
    pub last_rejection: Option<String>,
    /// Frames played with no plan frame left (the last pose held).
    pub starved: u64,
    /// Times the ball was brought back to the player.
    pub ball_returns: u64,
    /// Times play coordinates were recentred.
    pub recentred: u64,
    /// Shots struck (the ball handed to the simulator at shot speed).
    pub shots: u64,
    /// Goals: the whole ball over a goal line, between the posts, under the bar.
    pub goals: u64,
    /// Times the free ball hit a post or the crossbar.
    pub woodwork: u64,
    /// Launch speed of the last shot, m/s (0 before the first).
    pub last_shot_mps: f32,
    /// Frames whose plan was turned towards new arrows ([`crate::steer`]).
    pub steered_frames: u64,
    /// Frames where the played ball moved faster than [`BALL_JUMP_MPS`]
    /// (no kick reaches it: the ball was moved, not played).
    pub ball_jumps: u64,
    /// The last such frame: index, speed, who drove the ball and from where.
    pub last_ball_jump: Option<String>,
}

/// A played ball faster than this, m/s, was moved rather than kicked: the
/// fastest strike is 32 m/s ([`ShotOptions::max_speed_mps`]) and a free ball
/// only slows down.
pub const BALL_JUMP_MPS: f32 = 45.0;

/// One played frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlayedFrame {
    /// Frame number since the start.
    pub index: u64,
    /// Pose, ball and contacts in play coordinates (world = play + origin).
    pub state: FrameState,
    /// Joint positions, play coordinates.
    pub joints: Vec<Vec3>,
    /// World position of the play origin (x, z), metres, f64.
    pub origin: DVec2,
    /// Whether the model drives the ball this frame (else the simulator).
    pub ball_controlled: bool,
    /// The skill being played.
    pub skill: Skill,
}

impl PlayedFrame {
    /// The root in world coordinates, f64.
    pub fn world_root(&self) -> glam::DVec3 {
        let r = self.state.pose.root.as_dvec3();
        glam::DVec3::new(r.x + self.origin.x, r.y, r.z + self.origin.y)
    }

    /// The ball centre in world coordinates, f64.
    pub fn world_ball(&self) -> glam::DVec3 {
        let b = self.state.ball_position.as_dvec3();
        glam::DVec3::new(b.x + self.origin.x, b.y, b.z + self.origin.y)
    }
}

#[derive(Clone)]
struct ActivePlan {
    plan: Plan,
}

impl ActivePlan {
    fn frame(&self, index: u64) -> Option<&PlannedFrame> {
        index
            .checked_sub(self.plan.first_frame)
            .and_then(|i| self.plan.frames.get(i as usize))
    }
}

/// The controller. Cloning it snapshots the whole state, so a session can
/// rewind to a frame it generated but has not shown yet.
#[derive(Clone)]
pub struct Controller {
    options: ControllerOptions,
    skeleton: Skeleton,
    input: InputState,
    control: ControlInput,
    history: VecDeque<FrameState>,
    joints: [Vec3; JOINT_COUNT],
    record: VecDeque<PlayedFrame>,
    plan: Option<ActivePlan>,
    inertia: Inertializer,
    ball_jump: Option<(Decay3, f32)>,
    ball: BallSim,
    ball_controlled: bool,
    ball_free_s: f32,
    origin: DVec2,
    /// The last few recentres: the first frame played in the new
    /// coordinates and the shift, so a plan asked for before one (and
    /// arriving after it) is moved with the rest.
    recentres: VecDeque<(u64, Vec3)>,
    frame: u64,
    counters: Counters,
    velocity_override: Option<Vec2>,
    replan_on_change: bool,
    replan_now: bool,
    shot_flight_s: f32,
    /// How long the shoot skill has been held, s (0 in any other skill).
    shoot_held_s: f32,
    retry_at: u64,
    /// The frame the arrows last changed at, while the plan in play is older.
    steer_since: Option<u64>,
    /// How far the stale plan has been turned since then, radians.
    steered_rad: f32,
    /// How long the free ball has been in a goal, s (0 when it is not).
    in_goal_s: f32,
    /// Metres the body is lifted to keep its joints above the ground.
    ground_lift: f32,
    /// Which feet are held where they planted.
    foot_lock: FootLock,
}

/// Seconds a scored ball rests in the net before a new one is placed at the
/// player's feet.
pub const GOAL_RESTART_S: f32 = 1.5;

fn horizontal_distance(a: Vec3, b: Vec3) -> f32 {
    Vec2::new(a.x - b.x, a.z - b.z).length()
}

/// Moves a plan's frames and trajectory by `-shift` (a recentre).
fn shift_plan(plan: &mut Plan, shift: Vec3) {
    for f in plan.frames.iter_mut() {
        f.pose.root -= shift;
        if let BallEstimate::Controlled { position } = &mut f.ball {
            *position -= shift;
        }
    }
    for t in plan.trajectory.iter_mut() {
        t.position -= Vec2::new(shift.x, shift.z);
    }
}

fn blend_state(pose: &smg_core::Pose, ball: Vec3) -> BlendState {
    BlendState {
        pose: pose.clone(),
        ball,
    }
}

impl Controller {
    /// A controller starting from `start` (its last frame becomes frame 0's past).
    pub fn new(start: &StartMotion, skeleton: Skeleton, options: ControllerOptions) -> Self {
        let mut history: VecDeque<FrameState> = start
            .frames
            .iter()
            .rev()
            .take(PAST_FRAMES)
            .rev()
            .cloned()
            .collect();
        let last = history.back().cloned().unwrap_or_else(|| FrameState {
            pose: smg_core::Pose::rest(Vec3::new(0.0, 0.9, 0.0)),
            ball_position: Vec3::new(0.0, BALL_RADIUS, 0.3),
            ball_velocity: Vec3::ZERO,
            ball_rotation: Quat::IDENTITY,
            contacts: Default::default(),
        });
        while history.len() < PAST_FRAMES {
            history.push_front(last.clone());
        }
        let joints = forward_kinematics(&skeleton, &last.pose).positions;
        let ball = BallSim::new(
            options.ball,
            BallState {
                position: last.ball_position,
                velocity: last.ball_velocity,
                spin: rolling_spin(last.ball_velocity, options.ball.radius),
                rotation: last.ball_rotation,
            },
        );
        let mut input = InputState::default();
        input.smoothing = options.smoothing;
        Controller {
            options,
            skeleton,
            input,
            control: ControlInput::default(),
            history,
            joints,
            record: VecDeque::new(),
            plan: None,
            inertia: Inertializer::default(),
            ball_jump: None,
            ball,
            ball_controlled: true,
            ball_free_s: 0.0,
            in_goal_s: 0.0,
            ground_lift: 0.0,
            foot_lock: FootLock::default(),
            origin: DVec2::ZERO,
            recentres: VecDeque::new(),
            frame: 0,
            counters: Counters::default(),
            velocity_override: None,
            replan_on_change: false,
            replan_now: false,
            shot_flight_s: 0.0,
            shoot_held_s: 0.0,
            retry_at: 0,
            steer_since: None,
            steered_rad: 0.0,
        }
    }

    /// The options.
    pub fn options(&self) -> &ControllerOptions {
        &self.options
    }

    /// Changes k, the frames played from each plan before the next replan (1–45).
    pub fn set_replan_every(&mut self, k: usize) {
        self.options.replan_every = k.clamp(1, 45);
    }

    /// Sets what the user holds and selects (applies from the next frame).
    pub fn set_input(&mut self, input: ControlInput) {
        if self.replan_on_change && input != self.control {
            self.replan_now = true;
        }
        if input.direction != self.control.direction {
            self.steer_since = Some(self.frame);
            self.steered_rad = 0.0;
        }
        self.control = input;
    }

    /// The whole state except the export recording: what a session keeps
    /// per generated frame to rewind to (the recording would make each copy
    /// megabytes).
    pub fn snapshot(&mut self) -> Controller {
        let record = std::mem::take(&mut self.record);
        let copy = self.clone();
        self.record = record;
        copy
    }

    /// Rewinds to a [`Controller::snapshot`], keeping the recording of the
    /// frames played before it.
    pub fn restore(&mut self, snapshot: Controller) {
        let mut record = std::mem::take(&mut self.record);
        record.retain(|f| f.index < snapshot.frame);
        *self = snapshot;
        self.record = record;
    }

    /// Replan at the next frame, whatever k says (after a rewind, so the
    /// frames from here on are planned with the input now held).
    pub fn request_replan(&mut self) {
        self.replan_now = true;
        self.retry_at = 0;
    }

    /// Replan at frame `at` whatever k says, playing the plan in play until
    /// then (turned towards new arrows, [`crate::steer`]); at the plan's last
    /// frame at the latest, so no frame starves.
    pub fn request_replan_at(&mut self, at: u64) {
        let last = self
            .plan
            .as_ref()
            .map(|p| p.plan.first_frame + p.plan.frames.len() as u64 - 1)
            .unwrap_or(self.frame);
        self.replan_now = true;
        self.retry_at = at.min(last).max(self.frame);
    }

    /// Replan at the next frame whenever the input changes, rather than at
    /// the next k-frame boundary (lower latency when replans are slow and k is large).
    pub fn set_replan_on_change(&mut self, on: bool) {
        self.replan_on_change = on;
    }

    /// Drives the trajectory with an exact target velocity (world x, z) instead
    /// of the arrows' speed curve: the evaluation replays held-out control
    /// signals this way. `None` returns to the arrows.
    pub fn set_velocity_override(&mut self, velocity: Option<Vec2>) {
        self.velocity_override = velocity.filter(|v| v.is_finite());
    }

    /// The input in use.
    pub fn input(&self) -> &ControlInput {
        &self.control
    }

    /// The smoothed target velocity and the commanded one, world (x, z).
    pub fn velocities(&self) -> (Vec2, Vec2) {
        (self.input.velocity(), self.input.command())
    }

    /// Counts so far.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// The world position of the play origin.
    pub fn origin(&self) -> DVec2 {
        self.origin
    }

    /// The index of the next frame to play.
    pub fn next_frame(&self) -> u64 {
        self.frame
    }

    /// The current plan's trajectory condition (play coordinates), if any.
    pub fn planned_trajectory(&self) -> Option<&[smg_core::TrajSample]> {
        self.plan.as_ref().map(|p| p.plan.trajectory.as_slice())
    }

    /// The played frames kept for export, oldest first.
    pub fn recording(&self) -> impl Iterator<Item = &PlayedFrame> {
        self.record.iter()
    }

    /// Whether a new plan is due: none yet, or k frames played from the current one.
    pub fn needs_plan(&self) -> bool {
        if self.frame < self.retry_at {
            return false;
        }
        match &self.plan {
            None => true,
            Some(p) => {
                self.replan_now
                    || self.frame >= p.plan.first_frame + self.options.replan_every as u64
            }
        }
    }

    /// What the next replan needs (call when [`Controller::needs_plan`]).
    pub fn plan_request(&mut self) -> PlanRequest {
        let req = self.preview_request();
        self.counters.requested += 1;
        self.replan_now = false;
        req
    }

    /// The request [`Controller::plan_request`] would make now, without
    /// counting it (benchmarks replan from it and leave the session as it was).
    pub fn preview_request(&self) -> PlanRequest {
        let seed = self.options.seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (self.counters.requested + 1).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let velocity_override = self
            .velocity_override
            .or_else(|| self.shot_approach_velocity());
        PlanRequest {
            skill: self.control.skill,
            past: self.history.iter().cloned().collect(),
            target_velocity: velocity_override.unwrap_or(self.input.velocity()),
            command_velocity: velocity_override.unwrap_or(self.input.command()),
            future_velocity: match velocity_override {
                Some(_) => Vec::new(),
                None => self
                    .input
                    .preview_velocities(&self.control, FUTURE_FRAMES, DT),
            },
            seed,
            first_frame: self.frame,
            shot_in_flight: self.shot_flight_s > 0.0,
            arrows_changed: self.steer_since.is_some() && velocity_override.is_none(),
        }
    }

    /// The shot's approach ([`ShotOptions::approach_speed_mps`]): towards the
    /// ball, m/s, while the shoot skill waits for its strike with no arrow
    /// held and the dribbled ball is out of the feet's reach; `None` otherwise.
    fn shot_approach_velocity(&self) -> Option<Vec2> {
        let shot = &self.options.shot;
        let waiting = self.control.skill == Skill::Shoot
            && self.control.direction.is_none()
            && self.shot_flight_s <= 0.0
            && self.ball_controlled;
        let speed_mps = shot.approach_speed_mps;
        if !waiting || !speed_mps.is_finite() || speed_mps <= 0.0 {
            return None;
        }
        let root = self.joints[smg_core::skeleton::joint::PELVIS];
        let ball = self.ball.state.position;
        let to_ball = Vec2::new(ball.x - root.x, ball.z - root.z);
        let distance_m = to_ball.length();
        (distance_m > shot.approach_from_m && distance_m <= self.options.release_radius_m)
            .then(|| to_ball / distance_m * speed_mps)
    }

    /// Takes a finished plan. A plan with NaN/Inf or exploding values, or one
    /// that no longer reaches the next frame, is discarded (counted) and the
    /// current plan plays on.
    pub fn accept(&mut self, mut plan: Plan) -> Result<(), PlanRejection> {
        for &(from_frame, shift) in &self.recentres {
            if plan.first_frame < from_frame {
                shift_plan(&mut plan, shift);
            }
        }
        let last = self
            .history
            .back()
            .map(|f| f.pose.root)
            .unwrap_or(Vec3::ZERO);
        // The frame of the plan that plays now: a plan that took a while
        // to make starts that many frames in.
        let i = self.frame.saturating_sub(plan.first_frame) as usize;
        let check = plan.validate(i, last);
        if let Err(e) = check {
            // Try again in a few frames rather than on every frame.
            self.retry_at = self.frame + RETRY_FRAMES;
            self.counters.rejected += 1;
            self.counters.last_rejection = Some(e.to_string());
            return Err(e);
        }
        let played = self.history.back().cloned();
        if let Some(played) = played {
            let source_prev = blend_state(&played.pose, played.ball_position);
            let source = match self.current_target() {
                Some(t) => self.inertia.peek(&t),
                None => source_prev.clone(),
            };
            let target = self.target_of(&plan.frames[i]);
            let target_prev = if i > 0 {
                self.target_of(&plan.frames[i - 1])
            } else {
                source_prev.clone()
            };
            self.inertia = Inertializer::start(
                &source,
                &source_prev,
                &target,
                &target_prev,
                DT,
                BLEND_TIME_S,
            );
        }
        self.counters.accepted += 1;
        if self
            .steer_since
            .is_some_and(|since| plan.first_frame >= since)
        {
            self.steer_since = None;
        }
        self.plan = Some(ActivePlan { plan });
        Ok(())
    }

    fn target_of(&self, f: &PlannedFrame) -> BlendState {
        let ball = match f.ball {
            BallEstimate::Controlled { position } if f.control_weight > 0.0 => position,
            _ => self.ball.state.position,
        };
        blend_state(&f.pose, ball)
    }

    fn current_target(&self) -> Option<BlendState> {
        self.plan
            .as_ref()
            .and_then(|p| p.frame(self.frame))
            .map(|f| self.target_of(f))
    }

    /// Plays one frame (1/30 s).
    pub fn advance(&mut self) -> PlayedFrame {
        self.input.update(&self.control, DT);
        self.steer_stale_plan();
        let skill = self.control.skill;
        let planned = self
            .plan
            .as_ref()
            .and_then(|p| p.frame(self.frame))
            .cloned();
        let last = self.history.back().cloned();
        self.shot_flight_s = (self.shot_flight_s - DT).max(0.0);
        let in_flight = self.shot_flight_s > 0.0;
        self.shoot_held_s = if skill == Skill::Shoot {
            self.shoot_held_s + DT
        } else {
            0.0
        };
        let (target, model_ball, model_ball_velocity) = match &planned {
            Some(f) => {
                // The model takes the ball only where the ball is: a plan that
                // puts it at the feet while it rolls away after a shot would
                // pull it back through the air.
                let reachable = match f.ball {
                    BallEstimate::Controlled { position } => {
                        (self.ball_controlled
                            || horizontal_distance(position, self.ball.state.position)
                                <= self.options.acquire_radius_m)
                            && horizontal_distance(position, f.pose.root)
                                <= self.options.release_radius_m
                    }
                    BallEstimate::Free => false,
                };
                let controlled =
                    reachable && f.control_weight > 0.0 && skill.has_ball() && !in_flight;
                (self.target_of(f), controlled, f.ball_velocity)
            }
            None => {
                self.counters.starved += 1;
                let l = last.clone().expect("history is never empty");
                (
                    blend_state(&l.pose, self.ball.state.position),
                    false,
                    Vec3::ZERO,
                )
            }
        };
        let blended = self.inertia.apply(&target, DT);
        let pose = blended.pose;

        // The ball: the model's while it controls it, the simulator's otherwise.
        let prev_ball = self.ball.state.position;
        let returns_before = self.counters.ball_returns;
        if model_ball {
            let mut p = blended.ball;
            if self.ball_controlled != model_ball {
                // Taken over from the simulator: the blend's ball offset was
                // built while the simulator had the ball, so start from the
                // plan's own ball and fade from the played one to it.
                self.inertia.clear_ball();
                p = target.ball;
                self.ball_jump = Some((Decay3::new(prev_ball - p, Vec3::ZERO, BLEND_TIME_S), 0.0));
            }
            if let Some((d, t)) = &mut self.ball_jump {
                p += d.at(*t);
                *t += DT;
            }
            p.y = if self.options.ball_on_ground {
                self.options.ball.radius
            } else {
                p.y.max(self.options.ball.radius)
            };
            let v = (p - prev_ball) / DT;
            self.ball.state.position = p;
            self.ball.state.velocity = v;
            self.ball.state.spin = rolling_spin(v, self.options.ball.radius);
            self.ball_free_s = 0.0;
        } else {
            if self.ball_controlled && planned.is_some() {
                // Released this frame: keep the faster of the played and the predicted velocity (a strike).
                let played_v = self.ball.state.velocity;
                let v = if model_ball_velocity.length() > played_v.length() && skill.has_ball() {
                    model_ball_velocity
                } else {
                    played_v
                };
                self.ball.kick(v, rolling_spin(v, self.options.ball.radius));
            }
            let goal = self.goal_in_play();
            let contact = self.ball.advance_with_goal(DT, &goal);
            if contact.post || contact.crossbar {
                self.counters.woodwork += 1;
            }
            if contact.in_goal {
                if self.in_goal_s == 0.0 {
                    self.counters.goals += 1;
                }
                self.in_goal_s += DT;
            } else {
                self.in_goal_s = 0.0;
            }
            self.ball_jump = None;
            self.ball_free_s += DT;
            let far = horizontal_distance(self.ball.state.position, pose.root) > CONTROL_RADIUS;
            // After a goal the ball rests in the net a moment, then a new one
            // is placed at the player's feet (play restarts without a teleport).
            let restart = self.in_goal_s > GOAL_RESTART_S;
            if skill.has_ball()
                && (far || restart)
                && (self.ball_free_s > self.options.ball_return_s || restart)
            {
                self.in_goal_s = 0.0;
                let fwd = pose.rotations[0] * Vec3::Z;
                let fwd = Vec3::new(fwd.x, 0.0, fwd.z)
                    .try_normalize()
                    .unwrap_or(Vec3::Z);
                // Played to the feet: rolling with the player, so that a
                // running player meets it where the next plan (asked for
                // now) puts the model's ball.
                let run = self.input.velocity();
                let velocity = Vec3::new(run.x, 0.0, run.y);
                self.ball.state = BallState {
                    position: pose.root * Vec3::new(1.0, 0.0, 1.0)
                        + fwd * self.options.ball_return_ahead_m
                        + Vec3::Y * self.options.ball.radius,
                    velocity,
                    spin: rolling_spin(velocity, self.options.ball.radius),
                    rotation: self.ball.state.rotation,
                };
                self.ball_free_s = 0.0;
                self.counters.ball_returns += 1;
                self.replan_now = true;
            }
        }
        let jump_mps = self.ball.state.velocity.length();
        if jump_mps > BALL_JUMP_MPS && returns_before == self.counters.ball_returns {
            self.counters.ball_jumps += 1;
            self.counters.last_ball_jump = Some(format!(
                "frame {}: {jump_mps:.1} m/s, {} ball ({} before), {:.2} m from the root, skill {}, plan frame {}",
                self.frame,
                if model_ball { "model" } else { "simulator" },
                if self.ball_controlled { "model" } else { "simulator" },
                horizontal_distance(self.ball.state.position, pose.root),
                skill.name(),
                match &planned {
                    Some(f) => format!("{:?} w_b {:.2}", f.ball, f.control_weight),
                    None => "none".into(),
                },
            ));
        }
        self.ball_controlled = model_ball;
        let spin = self.ball.state.spin;
        self.ball.state.rotation =
            (Quat::from_scaled_axis(spin * DT) * self.ball.state.rotation).normalize();

        let mut pose = pose;
        let mut joints = forward_kinematics(&self.skeleton, &pose).positions;
        if self.options.ground_contact {
            let lowest = joints.iter().map(|j| j.y).fold(f32::INFINITY, f32::min);
            let needed = (-GROUND_TOLERANCE_M - lowest).max(0.0);
            let eased = self.ground_lift * (-DT / BLEND_TIME_S).exp();
            self.ground_lift = needed.max(eased);
            if self.ground_lift > 0.0 {
                pose.root.y += self.ground_lift;
                for j in joints.iter_mut() {
                    j.y += self.ground_lift;
                }
            }
        }
        if skill == Skill::Shoot && !in_flight {
            self.try_strike(&joints, &pose);
        }
        let ball_pos = self.ball.state.position;
        let contacts = ContactThresholds::default().label(
            &joints,
            &self.joints,
            skill.has_ball().then_some(ball_pos),
        );
        let state = FrameState {
            pose,
            ball_position: ball_pos,
            ball_velocity: self.ball.state.velocity,
            ball_rotation: self.ball.state.rotation,
            contacts,
        };
        self.joints = joints;
        self.history.push_back(state.clone());
        // Foot locking changes what is played, not what the model sees: the
        // next plan's past stays the model's own motion (locked pasts, tried
        // first, slid more: 0.46 against 0.35 on `smg eval`).
        let (state, joints) = if self.options.foot_lock.enabled {
            let mut shown = state;
            let global =
                self.foot_lock
                    .apply(&self.options.foot_lock, &self.skeleton, &mut shown.pose, DT);
            (shown, global.positions)
        } else {
            (state, joints)
        };
        while self.history.len() > PAST_FRAMES {
            self.history.pop_front();
        }
        let played = PlayedFrame {
            index: self.frame,
            state,
            joints: joints.to_vec(),
            origin: self.origin,
            // After a strike on this frame the ball is the simulator's (the
            // frame carries the shot's velocity).
            ball_controlled: self.ball_controlled,
            skill,
        };
        self.record.push_back(played.clone());
        let keep = (self.options.record_seconds * FPS).max(1.0) as usize;
        while self.record.len() > keep {
            self.record.pop_front();
        }
        self.frame += 1;
        self.counters.frames += 1;
        self.maybe_recentre();
        played
    }

    /// The plan in play's frame index and direction of travel (m/s), while
    /// it is older than the last change of the arrows and steering is on;
    /// `None` otherwise.
    fn stale_plan_velocity(&self) -> Option<(usize, Vec2)> {
        let o = self.options.steer;
        if !o.enabled || self.steer_since.is_none() || self.velocity_override.is_some() {
            return None;
        }
        let p = self.plan.as_ref()?;
        let i = self.frame.checked_sub(p.plan.first_frame)? as usize;
        plan_velocity(&p.plan, i, o.lookahead_frames, DT).map(|v| (i, v))
    }

    /// Whether the plan in play would be steered on the next frame: the
    /// arrows changed since it was made, and it and the command move fast
    /// enough ([`SteerOptions::min_speed_mps`]).
    pub fn steering_possible(&self) -> bool {
        let min = self.options.steer.min_speed_mps;
        self.stale_plan_velocity()
            .is_some_and(|(_, v)| v.length() >= min && self.input.command().length() >= min)
    }

    /// Turns the rest of a plan made before the arrows changed towards the
    /// arrows' direction (the unsmoothed command), by at most the steering
    /// rate per frame and the steering total per plan.
    fn steer_stale_plan(&mut self) {
        let Some((i, v)) = self.stale_plan_velocity() else {
            return;
        };
        let o = self.options.steer;
        let left = (o.max_total_deg.to_radians() - self.steered_rad.abs()).max(0.0);
        let step = (o.max_rate_deg_per_s.to_radians() * DT).min(left);
        let yaw = steer_yaw(v, self.input.command(), o.min_speed_mps, step);
        let Some(p) = self.plan.as_mut().filter(|_| yaw != 0.0) else {
            return;
        };
        let pivot = p.plan.frames[i].pose.root;
        rotate_plan(&mut p.plan, i, pivot, yaw);
        let heading = plan_velocity(&p.plan, i, o.lookahead_frames, DT);
        self.steered_rad += yaw;
        self.counters.steered_frames += 1;
        if let Some(h) = heading {
            self.input.catch_up_heading(h);
        }
    }

    /// The foot speed that strikes the ball now, m/s: a kick's, or a
    /// stride's once the shot has been held past [`ShotOptions::late_after_s`].
    fn strike_threshold_mps(&self) -> f32 {
        let shot = &self.options.shot;
        if shot.foot_speed_mps.is_finite() && self.shoot_held_s >= shot.late_after_s {
            shot.foot_speed_mps.min(shot.late_foot_speed_mps)
        } else {
            shot.foot_speed_mps
        }
    }

    /// A strike: the fastest foot joint within reach of the ball, moving faster
    /// than the threshold ([`Controller::strike_threshold_mps`]), launches it at 6 × its speed (15–32 m/s) towards
    /// the held arrow (or the facing), a fifth of the way to the foot's
    /// horizontal direction, 10° up, with backspin; the simulator flies it for 3 s before the model may
    /// take the ball again.
    fn try_strike(&mut self, joints: &[Vec3; JOINT_COUNT], pose: &smg_core::Pose) {
        use smg_core::skeleton::joint;
        let ball = self.ball.state.position;
        let pelvis_v = (joints[joint::PELVIS] - self.joints[joint::PELVIS]) / DT;
        let threshold_mps = self.strike_threshold_mps();
        let mut best: Option<(f32, Vec3)> = None;
        for j in [joint::L_ANKLE, joint::R_ANKLE, joint::L_FOOT, joint::R_FOOT] {
            let v = (joints[j] - self.joints[j]) / DT;
            let speed = if self.options.shot.relative_to_pelvis {
                (v - pelvis_v).length()
            } else {
                v.length()
            };
            if (joints[j] - ball).length() < self.options.shot.reach_m
                && speed > threshold_mps
                && best.is_none_or(|(s, _)| speed > s)
            {
                best = Some((speed, v));
            }
        }
        let Some((speed, v)) = best else { return };
        let facing = pose.rotations[0] * Vec3::Z;
        let facing = Vec3::new(facing.x, 0.0, facing.z)
            .try_normalize()
            .unwrap_or(Vec3::Z);
        let foot = Vec3::new(v.x, 0.0, v.z)
            .try_normalize()
            .filter(|d| d.dot(facing) > 0.3)
            .unwrap_or(facing);
        // Aimed as a player aims: along the held arrow (the facing when none
        // is held), bent a fifth of the way towards the swing of the foot.
        let aim = self
            .control
            .direction
            .map_or(facing, |d| Vec3::new(d.vector().x, 0.0, d.vector().y));
        let share = self.options.shot.foot_share;
        let h = (aim * (1.0 - share) + foot * share)
            .try_normalize()
            .unwrap_or(facing);
        let h = self.assist_towards_goal(pose.root, h);
        let shot = &self.options.shot;
        let ball_speed =
            (shot.speed_per_foot_speed * speed).clamp(shot.min_speed_mps, shot.max_speed_mps);
        let elevation = shot.elevation_deg.to_radians();
        let velocity = h * ball_speed * elevation.cos() + Vec3::Y * ball_speed * elevation.sin();
        let backspin = Vec3::Y.cross(h) * (-ball_speed / self.options.ball.radius * 0.1);
        self.ball.kick(velocity, backspin);
        self.ball_controlled = false;
        self.shot_flight_s = 3.0;
        self.counters.shots += 1;
        self.counters.last_shot_mps = ball_speed;
    }

    /// Shot assist (as football games have): a shot from within
    /// [`ShotOptions::assist_range_m`] of the goal ahead, aimed within
    /// [`ShotOptions::assist_angle_deg`] of it, goes where it was aimed but at least
    /// a metre inside the posts.
    fn assist_towards_goal(&self, root: Vec3, h: Vec3) -> Vec3 {
        if !self.options.shot.assist || h.z.abs() < 1e-3 {
            return h;
        }
        let goal = self.goal_towards(root.z + h.z.signum() * 10.0);
        let to_line = goal.line_z - root.z;
        let t = to_line / h.z;
        if t <= 0.0 {
            return h;
        }
        let half = GOAL_WIDTH_M / 2.0 - 1.0;
        let aim_x = (root.x + h.x * t).clamp(goal.centre_x - half, goal.centre_x + half);
        let target = Vec3::new(aim_x, 0.0, goal.line_z + goal.outward * 0.3);
        let to = Vec3::new(target.x - root.x, 0.0, target.z - root.z);
        let centre = Vec3::new(goal.centre_x - root.x, 0.0, to.z);
        let shot = &self.options.shot;
        let within = centre.length() <= shot.assist_range_m
            && centre.normalize_or_zero().dot(h) >= shot.assist_angle_deg.to_radians().cos();
        if within {
            to.try_normalize().unwrap_or(h)
        } else {
            h
        }
    }

    /// The goal the ball is heading for, in play coordinates: goals sit at
    /// both ends of the repeating 105 × 68 m pitch (world coordinates), and
    /// the one that counts is at an end of the player's tile, the tile the
    /// page draws.
    fn goal_in_play(&self) -> Goal {
        let b = self.ball.state.position;
        self.goal_towards(b.z)
    }

    /// The goal at the end of the player's tile towards play z `z`, in play coordinates.
    fn goal_towards(&self, z: f32) -> Goal {
        let r = self
            .history
            .back()
            .map_or(self.ball.state.position, |f| f.pose.root);
        let g = goal_of_tile(
            (r.x as f64 + self.origin.x) as f32,
            (r.z as f64 + self.origin.y) as f32,
            (z as f64 + self.origin.y) as f32,
        );
        Goal {
            centre_x: (g.centre_x as f64 - self.origin.x) as f32,
            line_z: (g.line_z as f64 - self.origin.y) as f32,
            outward: g.outward,
        }
    }

    /// Shifts play coordinates by whole metres when the player is far from
    /// the origin, so f32 positions stay small however long the session.
    fn maybe_recentre(&mut self) {
        let Some(root) = self.history.back().map(|f| f.pose.root) else {
            return;
        };
        if Vec2::new(root.x, root.z).length() <= self.options.recentre_radius_m {
            return;
        }
        let shift = Vec3::new(root.x.round(), 0.0, root.z.round());
        for f in self.history.iter_mut() {
            f.pose.root -= shift;
            f.ball_position -= shift;
        }
        for j in self.joints.iter_mut() {
            *j -= shift;
        }
        self.foot_lock.shift(shift);
        self.ball.state.position -= shift;
        if let Some(p) = &mut self.plan {
            shift_plan(&mut p.plan, shift);
        }
        self.origin += DVec2::new(shift.x as f64, shift.z as f64);
        self.recentres.push_back((self.frame, shift));
        while self.recentres.len() > KEPT_RECENTRES {
            self.recentres.pop_front();
        }
        self.counters.recentred += 1;
    }

    /// Replans synchronously when due, then plays one frame.
    pub fn step_blocking(&mut self, planner: &Planner) -> Result<PlayedFrame, PlannerError> {
        if self.needs_plan() {
            let req = self.plan_request();
            let plan = planner.plan_blocking(&req)?;
            let _ = self.accept(plan);
        }
        Ok(self.advance())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::Direction8;

    fn controller() -> Controller {
        Controller::new(
            &StartMotion::standing(),
            Skeleton::reference(),
            ControllerOptions::default(),
        )
    }

    #[test]
    fn a_shot_into_the_goal_counts_and_a_new_ball_comes_to_the_feet() {
        let mut c = controller();
        c.ball.state.position = Vec3::new(1.0, 0.3, 40.0);
        c.ball.kick(Vec3::new(0.0, 3.0, 22.0), Vec3::ZERO);
        let mut scored_at = None;
        for i in 0..150 {
            c.advance();
            if c.counters.goals == 1 && scored_at.is_none() {
                scored_at = Some(i);
            }
        }
        let scored_at = scored_at.expect("the ball went in");
        assert!(
            scored_at < 30,
            "a 22 m/s shot from 12.5 m is in within a second: frame {scored_at}"
        );
        assert_eq!(
            c.counters.goals, 1,
            "counted once while it rests in the net"
        );
        assert_eq!(c.counters.ball_returns, 1, "a new ball at the feet");
        let feet = c.history.back().unwrap().pose.root;
        assert!(horizontal_distance(c.ball.state.position, feet) < 1.0);
    }

    #[test]
    fn a_shot_pressed_with_no_arrow_walks_the_player_to_a_ball_out_of_reach() {
        use smg_core::skeleton::joint;
        let mut c = Controller::new(
            &StartMotion::standing(),
            Skeleton::reference(),
            ControllerOptions::default(),
        );
        let shot = ControlInput {
            direction: None,
            skill: Skill::Shoot,
        };
        c.set_input(shot);
        c.ball_controlled = true;
        let root = c.joints[joint::PELVIS];
        let ball_at = |c: &mut Controller, dx: f32| {
            c.ball.state.position = Vec3::new(root.x + dx, c.ball.state.position.y, root.z);
        };
        let approach = |c: &Controller| {
            let r = c.preview_request();
            (
                r.target_velocity,
                r.command_velocity,
                r.future_velocity.is_empty(),
            )
        };
        let speed = ShotOptions::default().approach_speed_mps;
        ball_at(&mut c, 0.8);
        let (target, command, no_preview) = approach(&c);
        assert!(
            (target - Vec2::new(speed, 0.0)).length() < 1e-4 && target == command && no_preview,
            "a ball 0.8 m ahead: towards it at {speed} m/s, got {target} / {command}"
        );
        ball_at(&mut c, 0.3);
        assert_eq!(
            approach(&c).0,
            Vec2::ZERO,
            "a ball at the feet: shot from the stand"
        );
        ball_at(&mut c, 0.8);
        c.set_input(ControlInput {
            direction: Some(Direction8::Up),
            ..shot
        });
        assert_ne!(
            approach(&c).0,
            Vec2::new(speed, 0.0),
            "an arrow held: the arrow's command"
        );
        c.set_input(ControlInput {
            skill: Skill::Dribble,
            ..shot
        });
        assert_eq!(approach(&c).0, Vec2::ZERO, "another skill: no approach");
        c.set_input(shot);
        c.shot_flight_s = 1.0;
        assert_eq!(approach(&c).0, Vec2::ZERO, "struck: no approach");
        c.shot_flight_s = 0.0;
        c.options.shot.approach_speed_mps = 0.0;
        assert_eq!(approach(&c).0, Vec2::ZERO, "switched off");
    }

    /// A foot `speed_mps` fast along +Z, its new position at the ball, after
    /// the shoot skill has been held `held_s`, under the rule `shot`: the
    /// shots struck and the ball's speed.
    fn strike_with(shot: ShotOptions, speed_mps: f32, held_s: f32) -> (u64, f32) {
        use smg_core::skeleton::joint;
        let mut c = Controller::new(
            &StartMotion::standing(),
            Skeleton::reference(),
            ControllerOptions {
                shot,
                ..Default::default()
            },
        );
        c.shoot_held_s = held_s;
        let pose = c.history.back().expect("a start frame").pose.clone();
        let mut joints = c.joints;
        let ball = c.ball.state.position;
        joints[joint::R_FOOT] = ball + Vec3::new(0.0, 0.0, -0.1);
        c.joints[joint::R_FOOT] = joints[joint::R_FOOT] - Vec3::Z * speed_mps * DT;
        c.try_strike(&joints, &pose);
        (c.counters.shots, c.ball.state.velocity.length())
    }

    #[test]
    fn a_foot_under_the_strike_speed_does_not_strike_the_ball_and_one_over_it_does() {
        let kick_only = ShotOptions {
            late_after_s: f32::INFINITY,
            ..Default::default()
        };
        assert_eq!(
            strike_with(kick_only, kick_only.foot_speed_mps * 0.8, 10.0).0,
            0,
            "too slow a foot"
        );
        let (shots, ball_mps) = strike_with(kick_only, 10.0, 0.0);
        assert_eq!(shots, 1, "a kick's foot strikes");
        let want = (kick_only.speed_per_foot_speed * 10.0)
            .clamp(kick_only.min_speed_mps, kick_only.max_speed_mps);
        assert!(
            (ball_mps - want).abs() < 0.5,
            "{ball_mps} m/s, {want} wanted"
        );
        let off = ShotOptions {
            foot_speed_mps: f32::INFINITY,
            ..Default::default()
        };
        assert_eq!(strike_with(off, 50.0, 10.0).0, 0, "no rule, no strike");
    }

    #[test]
    fn a_strides_foot_strikes_only_once_the_shot_has_been_held_past_its_run_up() {
        // The two-phase rule the v3 motion models need (docs/results.md).
        let two_phase = ShotOptions {
            late_after_s: 1.0,
            ..Default::default()
        };
        let stride_mps = (two_phase.late_foot_speed_mps + two_phase.foot_speed_mps) / 2.0;
        let (early_s, late_s) = (two_phase.late_after_s * 0.5, two_phase.late_after_s + 0.1);
        assert_eq!(
            strike_with(two_phase, stride_mps, early_s).0,
            0,
            "a stride in the run-up"
        );
        assert_eq!(
            strike_with(two_phase, stride_mps, late_s).0,
            1,
            "a stride after the run-up"
        );
        assert_eq!(
            strike_with(two_phase, two_phase.late_foot_speed_mps * 0.8, late_s).0,
            0,
            "a foot slower than a stride"
        );
        // With no run-up (the previous v2 model's rule) a stride strikes from the start.
        let one_phase = ShotOptions {
            late_after_s: 0.0,
            ..Default::default()
        };
        assert_eq!(strike_with(one_phase, stride_mps, 0.0).0, 1);
    }

    /// Plays 20 frames of a plan that glides the start pose forward at
    /// 1 m/s (every foot slides), with or without foot locking; gives the
    /// played left toes and the next plan's request.
    fn glide(lock: bool) -> (Vec<Vec3>, PlanRequest) {
        let mut c = Controller::new(
            &StartMotion::standing(),
            Skeleton::reference(),
            ControllerOptions {
                foot_lock: FootLockOptions {
                    enabled: lock,
                    ..Default::default()
                },
                ..Default::default()
            },
        );
        let mut start = c.history.back().expect("a past").pose.clone();
        // The left toe 5 mm above its standing height.
        let toe =
            forward_kinematics(&c.skeleton, &start).positions[smg_core::skeleton::joint::L_FOOT];
        start.root.y += c.skeleton.foot_height() + 0.005 - toe.y;
        let plan = walking_plan_from(&c, &start);
        c.accept(plan).expect("a plausible plan");
        let toes = (0..20)
            .map(|_| c.advance().joints[smg_core::skeleton::joint::L_FOOT])
            .collect();
        (toes, c.plan_request())
    }

    #[test]
    fn foot_locking_holds_a_sliding_foot_and_leaves_the_models_past_alone() {
        let slide = |toes: &[Vec3]| -> f32 {
            toes.windows(2)
                .map(|w| horizontal_distance(w[1], w[0]))
                .sum()
        };
        let (free, free_request) = glide(false);
        let (held, held_request) = glide(true);
        // Held until the body is 0.2 m past it, released, planted again.
        let still = held
            .windows(2)
            .filter(|w| horizontal_distance(w[1], w[0]) < 5e-3)
            .count();
        assert!(
            still >= 6,
            "the toe stood (within 5 mm a frame) on {still} of 19 frames"
        );
        assert!(
            slide(&held) < 0.7 * slide(&free),
            "the toe slid {} m with foot locking, {} m without",
            slide(&held),
            slide(&free)
        );
        assert_eq!(
            held_request, free_request,
            "the next plan sees the model's own motion either way"
        );
    }

    /// A plan of 45 frames walking along +Z from the last played pose.
    fn walking_plan(c: &Controller) -> Plan {
        let start = c.history.back().expect("a past").pose.clone();
        walking_plan_from(c, &start)
    }

    /// A plan of 45 frames walking along +Z at 1 m/s from `start`, from the next frame on.
    fn walking_plan_from(c: &Controller, start: &smg_core::fk::Pose) -> Plan {
        crate::plan::gliding_plan(c.next_frame(), start, Vec3::Z * DT, 1)
    }

    #[test]
    fn a_plan_asked_for_before_a_recentre_and_taken_after_it_plays_on_where_the_player_is() {
        let mut c = Controller::new(
            &StartMotion::standing(),
            Skeleton::reference(),
            ControllerOptions {
                recentre_radius_m: 0.6,
                ..Default::default()
            },
        );
        let start = c.history.back().expect("a past").pose.clone();
        let first = walking_plan_from(&c, &start);
        c.accept(first).expect("a plausible plan");
        for _ in 0..12 {
            c.advance();
        }
        // Asked for now, in today's coordinates; it arrives 10 frames later,
        // after the root has passed 0.6 m and play has been recentred by 1 m.
        let now = c.history.back().expect("a past").pose.clone();
        let late = walking_plan_from(&c, &now);
        for _ in 0..10 {
            c.advance();
        }
        assert_eq!(c.counters.recentred, 1, "recentred while the plan was made");
        let before = c.history.back().expect("a past").pose.root;
        c.accept(late).expect("the late plan is taken");
        let after = c.advance().state.pose.root;
        assert!(
            horizontal_distance(after, before) < 0.1,
            "the player jumped from {before} to {after}"
        );
    }

    #[test]
    fn the_first_plan_after_the_arrows_change_says_it_answers_them() {
        let mut c = controller();
        let up = ControlInput {
            direction: Some(Direction8::Up),
            skill: Skill::Dribble,
        };
        c.set_input(up);
        assert!(c.preview_request().arrows_changed, "the first press");
        let plan = walking_plan(&c);
        c.accept(plan).expect("a plausible plan");
        for _ in 0..5 {
            c.advance();
        }
        assert!(!c.preview_request().arrows_changed, "the same arrow held");
        // A new skill with the same arrow is not a change of the arrows.
        c.set_input(ControlInput {
            skill: Skill::Trick,
            ..up
        });
        assert!(!c.preview_request().arrows_changed);
        c.set_input(ControlInput {
            direction: Some(Direction8::Right),
            skill: Skill::Trick,
        });
        c.advance();
        assert!(c.plan_request().arrows_changed, "a turn");
        // Until a plan made after the change is taken, the request still answers it.
        assert!(c.preview_request().arrows_changed);
        let plan = walking_plan(&c);
        c.accept(plan).expect("a plausible plan");
        assert!(!c.preview_request().arrows_changed, "answered");
        // The evaluation drives the velocity directly: never an arrows change.
        c.set_input(ControlInput {
            direction: None,
            skill: Skill::Trick,
        });
        c.set_velocity_override(Some(Vec2::new(1.0, 0.0)));
        assert!(!c.preview_request().arrows_changed);
    }

    #[test]
    fn a_snapshot_restores_the_state_but_keeps_the_recording() {
        let mut c = controller();
        for _ in 0..5 {
            c.advance();
        }
        let snap = c.snapshot();
        assert_eq!(snap.record.len(), 0, "snapshots leave the recording out");
        for _ in 0..5 {
            c.advance();
        }
        assert_eq!(c.record.len(), 10);
        c.restore(snap);
        assert_eq!(c.next_frame(), 5);
        assert_eq!(
            c.record.len(),
            5,
            "frames after the snapshot leave the recording"
        );
        assert_eq!(c.record.back().unwrap().index, 4);
    }
}
