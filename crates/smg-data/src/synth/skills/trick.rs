//! The five tricks as short choreographies in the player's frame, between a
//! close-control approach and an exit dribble in the trick's new direction:
//! step-over, drag-back, Cruyff turn, elastico and roulette.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::feet::{FootTrack, Side};
use crate::synth::gait::{default_step, half_width, initial_feet, natural_ankle, plan, root_at};
use crate::synth::path::{integrate, Command, RootKey};
use glam::Vec3;
use smg_core::{Skill, Trick, FPS};
use smg_physics::BallState;

/// Length of each trick's choreographed window, s.
fn window(trick: Trick) -> f32 {
    match trick {
        Trick::StepOver => 1.1,
        Trick::DragBack => 1.2,
        Trick::Cruyff => 1.25,
        Trick::Elastico => 0.9,
        Trick::Roulette => 1.4,
    }
}

/// Where a foot should land under the root at time `t`.
fn land_at(ctx: &SkillCtx, path: &[RootKey], side: Side, t: f32) -> (Vec3, f32) {
    let r = root_at(path, t);
    (
        natural_ankle(
            &r,
            side,
            half_width(ctx.style, 0.5),
            ctx.skel.ankle_height(),
        ),
        r.yaw + side.sign() * ctx.style.toe_out,
    )
}

/// Ball centres under a sole from `t0` to `t1`, one per frame.
fn sole_path(track: &FootTrack, t0: f32, t1: f32, radius: f32) -> Vec<(f32, Vec3)> {
    let mut out = Vec::new();
    let at = |t: f32| {
        let toe = toe_at(track, t);
        (t, Vec3::new(toe.x, radius, toe.z))
    };
    out.push(at(t0));
    let mut f = (t0 * FPS).floor() as usize + 1;
    while (f as f32) / FPS < t1 {
        out.push(at(f as f32 / FPS));
        f += 1;
    }
    out.push(at(t1));
    out
}

/// Builds a trick clip of about `seconds` (at least 5 s).
pub fn build(ctx: &mut SkillCtx, seconds: f32, trick: Trick) -> ClipPlan {
    let seconds = seconds.max(5.0);
    let (start, yaw0) = random_start(ctx.rng);
    let f = if ctx.rng.chance(ctx.style.foot_bias) {
        ctx.style.foot
    } else {
        ctx.style.foot.other()
    };
    let o = f.other();
    let tw = window(trick);
    let t_a = ctx.rng.range(1.8, 2.8);
    let v_a = ctx.rng.range(1.3, 2.3);
    let v_e = ctx.rng.range(1.8, 3.4);
    // Exit heading and the root's motion through the window.
    let (exit_yaw, window_cmds): (f32, Vec<Command>) = match trick {
        Trick::StepOver => {
            let e = yaw0 - f.sign() * ctx.rng.range(0.6, 1.0);
            (
                e,
                vec![Command {
                    duration: tw,
                    velocity: dir2(yaw0) * 0.15,
                    facing: Some(yaw0),
                    halflife: 0.25,
                }],
            )
        }
        Trick::Elastico => {
            let e = yaw0 - f.sign() * ctx.rng.range(0.6, 1.0);
            (
                e,
                vec![Command {
                    duration: tw,
                    velocity: dir2(yaw0) * 0.12,
                    facing: Some(yaw0),
                    halflife: 0.25,
                }],
            )
        }
        Trick::DragBack => {
            let turn = o.sign() * std::f32::consts::PI;
            (
                yaw0 + turn,
                vec![
                    Command {
                        duration: tw * 0.4,
                        velocity: dir2(yaw0) * 0.1,
                        facing: Some(yaw0 + turn * 0.3),
                        halflife: 0.2,
                    },
                    Command {
                        duration: tw * 0.6,
                        velocity: -dir2(yaw0) * 0.4,
                        facing: Some(yaw0 + turn),
                        halflife: 0.25,
                    },
                ],
            )
        }
        Trick::Cruyff => {
            let turn = o.sign() * ctx.rng.range(2.3, 2.8);
            (
                yaw0 + turn,
                vec![
                    Command {
                        duration: tw * 0.45,
                        velocity: dir2(yaw0) * 0.3,
                        facing: Some(yaw0),
                        halflife: 0.2,
                    },
                    Command {
                        duration: tw * 0.55,
                        velocity: dir2(yaw0 + turn) * 0.6,
                        facing: Some(yaw0 + turn),
                        halflife: 0.22,
                    },
                ],
            )
        }
        Trick::Roulette => {
            let spin = o.sign() * std::f32::consts::FRAC_PI_2;
            let mut c = Vec::new();
            for k in 1..=4 {
                c.push(Command {
                    duration: tw / 4.0,
                    velocity: dir2(yaw0) * 0.4,
                    facing: Some(yaw0 + spin * k as f32),
                    halflife: 0.12,
                });
            }
            (yaw0, c)
        }
    };
    let mut cmds = vec![Command {
        duration: t_a - 0.5,
        velocity: dir2(yaw0) * v_a,
        facing: None,
        halflife: 0.4,
    }];
    cmds.push(Command {
        duration: 0.5,
        velocity: dir2(yaw0) * 0.6,
        facing: Some(yaw0),
        halflife: 0.25,
    });
    cmds.extend(window_cmds);
    cmds.push(Command {
        duration: seconds,
        velocity: dir2(exit_yaw) * v_e,
        facing: None,
        halflife: 0.35,
    });
    let n = frames_for(seconds);
    let path = integrate(&cmds, n, start, yaw0, dir2(yaw0) * v_a * 0.7, 0.12);
    let w0 = snap(t_a);
    let w1 = w0 + tw;
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    plan(&path, ctx.style, ctx.skel, &mut feet, 0.0, w0);
    // The approach brings the ball to rest in front of the body at the window.
    let rw = root_at(&path, w0);
    let fwd = Vec3::new(yaw0.sin(), 0.0, yaw0.cos());
    let left = Vec3::new(yaw0.cos(), 0.0, -yaw0.sin());
    let sf = left * f.sign();
    let spot = Vec3::new(rw.position.x, ctx.params.radius, rw.position.y) + fwd * 0.42 + sf * 0.05;
    let mut ball = BallTrack::new(ctx.params, BallState::resting(0.0, 0.0, &ctx.params));
    plan_touches(
        ctx,
        &path,
        &mut feet,
        &mut ball,
        0.2,
        w0 - 0.45,
        Some((spot, w0 + 0.1)),
        true,
    );
    let r = ctx.params.radius;
    let r2 = 2.0 * r;
    let toe_h = ctx.skel.foot_height() + 0.025;
    let at = |p: Vec3, y: f32| Vec3::new(p.x, y, p.z);
    let exit_dir = Vec3::new(exit_yaw.sin(), 0.0, exit_yaw.cos());
    let exit_target = {
        let t = w1 + 0.7;
        let rr = root_at(&path, t);
        (
            Vec3::new(rr.position.x, 0.0, rr.position.y) + exit_dir * 0.55,
            t,
        )
    };
    let yaw_f = yaw0 + f.sign() * 0.2;
    // (t0, t1, side lean, pelvis dy); the dips are small: players stay tall over the ball.
    let mut lean: Vec<(f32, f32, f32, f32)> = Vec::new();
    match trick {
        Trick::StepOver => {
            let b = ball.state_at(w0 + 0.3).position;
            let t = w0 + 0.05;
            let track = &feet[f.index()];
            let wps = vec![
                toe_waypoint(
                    track,
                    t + 0.14,
                    at(b - fwd * 0.12 - sf * 0.2, 0.12),
                    yaw_f - f.sign() * 0.5,
                    0.2,
                ),
                toe_waypoint(track, t + 0.28, at(b + fwd * 0.24, 0.26), yaw0, 0.2),
                toe_waypoint(
                    track,
                    t + 0.42,
                    at(b + sf * 0.3 + fwd * 0.12, 0.13),
                    yaw_f + f.sign() * 0.4,
                    0.1,
                ),
            ];
            let land = at(b + sf * 0.36 - fwd * 0.06, ctx.skel.ankle_height());
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                f,
                t,
                w0 + 0.6,
                land,
                yaw0 + f.sign() * 0.35,
                wps,
            );
            lean.push((w0 + 0.2, w0 + 0.75, f.sign() * 0.22, -0.035));
            // The other foot takes the ball away with its outside.
            let tx = snap(w0 + 0.86);
            let bx = ball.state_at(tx).position;
            let v = ball.solve_roll(tx, exit_target.0, exit_target.1);
            let kd = v.normalize_or(exit_dir);
            let track = &feet[o.index()];
            let wps = vec![toe_waypoint(
                track,
                tx,
                at(bx - kd * 0.115, toe_h),
                yaw_of_dir(kd) + f.sign() * 0.5,
                0.2,
            )];
            let (land, ly) = land_at(ctx, &path, o, w1 + 0.1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                o,
                w0 + 0.64,
                w1 - 0.02,
                land,
                ly,
                wps,
            );
            ball.touch(tx, o, v, None);
        }
        Trick::Elastico => {
            let t = w0 + 0.05;
            let t1 = snap(w0 + 0.3);
            let t2 = snap(t1 + 0.2);
            let b1 = ball.state_at(t1).position;
            let v1 = sf * ctx.rng.range(0.8, 1.2) + fwd * 0.3;
            let track = &feet[f.index()];
            let mut wps = vec![toe_waypoint(
                track,
                t1,
                at(b1 - sf * 0.115, toe_h),
                yaw0 - f.sign() * 0.3,
                0.2,
            )];
            ball.touch(t1, f, v1, None);
            let bm = ball.state_at(t1 + 0.1).position;
            wps.push(toe_waypoint(
                track,
                t1 + 0.1,
                at(bm + sf * 0.2 + fwd * 0.05, 0.1),
                yaw0 + f.sign() * 0.6,
                0.1,
            ));
            let b2 = ball.state_at(t2).position;
            let v2 = ball.solve_roll(t2, exit_target.0, exit_target.1);
            let kd = v2.normalize_or(exit_dir);
            wps.push(toe_waypoint(
                track,
                t2,
                at(b2 - kd * 0.115, toe_h),
                yaw_of_dir(kd) + f.sign() * 0.6,
                0.2,
            ));
            let (land, ly) = land_at(ctx, &path, f, w1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                f,
                t,
                w1 - 0.15,
                land,
                ly,
                wps,
            );
            ball.touch(t2, f, v2, None);
            lean.push((w0 + 0.1, t1 + 0.1, f.sign() * 0.15, -0.02));
            lean.push((t1 + 0.1, w1, -f.sign() * 0.2, -0.02));
        }
        Trick::DragBack => {
            let t = w0 + 0.05;
            let (th0, th1) = (snap(w0 + 0.34), snap(w0 + 0.66));
            let b = ball.state_at(th0).position;
            let track = &feet[f.index()];
            let wps = vec![
                toe_waypoint(track, t + 0.18, at(b - fwd * 0.05, r2 + 0.08), yaw0, 0.0),
                toe_waypoint(track, th0, at(b, r2 + 0.012), yaw0, -0.05),
                toe_waypoint(
                    track,
                    th1,
                    at(b - fwd * 0.42, r2 + 0.012),
                    yaw0 + o.sign() * 0.5,
                    -0.05,
                ),
                toe_waypoint(
                    track,
                    th1 + 0.12,
                    at(b - fwd * 0.55 + sf * 0.05, 0.16),
                    yaw0 + o.sign() * 1.2,
                    0.1,
                ),
            ];
            let (land, ly) = land_at(ctx, &path, f, w1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                f,
                t,
                w1 - 0.2,
                land,
                ly,
                wps,
            );
            let hold = sole_path(&feet[f.index()], th0, th1, r);
            ball.hold(f, hold);
            let (land, ly) = land_at(ctx, &path, o, w1 + 0.1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                o,
                w0 + 0.55,
                w1 - 0.05,
                land,
                ly,
                vec![],
            );
            lean.push((w0 + 0.3, w1, 0.0, -0.025));
        }
        Trick::Cruyff => {
            // Support foot steps beside the ball.
            let b = ball.state_at(w0 + 0.3).position;
            let sup = at(b - sf * 0.24 - fwd * 0.06, ctx.skel.ankle_height());
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                o,
                w0 + 0.02,
                w0 + 0.3,
                sup,
                yaw0 + o.sign() * 0.1,
                vec![],
            );
            let t = w0 + 0.32;
            let tc = snap(w0 + 0.74);
            let track = &feet[f.index()];
            let mut wps = vec![
                toe_waypoint(
                    track,
                    t + 0.16,
                    at(b - fwd * 0.45 + sf * 0.12, 0.34),
                    yaw0,
                    0.9,
                ),
                toe_waypoint(
                    track,
                    tc - 0.12,
                    at(b + fwd * 0.2 + sf * 0.1, 0.1),
                    yaw0 + f.sign() * 0.6,
                    0.3,
                ),
            ];
            let bc = ball.state_at(tc).position;
            let v = ball.solve_roll(tc, exit_target.0, exit_target.1);
            let kd = v.normalize_or(exit_dir);
            wps.push(toe_waypoint(
                track,
                tc,
                at(bc - kd * 0.115, toe_h),
                yaw_of_dir(kd) - f.sign() * 0.9,
                0.2,
            ));
            let (land, ly) = land_at(ctx, &path, f, w1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                f,
                t,
                w1 - 0.12,
                land,
                ly,
                wps,
            );
            ball.touch(tc, f, v, None);
            let (land, ly) = land_at(ctx, &path, o, w1 + 0.15);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                o,
                w1 - 0.1,
                w1 + 0.12,
                land,
                ly,
                vec![],
            );
            lean.push((w0 + 0.35, tc, -f.sign() * 0.08, -0.025));
        }
        Trick::Roulette => {
            let t = w0 + 0.05;
            let (h0, h1) = (snap(w0 + 0.22), snap(w0 + 0.5));
            let b = ball.state_at(h0).position;
            let so = -sf;
            let track = &feet[f.index()];
            let wps = vec![
                toe_waypoint(track, t + 0.1, at(b - fwd * 0.04, r2 + 0.07), yaw0, 0.0),
                toe_waypoint(track, h0, at(b, r2 + 0.012), yaw0, -0.05),
                toe_waypoint(
                    track,
                    h1,
                    at(b + so * 0.22 - fwd * 0.05, r2 + 0.012),
                    yaw0 + o.sign() * 1.2,
                    -0.05,
                ),
            ];
            let (land, ly) = land_at(ctx, &path, f, w0 + 0.8);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                f,
                t,
                w0 + 0.66,
                land,
                ly,
                wps,
            );
            ball.hold(f, sole_path(&feet[f.index()], h0, h1, r));
            let (g0, g1) = (snap(w0 + 0.74), snap(w0 + 1.04));
            let b2 = ball.state_at(g0).position;
            let track = &feet[o.index()];
            let wps = vec![
                toe_waypoint(
                    track,
                    g0 - 0.1,
                    at(b2 + fwd * 0.03, r2 + 0.07),
                    yaw0 + o.sign() * 2.0,
                    0.0,
                ),
                toe_waypoint(track, g0, at(b2, r2 + 0.012), yaw0 + o.sign() * 2.2, -0.05),
                toe_waypoint(
                    track,
                    g1,
                    at(b2 + fwd * 0.35, r2 + 0.012),
                    yaw0 + o.sign() * 3.0,
                    -0.05,
                ),
            ];
            let (land, ly) = land_at(ctx, &path, o, w1 + 0.1);
            default_step(
                &mut feet,
                ctx.style,
                ctx.skel,
                o,
                w0 + 0.56,
                w1 - 0.05,
                land,
                ly,
                wps,
            );
            ball.hold(o, sole_path(&feet[o.index()], g0, g1, r));
            lean.push((w0 + 0.1, w1, 0.0, -0.025));
        }
    }
    plan(&path, ctx.style, ctx.skel, &mut feet, w1, f32::INFINITY);
    plan_touches(
        ctx,
        &path,
        &mut feet,
        &mut ball,
        w1 + 0.15,
        seconds - 0.2,
        None,
        false,
    );
    let mut plan = ClipPlan::new(
        ctx.style.clone(),
        Skill::Trick,
        Some(trick),
        path,
        feet,
        ball,
    );
    for i in 0..n {
        let t = i as f32 / FPS;
        for &(a, b, side, dy) in &lean {
            let w = ((t - a) / 0.15).clamp(0.0, 1.0) * ((b - t) / 0.15).clamp(0.0, 1.0);
            plan.overrides[i].side_lean += side * w;
            plan.overrides[i].pelvis_dy += dy * w;
        }
    }
    plan
}
