//! Shooting: a run-up of a few strides at an angle (most often dribbling the
//! ball, else towards a ball at rest), a plant foot beside the ball, a whip
//! of the kicking leg through it, arms out, a follow-through;
//! the ball leaves at 20–35 m/s with 5–25° of elevation and flies by the physics.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::body::ArmPose;
use crate::synth::feet::FootSeg;
use crate::synth::gait::{default_step, initial_feet, plan, plan_all};
use crate::synth::path::{integrate, Command};
use glam::{Vec2, Vec3};
use smg_core::rotation::wrap_angle;
use smg_core::{Rng, Skill, FPS};
use smg_physics::BallState;

/// What the player does once the shot is away: jog after the ball (most
/// often) or drift off to one side.
fn after_shot_command(rng: &mut Rng, shot_yaw: f32, seconds: f32) -> Command {
    let choice = rng.range(0.0, 1.0);
    let (yaw, speed) = if choice < 0.7 {
        (shot_yaw + rng.range(-0.3, 0.3), rng.range(1.2, 2.8))
    } else {
        (
            shot_yaw + rng.range(0.6, 1.2) * if rng.chance(0.5) { 1.0 } else { -1.0 },
            rng.range(0.8, 1.8),
        )
    };
    Command {
        duration: seconds,
        velocity: dir2(yaw) * speed,
        facing: None,
        halflife: 0.6,
    }
}

/// Share of shots struck at the end of a dribble (the rest from a ball at
/// rest, as a set piece): a player presses shoot while dribbling, so the
/// run-up with the ball at the feet is the transition the model must learn.
pub const DRIBBLED_SHARE: f32 = 0.8;

/// The ball of the run-up: most often dribbled (touches on the run-up's
/// strides until a stride before `plant_s`, the last one rolling it to
/// `strike_at` at `strike_s`), else resting at `strike_at` all along.
fn approach_ball(
    ctx: &mut SkillCtx,
    path: &[crate::synth::path::RootKey],
    feet: &mut [crate::synth::feet::FootTrack; 2],
    strike_at: Vec3,
    strike_s: f32,
    plant_s: f32,
) -> BallTrack {
    let params = ctx.params;
    let resting = || {
        BallTrack::new(
            params,
            BallState::resting(strike_at.x, strike_at.z, &params),
        )
    };
    if !ctx.rng.chance(DRIBBLED_SHARE) {
        return resting();
    }
    let mut ball = resting();
    let touches = plan_touches(
        ctx,
        path,
        feet,
        &mut ball,
        0.2,
        plant_s - 0.3,
        Some((strike_at, strike_s)),
        true,
    );
    if touches.is_empty() {
        // A run-up too short or too slow for a touch: the ball waits.
        return resting();
    }
    ball
}

/// Builds a shot clip of about `seconds` (at least 4.5 s).
pub fn build(ctx: &mut SkillCtx, seconds: f32) -> ClipPlan {
    let seconds = seconds.max(4.5);
    let (start, shot_yaw) = random_start(ctx.rng);
    let kick = ctx.style.foot;
    let support = kick.other();
    // Approach from the support side at an angle, curving in.
    let angle = support.sign() * ctx.rng.range(0.2, 0.6);
    let v = ctx.rng.range(2.4, 4.6);
    let approach = ctx.rng.range(1.5, 2.4);
    // Drawn from its own stream so the run-up's draws stay as they were.
    let after = after_shot_command(
        &mut Rng::derive(ctx.style.seed ^ shot_yaw.to_bits() as u64, 0xAF7E),
        shot_yaw,
        seconds,
    );
    let cmds = vec![
        Command {
            duration: approach * 0.6,
            velocity: dir2(shot_yaw + angle) * v,
            facing: None,
            halflife: 0.35,
        },
        Command {
            duration: approach * 0.4,
            velocity: dir2(shot_yaw + angle * 0.25) * v * 0.9,
            facing: None,
            halflife: 0.25,
        },
        Command {
            duration: 0.3,
            velocity: dir2(shot_yaw) * v * 0.3,
            facing: Some(shot_yaw),
            halflife: 0.12,
        },
        // Follow-through: the player settles, then moves on as players do
        // after a shot (jogs after it or drifts to one side), not frozen.
        Command {
            duration: 0.7,
            velocity: Vec2::ZERO,
            facing: Some(shot_yaw),
            halflife: 0.25,
        },
        after,
    ];
    let n = frames_for(seconds);
    let v0 = if ctx.rng.chance(0.5) {
        dir2(shot_yaw + angle) * v * 0.5
    } else {
        Vec2::ZERO
    };
    let path = integrate(&cmds, n, start, shot_yaw + angle, v0, 0.12);
    // Plan the whole run-up, then take the support foot's landing nearest
    // the nominal strike time as the plant beside the ball.
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    plan_all(&path, ctx.style, ctx.skel, &mut feet);
    let nominal = approach + 0.05;
    let t_td = feet[support.index()]
        .segs
        .iter()
        .filter_map(|s| {
            if let FootSeg::Plant(p) = s {
                Some(p.t0)
            } else {
                None
            }
        })
        .filter(|t| *t > 0.6)
        .min_by(|a, b| (a - nominal).abs().total_cmp(&(b - nominal).abs()))
        .unwrap_or(nominal);
    feet[support.index()].truncate_after(t_td + 1e-3);
    let kick_lift = feet[kick.index()].truncate_after(t_td + 1e-3);
    let plant = feet[support.index()].last_plant().copied();
    let plant_ankle = plant.map(|p| p.ankle).unwrap_or(Vec3::ZERO);
    let sdir = Vec3::new(shot_yaw.sin(), 0.0, shot_yaw.cos());
    let left = Vec3::new(shot_yaw.cos(), 0.0, -shot_yaw.sin());
    let to_kick_side = left * kick.sign();
    let ball_pos = Vec3::new(plant_ankle.x, ctx.params.radius, plant_ankle.z)
        + to_kick_side * 0.24
        + sdir * 0.06;
    // The kick.
    let t_s = snap(t_td + 0.2);
    let t_lo = kick_lift.unwrap_or(t_td + 1.0 / FPS).min(t_s - 0.2);
    let mut ball = approach_ball(ctx, &path, &mut feet, ball_pos, t_s, t_td.min(t_lo));
    let t_land = t_s + 0.5;
    let r = ctx.params.radius;
    let track = &feet[kick.index()];
    let at = |p: Vec3, up: f32| Vec3::new(p.x, up, p.z);
    let wps = vec![
        toe_waypoint(
            track,
            t_s - 0.12,
            at(ball_pos - sdir * 0.6 + to_kick_side * 0.08, 0.42),
            shot_yaw,
            1.1,
        ),
        toe_waypoint(
            track,
            t_s,
            at(ball_pos - sdir * 0.125, r * 0.55),
            shot_yaw,
            0.75,
        ),
        toe_waypoint(
            track,
            t_s + 0.14,
            at(ball_pos + sdir * 0.45, 0.55),
            shot_yaw,
            0.5,
        ),
        toe_waypoint(
            track,
            t_s + 0.32,
            at(ball_pos + sdir * 0.7, 0.22),
            shot_yaw,
            0.2,
        ),
    ];
    let land = at(
        ball_pos + sdir * 0.75 + to_kick_side * 0.05,
        ctx.skel.ankle_height(),
    );
    default_step(
        &mut feet,
        ctx.style,
        ctx.skel,
        kick,
        t_lo,
        t_land,
        land,
        shot_yaw + kick.sign() * ctx.style.toe_out,
        wps,
    );
    // Strike: 20–35 m/s, 5–25° up, a few degrees off line, with backspin.
    let speed = ctx.rng.range(20.0, 35.0);
    let elev = ctx.rng.range(5.0f32, 25.0).to_radians();
    let dev = ctx.rng.range(-0.12, 0.12);
    let d = dir2(shot_yaw + dev);
    let vel = Vec3::new(d.x * elev.cos(), elev.sin(), d.y * elev.cos()) * speed;
    let backspin =
        Vec3::new(d.y, 0.0, -d.x) * -ctx.rng.range(5.0, 25.0) + Vec3::Y * ctx.rng.range(-8.0, 8.0);
    ball.touch(t_s, kick, vel, Some(backspin));
    plan(
        &path,
        ctx.style,
        ctx.skel,
        &mut feet,
        t_land + 0.05,
        f32::INFINITY,
    );
    let mut plan = ClipPlan::new(ctx.style.clone(), Skill::Shoot, None, path, feet, ball);
    // Arms out for balance through the kick; watch the ball after it.
    let mut arms = [ArmPose::default(); 2];
    arms[support.index()] = ArmPose {
        swing: 0.45,
        raise: 1.15,
        elbow: 0.5,
    };
    arms[kick.index()] = ArmPose {
        swing: -0.35,
        raise: 0.75,
        elbow: 0.6,
    };
    for i in 0..n {
        let t = i as f32 / FPS;
        let o = &mut plan.overrides[i];
        let w =
            ((t - (t_s - 0.45)) / 0.25).clamp(0.0, 1.0) * ((t_s + 0.9 - t) / 0.35).clamp(0.0, 1.0);
        o.arms = Some(arms);
        o.arm_weight = w;
        o.lean = -0.12 * w;
        o.pelvis_dy = -0.03 * w;
        if t > t_s + 0.05 {
            let b = plan.ball.state_at(t).position;
            let rk = plan.path[i];
            let to = Vec2::new(b.x - rk.position.x, b.z - rk.position.y);
            let yaw = wrap_angle(to.x.atan2(to.y) - rk.yaw).clamp(-1.2, 1.2);
            o.look = Some((yaw, (-0.2f32).max(-(b.y - 1.6) / to.length().max(1.0))));
        }
    }
    plan
}
