//! Dribbling: close control or speed dribbling along a random program of
//! straight runs, curves, sharp turns, speed changes and stops.

use super::common::*;
use crate::synth::assemble::ClipPlan;
use crate::synth::ball::BallTrack;
use crate::synth::gait::{initial_feet, plan_all};
use crate::synth::path::integrate;
use smg_core::Skill;

/// Builds a dribble clip plan of about `seconds`.
pub fn build(ctx: &mut SkillCtx, seconds: f32) -> ClipPlan {
    let fast = ctx.rng.chance(0.45);
    let (start, yaw) = random_start(ctx.rng);
    let moving = ctx.rng.chance(0.6);
    let program = random_program(ctx.rng, seconds, yaw, fast);
    let v0 = if moving {
        program[0].velocity * 0.8
    } else {
        glam::Vec2::ZERO
    };
    let n = frames_for(seconds);
    let path = integrate(&program, n, start, yaw, v0, 0.12);
    let mut feet = initial_feet(&path, ctx.style, ctx.skel);
    plan_all(&path, ctx.style, ctx.skel, &mut feet);
    // The ball starts rolling into the first touch.
    let mut ball = BallTrack::new(
        ctx.params,
        smg_physics::BallState::resting(0.0, 0.0, &ctx.params),
    );
    plan_touches(
        ctx,
        &path,
        &mut feet,
        &mut ball,
        0.2,
        seconds - 0.2,
        None,
        true,
    );
    ClipPlan::new(ctx.style.clone(), Skill::Dribble, None, path, feet, ball)
}
