//! Off-the-ball movement: the same locomotion with no ball in the control
//! radius, and the scanning head turns players make.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::gait::{initial_feet, plan_all};
use crate::synth::path::integrate;
use crate::synth::path::spring_step;
use smg_core::{Skill, FPS};
use smg_physics::BallState;

/// Builds an off-the-ball clip of about `seconds`.
pub fn build(ctx: &mut SkillCtx, seconds: f32) -> ClipPlan {
    let fast = ctx.rng.chance(0.5);
    let (start, yaw) = random_start(ctx.rng);
    let program = random_program(ctx.rng, seconds, yaw, fast);
    let v0 = if ctx.rng.chance(0.6) {
        program[0].velocity * 0.8
    } else {
        glam::Vec2::ZERO
    };
    let n = frames_for(seconds);
    let path = integrate(&program, n, start, yaw, v0, 0.14);
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    plan_all(&path, ctx.style, ctx.skel, &mut feet);
    // The ball is far away (a team-mate has it): outside the control radius.
    let away = start - dir2(yaw) * 40.0;
    let ball = BallTrack::new(ctx.params, BallState::resting(away.x, away.y, &ctx.params));
    let mut plan = ClipPlan::new(ctx.style.clone(), Skill::Move, None, path, feet, ball);
    // Scanning: the head turns to look around every second or two.
    let (mut look, mut look_v, mut goal) = (0.0f32, 0.0f32, 0.0f32);
    let mut next_change = ctx.rng.range(0.5, 1.5);
    for i in 0..n {
        let t = i as f32 / FPS;
        if t >= next_change {
            goal = if ctx.rng.chance(0.35) {
                0.0
            } else {
                ctx.rng.range(-1.2, 1.2)
            };
            next_change = t + ctx.rng.range(0.7, 2.0);
        }
        spring_step(&mut look, &mut look_v, goal, 0.15, 1.0 / FPS);
        plan.overrides[i].look = Some((look, 0.0));
    }
    plan
}
