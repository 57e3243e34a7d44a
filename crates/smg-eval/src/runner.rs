//! Replays held-out clips' control signals through a method: the same
//! controller drives the diffusion planner or the motion matcher, starting
//! from the clip's first ten frames, with the clip's skill and, per frame,
//! its future root velocity (over the next 0.5 s) as the target velocity.

use crate::metrics::Joints;
use crate::mm::MotionMatcher;
use glam::{Vec2, Vec3};
use smg_core::rotation::yaw_of;
use smg_core::{forward_kinematics, Skeleton, FPS, PAST_FRAMES};
use smg_data::clip::Clip;
use smg_runtime::input::ControlInput;
use smg_runtime::{Controller, ControllerOptions, Plan, PlanRequest, Planner, StartMotion};

/// What generates the motion.
pub enum Method<'a> {
    /// SMGDiff: TGM + guided MDM, behind a controller with these runtime
    /// rules (seed, replan interval and recording are set per rollout).
    Diffusion(&'a Planner, ControllerOptions),
    /// The motion-matching baseline.
    MotionMatching(&'a MotionMatcher),
    /// A diagnostic, not a method: the planner given the clip's own last
    /// ten frames at every replan (teacher forcing), its plan played for
    /// 15 frames. Against [`Method::Diffusion`] it separates what the model
    /// gets wrong from what the autoregressive rollout adds.
    TeacherForced(&'a Planner),
}

impl Method<'_> {
    /// The skeleton the method's motion is made for.
    pub fn skeleton(&self) -> &Skeleton {
        match self {
            Method::Diffusion(p, _) | Method::TeacherForced(p) => p.skeleton(),
            Method::MotionMatching(m) => m.skeleton(),
        }
    }

    /// A controller for this method: its runtime rules, the seed, and its
    /// replan interval (diffusion every 15 frames, motion matching's search
    /// every 3, 0.1 s), recording one second.
    pub fn controller(&self, start: &StartMotion, seed: u64) -> Controller {
        let (replan_every, rules) = match self {
            Method::Diffusion(_, rules) => (15, *rules),
            Method::MotionMatching(_) | Method::TeacherForced(_) => {
                (3, ControllerOptions::default())
            }
        };
        Controller::new(
            start,
            self.skeleton().clone(),
            ControllerOptions {
                seed,
                replan_every,
                record_seconds: 1.0,
                ..rules
            },
        )
    }

    /// The method's plan for a request, if it makes one.
    pub fn plan(&self, req: &PlanRequest) -> Option<Plan> {
        match self {
            Method::Diffusion(p, _) | Method::TeacherForced(p) => p.plan_blocking(req).ok(),
            Method::MotionMatching(m) => m.plan(req),
        }
    }
}

/// A generated (or ground-truth) sequence, world coordinates.
#[derive(Clone, Debug, Default)]
pub struct Sequence {
    /// Joint positions per frame.
    pub joints: Vec<Joints>,
    /// Ball centre per frame when there is a ball.
    pub balls: Vec<Option<Vec3>>,
    /// Facing yaw per frame.
    pub yaws: Vec<f32>,
    /// Milliseconds per replan (diffusion only).
    pub plan_ms: Vec<f64>,
}

/// Look-ahead of the target velocity, frames (the command's reading of a path).
pub const LOOKAHEAD: usize = smg_core::trajectory::COMMAND_LOOKAHEAD_FRAMES;

/// Per-frame target velocity (world x, z) and facing of a clip.
pub fn controls(clip: &Clip) -> (Vec<Vec2>, Vec<f32>) {
    let n = clip.len();
    let root = |i: usize| {
        let r = clip.frames[i.min(n - 1)].pose.root;
        Vec2::new(r.x, r.z)
    };
    let v = (0..n)
        .map(|t| (root(t + LOOKAHEAD) - root(t)) * FPS / LOOKAHEAD as f32)
        .collect();
    let y = clip
        .frames
        .iter()
        .map(|f| yaw_of(f.pose.rotations[0]))
        .collect();
    (v, y)
}

/// The ground truth of frames `PAST_FRAMES..PAST_FRAMES + frames`.
pub fn ground_truth(clip: &Clip, frames: usize) -> Sequence {
    let skel = &clip.skeleton;
    let range = PAST_FRAMES..(PAST_FRAMES + frames).min(clip.len());
    Sequence {
        joints: clip.frames[range.clone()]
            .iter()
            .map(|f| forward_kinematics(skel, &f.pose).positions)
            .collect(),
        balls: clip.frames[range.clone()]
            .iter()
            .map(|f| clip.skill.has_ball().then_some(f.ball_position))
            .collect(),
        yaws: clip.frames[range]
            .iter()
            .map(|f| yaw_of(f.pose.rotations[0]))
            .collect(),
        plan_ms: Vec::new(),
    }
}

/// Plays `frames` frames of a clip's controls with `method` and `seed`.
pub fn rollout(method: &Method, clip: &Clip, frames: usize, seed: u64) -> Sequence {
    if let Method::TeacherForced(planner) = method {
        return teacher_forced(planner, clip, frames, seed);
    }
    let (velocity, _) = controls(clip);
    let start = StartMotion {
        source: clip.name.clone(),
        frames: clip.frames[..PAST_FRAMES].to_vec(),
    };
    let mut c = method.controller(&start, seed);
    let mut out = Sequence::default();
    for t in 0..frames.min(clip.len().saturating_sub(PAST_FRAMES)) {
        c.set_input(ControlInput {
            direction: None,
            skill: clip.skill,
        });
        c.set_velocity_override(Some(velocity[PAST_FRAMES + t - 1]));
        if c.needs_plan() {
            let req = c.plan_request();
            if let Some(plan) = method.plan(&req) {
                out.plan_ms.push(plan.timings.total_ms);
                let _ = c.accept(plan);
            }
        }
        let f = c.advance();
        let o = f.origin;
        let shift = Vec3::new(o.x as f32, 0.0, o.y as f32);
        let mut j = [Vec3::ZERO; 24];
        for (k, p) in f.joints.iter().enumerate() {
            j[k] = *p + shift;
        }
        out.joints.push(j);
        out.balls.push(
            clip.skill
                .has_ball()
                .then_some(f.state.ball_position + shift),
        );
        out.yaws.push(yaw_of(f.state.pose.rotations[0]));
    }
    out
}

/// Frames each teacher-forced plan plays before the next one.
const TEACHER_FORCED_PLAY: usize = 15;

/// [`Method::TeacherForced`]: every 15 frames a plan from the clip's own
/// past; where the model lets the ball go, the clip's ball stands in.
fn teacher_forced(planner: &Planner, clip: &Clip, frames: usize, seed: u64) -> Sequence {
    let mut out = Sequence::default();
    let total = frames.min(clip.len().saturating_sub(PAST_FRAMES));
    let mut start = 0;
    while start < total {
        let req = PlanRequest::replaying(&clip.frames, start, clip.skill, seed + start as u64);
        let Some(plan) = req.and_then(|r| planner.plan_blocking(&r).ok()) else {
            break;
        };
        out.plan_ms.push(plan.timings.total_ms);
        for (k, f) in plan
            .frames
            .iter()
            .take(TEACHER_FORCED_PLAY.min(total - start))
            .enumerate()
        {
            out.joints
                .push(forward_kinematics(planner.skeleton(), &f.pose).positions);
            let ball = match f.ball {
                smg_core::frame::BallEstimate::Controlled { position } => position,
                smg_core::frame::BallEstimate::Free => {
                    clip.frames[PAST_FRAMES + start + k].ball_position
                }
            };
            out.balls.push(clip.skill.has_ball().then_some(ball));
            out.yaws.push(yaw_of(f.pose.rotations[0]));
        }
        start += TEACHER_FORCED_PLAY;
    }
    out
}
