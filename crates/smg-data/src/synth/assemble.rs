//! Turns a clip plan (root path, foot tracks, ball track, upper-body
//! overrides) into frames: pelvis height under the legs' reach, the body
//! solver, band-limited noise, and contact labels from the plan's own events.

use super::ball::BallTrack;
use super::body::{max_pelvis_height, solve, ArmPose, BodyFrame};
use super::feet::{FootSeg, FootTrack};
use super::path::{acceleration, yaw_rate, RootKey};
use super::player::PlayerStyle;
use crate::clip::Clip;
use glam::{Vec2, Vec3};
use smg_core::contact::ContactLabels;
use smg_core::rotation::wrap_angle;
use smg_core::skeleton::{joint, JOINT_COUNT};
use smg_core::{FrameState, Rng, Skeleton, Skill, Trick, FPS};

/// Per-frame adjustments a skill makes to the default upper body.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Arm poses to blend towards.
    pub arms: Option<[ArmPose; 2]>,
    /// Blend weight of `arms` (0 = default swing, 1 = override).
    pub arm_weight: f32,
    /// Pelvis height offset, m (crouches, jumps).
    pub pelvis_dy: f32,
    /// Head look (yaw relative to facing, pitch) instead of the default.
    pub look: Option<(f32, f32)>,
    /// Extra forward lean, radians.
    pub lean: f32,
    /// Extra side lean, radians.
    pub side_lean: f32,
    /// Allow the pelvis above the legs' reach (flight phases of a jump).
    pub airborne: bool,
}

/// Everything a skill decides about a clip.
#[derive(Clone, Debug)]
pub struct ClipPlan {
    /// The player.
    pub style: PlayerStyle,
    /// The player's skeleton.
    pub skeleton: Skeleton,
    /// Skill label.
    pub skill: Skill,
    /// Trick label.
    pub trick: Option<Trick>,
    /// Root path, one key per frame.
    pub path: Vec<RootKey>,
    /// Foot tracks (left, right).
    pub feet: [FootTrack; 2],
    /// The ball.
    pub ball: BallTrack,
    /// Per-frame overrides (same length as `path`).
    pub overrides: Vec<Overrides>,
    /// Whether the head follows the ball by default.
    pub watch_ball: bool,
}

impl ClipPlan {
    /// A plan with default overrides.
    pub fn new(
        style: PlayerStyle,
        skill: Skill,
        trick: Option<Trick>,
        path: Vec<RootKey>,
        feet: [FootTrack; 2],
        ball: BallTrack,
    ) -> Self {
        let n = path.len();
        ClipPlan {
            skeleton: style.skeleton(),
            style,
            skill,
            trick,
            path,
            feet,
            ball,
            overrides: vec![Overrides::default(); n],
            watch_ball: skill.has_ball(),
        }
    }
}

/// Gait phase in [0, 1) per frame from the left foot's touch-downs.
fn gait_phase(left: &FootTrack, frames: usize) -> Vec<f32> {
    let tds: Vec<f32> = left
        .segs
        .iter()
        .filter_map(|s| {
            if let FootSeg::Plant(p) = s {
                Some(p.t0)
            } else {
                None
            }
        })
        .collect();
    (0..frames)
        .map(|i| {
            let t = i as f32 / FPS;
            let k = tds.iter().rposition(|&x| x <= t);
            match k {
                Some(k) if k + 1 < tds.len() => (t - tds[k]) / (tds[k + 1] - tds[k]).max(1e-3),
                _ => 0.0,
            }
        })
        .collect()
}

/// Band-limited noise: three sinusoids per joint axis with random phases.
struct JointNoise {
    terms: Vec<[(f32, f32, f32); 3]>,
}

impl JointNoise {
    fn new(seed: u64, amplitude: f32) -> Self {
        let mut r = Rng::new(seed);
        let weight = |j: usize| match j {
            joint::SPINE1 | joint::SPINE2 | joint::SPINE3 => 0.5,
            joint::NECK | joint::HEAD => 1.0,
            joint::L_COLLAR | joint::R_COLLAR => 0.4,
            joint::L_SHOULDER | joint::R_SHOULDER => 1.2,
            joint::L_WRIST | joint::R_WRIST => 1.6,
            _ => 0.0,
        };
        let terms = (0..JOINT_COUNT * 3)
            .map(|k| {
                let w = weight(k / 3) * amplitude;
                [0, 1, 2].map(|_| {
                    (
                        w * r.range(0.3, 1.0) / 1.7,
                        r.range(0.15, 1.1) * std::f32::consts::TAU,
                        r.range(0.0, std::f32::consts::TAU),
                    )
                })
            })
            .collect();
        JointNoise { terms }
    }

    fn at(&self, t: f32) -> [Vec3; JOINT_COUNT] {
        let mut out = [Vec3::ZERO; JOINT_COUNT];
        for (j, o) in out.iter_mut().enumerate() {
            let axis = |a: usize| {
                self.terms[j * 3 + a]
                    .iter()
                    .map(|(amp, w, ph)| amp * (w * t + ph).sin())
                    .sum::<f32>()
            };
            *o = Vec3::new(axis(0), axis(1), axis(2));
        }
        out
    }
}

/// Lowers `h` so that a window-smoothed copy never exceeds the original
/// limits: erode (running minimum) then blur with a window no wider.
fn erode_blur(limit: &[f32], radius: usize) -> Vec<f32> {
    let n = limit.len();
    let eroded: Vec<f32> = (0..n)
        .map(|i| {
            limit[i.saturating_sub(radius)..(i + radius + 1).min(n)]
                .iter()
                .copied()
                .fold(f32::INFINITY, f32::min)
        })
        .collect();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(radius), (i + radius + 1).min(n));
            let mut s = 0.0;
            let mut w = 0.0;
            for (k, v) in eroded[a..b].iter().enumerate() {
                let d = (a + k) as f32 - i as f32;
                let g = (-(d * d) / (2.0 * (radius as f32 * 0.5).powi(2).max(0.25))).exp();
                s += g * v;
                w += g;
            }
            s / w
        })
        .collect()
}

/// How far short of a foot on the ball the leg may end, m.
const BALL_FOOT_SLACK_M: f32 = 0.03;

/// Builds the clip's frames from its plan.
pub fn assemble(plan: &ClipPlan, name: String) -> Clip {
    let n = plan.path.len();
    let skel = &plan.skeleton;
    let style = &plan.style;
    let balls = plan.ball.sample(n);
    let keys: Vec<[_; 2]> = (0..n)
        .map(|i| {
            let t = i as f32 / FPS;
            [plan.feet[0].eval(t), plan.feet[1].eval(t)]
        })
        .collect();
    let phase = gait_phase(&plan.feet[0], n);
    // Pelvis height: preference (crouch with speed, bob) under the reach limit.
    let rest = skel.pelvis_height();
    let mut limit = vec![0.0f32; n];
    let mut pref = vec![0.0f32; n];
    for i in 0..n {
        let r = &plan.path[i];
        let speed = r.speed();
        let crouch = 0.012 + style.crouch * (speed / 4.0).min(1.2);
        let bob = 0.018 * (speed / 3.0).min(1.0) * (phase[i] * 2.0 * std::f32::consts::TAU).cos();
        pref[i] = rest * (1.0 - crouch) + bob + plan.overrides[i].pelvis_dy;
        // Weight-bearing feet must be reached exactly; a foot on the ball may
        // fall up to BALL_FOOT_SLACK_M short (the touch is within 0.15 m anyway),
        // so a touch to the side does not pull the whole body down.
        let planted = [0, 1].map(|k| keys[i][k].toe_contact || keys[i][k].ankle_contact);
        let on_ball = [0, 1].map(|k| balls[i].contact[k] && !planted[k]);
        let xz = Vec3::new(r.position.x, 0.0, r.position.y);
        limit[i] = if plan.overrides[i].airborne {
            f32::INFINITY
        } else {
            let standing = max_pelvis_height(skel, xz, r.yaw, &keys[i], planted, 0.995);
            let touching =
                max_pelvis_height(skel, xz, r.yaw, &keys[i], on_ball, 0.995) + BALL_FOOT_SLACK_M;
            standing.min(touching)
        };
    }
    // The pelvis never drops below 70 % of its rest height: a foot left out of
    // reach slides (and is measured) rather than folding the body into the ground.
    let capped: Vec<f32> = pref
        .iter()
        .zip(&limit)
        .map(|(p, l)| p.min(l.max(0.7 * rest)))
        .collect();
    let heights = erode_blur(&capped, 2);
    let noise = JointNoise::new(style.seed ^ (n as u64).wrapping_mul(0x9E37), style.noise);
    let mut frames = Vec::with_capacity(n);
    let mut look_state = (0.0f32, 0.0f32);
    for i in 0..n {
        let t = i as f32 / FPS;
        let r = &plan.path[i];
        let o = &plan.overrides[i];
        let speed = r.speed();
        let fwd = Vec2::new(r.yaw.sin(), r.yaw.cos());
        let acc = acceleration(&plan.path, i);
        let turn = yaw_rate(&plan.path, i);
        let [lk, rk] = keys[i];
        // Legs lead the pelvis twist; the chest counters; the arms swing with the opposite leg.
        let foot_fwd = |k: &super::feet::FootKey| {
            Vec2::new(k.ankle.x - r.position.x, k.ankle.z - r.position.y).dot(fwd)
        };
        let stride = foot_fwd(&lk) - foot_fwd(&rk);
        let swing_amp = (0.45 + 0.12 * speed.min(6.0)) * style.arm_swing;
        let arm_swing = (stride * swing_amp).clamp(-0.9, 0.9);
        let elbow = style.elbow + 0.22 * speed.min(6.0);
        // Elbows flex on the forward swing and open on the back swing, by the
        // player's own amount, so arms do not swing as rigid levers.
        let elbow_at =
            |swing: f32| (elbow + style.elbow_swing * swing - 0.1 * (-swing).max(0.0)).max(0.15);
        let mut arms = [
            ArmPose {
                swing: -arm_swing,
                raise: 0.12 + 0.02 * speed,
                elbow: elbow_at(-arm_swing),
            },
            ArmPose {
                swing: arm_swing,
                raise: 0.12 + 0.02 * speed,
                elbow: elbow_at(arm_swing),
            },
        ];
        if let Some(target) = o.arms {
            let w = o.arm_weight.clamp(0.0, 1.0);
            for k in 0..2 {
                arms[k].swing += (target[k].swing - arms[k].swing) * w;
                arms[k].raise += (target[k].raise - arms[k].raise) * w;
                arms[k].elbow += (target[k].elbow - arms[k].elbow) * w;
            }
        }
        // Gaze: the ball when controlled, else the travel direction.
        let ball = balls[i].state.position;
        let to_ball = Vec2::new(ball.x - r.position.x, ball.z - r.position.y);
        let desired_look = o.look.unwrap_or_else(|| {
            if plan.watch_ball && to_ball.length() < 6.0 {
                let yaw = wrap_angle(to_ball.x.atan2(to_ball.y) - r.yaw).clamp(-1.0, 1.0);
                let pitch = (1.2 / to_ball.length().max(0.4)).atan().min(0.75) * 0.8;
                (yaw * 0.6, pitch)
            } else {
                (wrap_angle(turn * 0.25).clamp(-0.5, 0.5), 0.05)
            }
        });
        // Smooth gaze changes (heads turn in ~0.2 s).
        let g = if i == 0 { 1.0 } else { 0.25 };
        look_state.0 += (desired_look.0 - look_state.0) * g;
        look_state.1 += (desired_look.1 - look_state.1) * g;
        let lean = style.lean * speed.min(7.0) + 0.03 * acc.dot(fwd).clamp(-6.0, 6.0) + o.lean;
        let side = ((speed * turn) / 9.81).atan().clamp(-0.35, 0.35);
        let bf = BodyFrame {
            pelvis: Vec3::new(r.position.x, heights[i], r.position.y),
            yaw: r.yaw,
            pelvis_twist: (0.22 * stride).clamp(-0.25, 0.25),
            pelvis_tilt: 0.04 + 0.015 * speed.min(6.0),
            pelvis_roll: 0.04
                * (if lk.toe_contact && !rk.toe_contact {
                    1.0
                } else if rk.toe_contact && !lk.toe_contact {
                    -1.0
                } else {
                    0.0
                })
                * (1.0 - speed / 4.0).max(0.0),
            lean: lean.clamp(-0.3, 0.6),
            side_lean: side * 0.8 + o.side_lean,
            chest_twist: (-0.12 * stride).clamp(-0.2, 0.2),
            look_yaw: look_state.0,
            look_pitch: look_state.1,
            feet: [lk, rk],
            arms,
            noise: noise.at(t),
        };
        let pose = solve(skel, &bf);
        let contacts = ContactLabels {
            ground: [
                lk.ankle_contact,
                rk.ankle_contact,
                lk.toe_contact,
                rk.toe_contact,
            ],
            ball: balls[i].contact,
        };
        frames.push(FrameState {
            pose,
            ball_position: balls[i].state.position,
            ball_velocity: balls[i].state.velocity,
            ball_rotation: balls[i].state.rotation,
            contacts,
        });
    }
    Clip {
        name,
        player: style.id,
        skill: plan.skill,
        trick: plan.trick,
        skeleton: skel.clone(),
        frames,
    }
}
