//! Standing with the ball: weight shifts, small turns on the spot, glances
//! around, and sole rolls of the ball.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::gait::{default_step, half_width, initial_feet, natural_ankle, plan, root_at};
use crate::synth::path::{integrate, spring_step, Command};
use glam::{Vec2, Vec3};
use smg_core::{Skill, FPS};
use smg_physics::BallState;

/// Builds a stand clip of about `seconds`.
pub fn build(ctx: &mut SkillCtx, seconds: f32) -> ClipPlan {
    let (start, yaw0) = random_start(ctx.rng);
    let n = frames_for(seconds);
    // Mostly still, with a turn or two on the spot.
    let mut cmds = Vec::new();
    let mut t = 0.0;
    let mut yaw = yaw0;
    while t < seconds {
        let d = ctx.rng.range(2.0, 4.0);
        if ctx.rng.chance(0.35) {
            yaw += ctx.rng.sign() * ctx.rng.range(0.3, 0.9);
        }
        let drift = dir2(ctx.rng.range(-3.1, 3.1)) * ctx.rng.range(0.0, 0.12);
        cmds.push(Command {
            duration: d,
            velocity: drift,
            facing: Some(yaw),
            halflife: 0.5,
        });
        t += d;
    }
    let mut path = integrate(&cmds, n, start, yaw0, Vec2::ZERO, 0.35);
    // Weight shifts: the pelvis sways slowly from foot to foot.
    let (amp, period, phase) = (
        ctx.rng.range(0.015, 0.04),
        ctx.rng.range(3.0, 6.0),
        ctx.rng.range(0.0, std::f32::consts::TAU),
    );
    for (i, k) in path.iter_mut().enumerate() {
        let t = i as f32 / FPS;
        let side = Vec2::new(k.yaw.cos(), -k.yaw.sin());
        k.position += side * amp * (std::f32::consts::TAU * t / period + phase).sin();
    }
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    let r0 = path[0];
    let home = |r: &crate::synth::path::RootKey, lateral: f32| {
        let f = dir2(r.yaw);
        let l = Vec2::new(r.yaw.cos(), -r.yaw.sin());
        r.position + f * 0.36 + l * lateral
    };
    let lateral = ctx.style.foot.sign() * 0.06;
    let b0 = home(&r0, lateral);
    let mut ball = BallTrack::new(ctx.params, BallState::resting(b0.x, b0.y, &ctx.params));
    // Sole rolls in windows of 1.1 s.
    let mut windows = Vec::new();
    let mut t = ctx.rng.range(0.8, 2.0);
    while t + 1.4 < seconds {
        windows.push(snap(t));
        t += ctx.rng.range(2.2, 4.5);
    }
    let mut from = 0.0;
    let r2 = 2.0 * ctx.params.radius;
    for &ta in &windows {
        plan(&path, ctx.style, ctx.skel, &mut feet, from, ta);
        let side = if ctx.rng.chance(0.7) {
            ctx.style.foot
        } else {
            ctx.style.foot.other()
        };
        let track_ok = feet[side.index()].last_plant().is_some();
        if !track_ok {
            from = ta;
            continue;
        }
        let r = root_at(&path, ta);
        let b = ball.state_at(ta + 0.36).position;
        let fwd = Vec3::new(r.yaw.sin(), 0.0, r.yaw.cos());
        let home_b = home(&r, lateral);
        let to_home = Vec3::new(home_b.x - b.x, 0.0, home_b.y - b.z);
        let delta = if to_home.length() > 0.12 {
            to_home.clamp_length_max(0.28)
        } else {
            let a = r.yaw + ctx.rng.range(-2.5, 2.5);
            Vec3::new(a.sin(), 0.0, a.cos()) * ctx.rng.range(0.1, 0.22)
        };
        let hold = ctx.rng.range(0.3, 0.45);
        let (t1, t2) = (ta + 0.22, ta + 0.36);
        let t3 = t2 + hold;
        let t4 = t3 + 0.15;
        let tb = t4 + 0.25;
        let yaw = r.yaw + side.sign() * 0.2;
        let track = &feet[side.index()];
        let top = |p: Vec3, dy: f32| Vec3::new(p.x, r2 + dy, p.z);
        let wps = vec![
            toe_waypoint(track, t1, top(b - fwd * 0.05, 0.08), yaw, 0.0),
            toe_waypoint(track, t2, top(b, 0.012), yaw, -0.05),
            toe_waypoint(track, t3, top(b + delta, 0.012), yaw, -0.05),
            toe_waypoint(track, t4, top(b + delta * 1.2 - fwd * 0.08, 0.07), yaw, 0.1),
        ];
        let land = root_at(&path, tb + 0.2);
        let ankle = natural_ankle(
            &land,
            side,
            half_width(ctx.style, 0.0),
            ctx.skel.ankle_height(),
        );
        default_step(
            &mut feet,
            ctx.style,
            ctx.skel,
            side,
            ta,
            tb,
            ankle,
            land.yaw + side.sign() * ctx.style.toe_out,
            wps,
        );
        // The ball follows the sole while it rests on top.
        let track = &feet[side.index()];
        let mut samples = Vec::new();
        let (fa, fb) = ((t2 * FPS).ceil() as usize, (t3 * FPS).floor() as usize);
        samples.push((t2, Vec3::new(b.x, ctx.params.radius, b.z)));
        for f in fa..=fb {
            let tt = f as f32 / FPS;
            if tt > t2 && tt < t3 {
                let toe = toe_at(track, tt);
                samples.push((tt, Vec3::new(toe.x, ctx.params.radius, toe.z)));
            }
        }
        let end = toe_at(track, t3);
        samples.push((t3, Vec3::new(end.x, ctx.params.radius, end.z)));
        ball.hold(side, samples);
        from = tb;
    }
    plan(&path, ctx.style, ctx.skel, &mut feet, from, f32::INFINITY);
    let mut plan = ClipPlan::new(ctx.style.clone(), Skill::Stand, None, path, feet, ball);
    // Glances around between looks at the ball.
    let (mut look, mut look_v, mut goal) = (0.0f32, 0.0f32, None::<f32>);
    let mut next = ctx.rng.range(1.0, 3.0);
    for i in 0..n {
        let t = i as f32 / FPS;
        if t >= next {
            goal = if ctx.rng.chance(0.5) {
                Some(ctx.rng.range(-1.1, 1.1))
            } else {
                None
            };
            next = t + ctx.rng.range(0.8, 2.5);
        }
        if windows.iter().any(|&w| t > w - 0.3 && t < w + 1.4) {
            goal = None;
        }
        if let Some(g) = goal {
            spring_step(&mut look, &mut look_v, g, 0.15, 1.0 / FPS);
            plan.overrides[i].look = Some((look, 0.05));
        } else {
            look *= 0.8;
        }
    }
    plan
}
