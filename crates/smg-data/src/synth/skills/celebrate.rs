//! Celebrations: arms raised, fist pumps, jumps with a real flight phase,
//! and the airplane run with arms out. Most start at the end of a dribble (a
//! last touch sends the ball on and the player lets it go), the rest with the
//! ball left where it was.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::body::ArmPose;
use crate::synth::feet::Side;
use crate::synth::gait::{initial_feet, plan, plan_all};
use crate::synth::path::{integrate, Command};
use glam::{Vec2, Vec3};
use smg_core::{Skill, FPS};
use smg_physics::BallState;

/// The celebration variants.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Celebration {
    /// Both arms raised in a V.
    ArmsRaised,
    /// One arm pumping.
    FistPump,
    /// One or two jumps with arms up.
    Jump,
    /// A curving run with arms out.
    Airplane,
}

fn ramp(t: f32, a: f32, b: f32, fade: f32) -> f32 {
    ((t - a) / fade).clamp(0.0, 1.0) * ((b - t) / fade).clamp(0.0, 1.0)
}

/// Share of celebrations that start at the end of a dribble: a player
/// presses celebrate while dribbling, so that transition is what the model
/// must learn.
pub const DRIBBLED_SHARE: f32 = 0.6;

/// The dribbled run-in of a celebration, if this one has one: its duration
/// in seconds and its velocity.
fn run_in(ctx: &mut SkillCtx, yaw: f32) -> Option<(f32, Vec2)> {
    if !ctx.rng.chance(DRIBBLED_SHARE) {
        return None;
    }
    let seconds = ctx.rng.range(1.2, 2.2);
    Some((seconds, dir2(yaw) * ctx.rng.range(2.0, 4.0)))
}

/// Builds a celebration clip of about `seconds` (longer by the run-in when
/// it starts from a dribble).
pub fn build(ctx: &mut SkillCtx, seconds: f32) -> ClipPlan {
    let variant = *ctx.rng.pick(&[
        Celebration::ArmsRaised,
        Celebration::FistPump,
        Celebration::Jump,
        Celebration::Airplane,
    ]);
    let (start, yaw) = random_start(ctx.rng);
    let dribble_in = run_in(ctx, yaw);
    // Everything of the celebration itself starts after the run-in.
    let lead = dribble_in.map_or(0.0, |(s, _)| s);
    let clip_seconds = seconds + lead;
    let n = frames_for(clip_seconds);
    let mut cmds = match variant {
        Celebration::ArmsRaised => vec![
            Command {
                duration: ctx.rng.range(1.0, 2.0),
                velocity: dir2(yaw) * ctx.rng.range(1.5, 3.0),
                facing: None,
                halflife: 0.4,
            },
            Command {
                duration: seconds,
                velocity: Vec2::ZERO,
                facing: None,
                halflife: 0.5,
            },
        ],
        Celebration::FistPump | Celebration::Jump => vec![Command {
            duration: seconds,
            velocity: Vec2::ZERO,
            facing: None,
            halflife: 0.5,
        }],
        Celebration::Airplane => {
            let rate = ctx.rng.sign() * ctx.rng.range(0.35, 0.8);
            let v = ctx.rng.range(2.8, 4.5);
            let mut c = Vec::new();
            let mut h = yaw;
            let run = (seconds - 1.5).max(2.0);
            for _ in 0..(run / 0.2) as usize {
                h += rate * 0.2;
                c.push(Command {
                    duration: 0.2,
                    velocity: dir2(h) * v,
                    facing: None,
                    halflife: 0.4,
                });
            }
            c.push(Command {
                duration: seconds,
                velocity: Vec2::ZERO,
                facing: None,
                halflife: 0.45,
            });
            c
        }
    };
    let v0 = if let Some((run_s, velocity)) = dribble_in {
        if variant == Celebration::ArmsRaised {
            // Its own jog in is replaced by the dribble.
            cmds.remove(0);
        }
        cmds.insert(
            0,
            Command {
                duration: run_s,
                velocity,
                facing: None,
                halflife: 0.3,
            },
        );
        velocity * 0.8
    } else if variant == Celebration::Airplane {
        cmds[0].velocity * 0.7
    } else {
        Vec2::ZERO
    };
    let path = integrate(&cmds, n, start, yaw, v0, 0.15);
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    let mut overrides_jumps = Vec::new();
    if variant == Celebration::Jump {
        let mut t = lead + ctx.rng.range(0.8, 1.5);
        let mut from = 0.0;
        for _ in 0..1 + ctx.rng.below(2) {
            if t + 1.6 > clip_seconds {
                break;
            }
            let t_to = snap(t + 0.35);
            let flight = ctx.rng.range(0.36, 0.5);
            let t_la = snap(t_to + flight);
            plan(&path, ctx.style, ctx.skel, &mut feet, from, t - 0.05);
            let apex = 9.81 * flight * flight / 8.0;
            for side in [Side::Left, Side::Right] {
                let Some(p) = feet[side.index()].last_plant().copied() else {
                    continue;
                };
                let tuck = 0.06 + 0.15 * ctx.rng.uniform();
                let w = crate::synth::feet::Waypoint {
                    t: 0.5 * (t_to + t_la),
                    ankle: p.ankle + Vec3::Y * (apex + tuck),
                    yaw: p.yaw,
                    pitch: 0.4,
                };
                feet[side.index()].step(t_to, t_la, vec![w], 0.0, p.ankle, p.yaw, 0.08, 0.5);
            }
            overrides_jumps.push((t, t_to, t_la, apex));
            from = t_la + 0.1;
            t = t_la + ctx.rng.range(0.8, 1.6);
        }
        plan(&path, ctx.style, ctx.skel, &mut feet, from, f32::INFINITY);
    } else {
        plan_all(&path, ctx.style, ctx.skel, &mut feet);
    }
    // The ball is left where it was, resting a little way off, unless the
    // run-in dribbles it: then its last touch sends it on to roll out.
    let a = yaw + ctx.rng.range(-2.0, 2.0);
    let b = start + dir2(a) * ctx.rng.range(0.6, 2.5);
    let mut ball = BallTrack::new(ctx.params, BallState::resting(b.x, b.y, &ctx.params));
    if dribble_in.is_some() {
        let mut dribbled = BallTrack::new(ctx.params, BallState::resting(0.0, 0.0, &ctx.params));
        let touches = plan_touches(
            ctx,
            &path,
            &mut feet,
            &mut dribbled,
            0.2,
            lead - 0.3,
            None,
            true,
        );
        if !touches.is_empty() {
            ball = dribbled;
        }
    }
    let mut plan = ClipPlan::new(ctx.style.clone(), Skill::Celebrate, None, path, feet, ball);
    plan.watch_ball = false;
    let t_a = lead + ctx.rng.range(0.3, 1.2);
    let t_b = (clip_seconds - ctx.rng.range(0.5, 1.5)).max(t_a + 1.5);
    let pump_side = if ctx.rng.chance(0.7) {
        ctx.style.foot
    } else {
        ctx.style.foot.other()
    };
    let pump_rate = ctx.rng.range(1.4, 2.2);
    for i in 0..n {
        let t = i as f32 / FPS;
        let o = &mut plan.overrides[i];
        match variant {
            Celebration::ArmsRaised => {
                o.arms = Some(
                    [ArmPose {
                        swing: 0.35,
                        raise: 2.55,
                        elbow: 0.25,
                    }; 2],
                );
                o.arm_weight = ramp(t, t_a + 0.8, t_b, 0.4);
                o.look = Some((0.0, -0.35 * o.arm_weight));
                o.lean = -0.1 * o.arm_weight;
            }
            Celebration::FistPump => {
                let ph = (t - t_a) * pump_rate * std::f32::consts::TAU;
                let mut arms = [ArmPose {
                    swing: 0.1,
                    raise: 0.35,
                    elbow: 0.5,
                }; 2];
                arms[pump_side.index()] = ArmPose {
                    swing: 0.9 + 0.35 * ph.sin(),
                    raise: 0.35,
                    elbow: 1.7 - 0.5 * ph.sin(),
                };
                o.arms = Some(arms);
                o.arm_weight = ramp(t, t_a, t_b, 0.3);
                o.lean = 0.08 * o.arm_weight * (0.5 + 0.5 * ph.sin());
                o.pelvis_dy = -0.04 * o.arm_weight;
            }
            Celebration::Airplane => {
                o.arms = Some(
                    [ArmPose {
                        swing: 0.0,
                        raise: 1.5,
                        elbow: 0.12,
                    }; 2],
                );
                o.arm_weight = ramp(t, t_a, t_b.min(clip_seconds - 1.3), 0.4);
                o.look = Some((0.0, -0.1));
            }
            Celebration::Jump => {}
        }
    }
    for (t0, t_to, t_la, apex) in overrides_jumps {
        for i in 0..n {
            let t = i as f32 / FPS;
            let o = &mut plan.overrides[i];
            let up = ArmPose {
                swing: 0.3,
                raise: 2.6,
                elbow: 0.3,
            };
            if t >= t0 && t < t_to {
                // Crouch to load the jump.
                let u = (t - t0) / (t_to - t0);
                o.pelvis_dy += -0.16
                    * (u * std::f32::consts::PI).sin().max(0.0)
                    * if u < 0.8 { 1.0 } else { 0.6 };
                o.arms = Some(
                    [ArmPose {
                        swing: -0.6,
                        raise: 0.3,
                        elbow: 0.4,
                    }; 2],
                );
                o.arm_weight = u;
            } else if t >= t_to && t < t_la {
                let u = (t - t_to) / (t_la - t_to);
                o.pelvis_dy += 4.0 * apex * u * (1.0 - u) + 0.02;
                o.airborne = true;
                o.arms = Some([up; 2]);
                o.arm_weight = 1.0;
            } else if t >= t_la && t < t_la + 0.6 {
                let u = (t - t_la) / 0.6;
                o.pelvis_dy += -0.12 * (u * std::f32::consts::PI).sin();
                o.arms = Some([up; 2]);
                o.arm_weight = 1.0 - u;
            }
        }
    }
    plan
}
