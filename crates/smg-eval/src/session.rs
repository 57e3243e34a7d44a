//! The page's kind of session, which the held-out windows do not show: the
//! controller from the standing start, driven by a timed input script for
//! tens of seconds on the model's own past (the held-out windows start from a
//! clip's own past and last 4 s). It measures where the model keeps its ball
//! (height, and distance from the root, per skill), the foot sliding of what
//! is played, and what the controller counted.

use crate::metrics::{foot_sliding, ground, Joints};
use glam::Vec3;
use smg_core::skeleton::joint;
use smg_core::{Skill, FPS, JOINT_COUNT};
use smg_runtime::script::InputScript;
use smg_runtime::{Controller, ControllerOptions, Planner, PlannerError, StartMotion};

/// The page's six-skill sequence (trick, stand, celebrate, move, dribble,
/// shoot, …, every 4 s with an arrow held): `tests/fixtures/rollout/skill_changes.json`.
pub const SKILL_CHANGES_SCRIPT: &str =
    include_str!("../../../tests/fixtures/rollout/skill_changes.json");

/// One played frame, as the session measures it.
#[derive(Clone, Debug)]
struct SessionFrame {
    skill: Skill,
    /// The model's ball (not the simulator's).
    ball_controlled: bool,
    ball_m: Vec3,
    /// World joint positions (the pelvis is the root).
    joints: Joints,
}

/// What one or more sessions measured.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SessionStats {
    /// Frames played, all sessions together.
    pub frames: usize,
    /// Height of the model's ball (ball centre), m: median and 90th percentile.
    pub ball_height_median_m: f32,
    /// See [`SessionStats::ball_height_median_m`].
    pub ball_height_p90_m: f32,
    /// Horizontal distance of the model's ball from the root, m, median.
    pub ball_root_median_m: f32,
    /// The same two medians over the dribble frames only.
    pub dribble_ball_height_median_m: f32,
    /// See [`SessionStats::dribble_ball_height_median_m`].
    pub dribble_ball_root_median_m: f32,
    /// CAMDM's foot-sliding ratio of the played motion (mean over sessions).
    pub foot_sliding: f32,
    /// Shots struck, plans discarded and balls brought back, all sessions together.
    pub shots: u64,
    /// See [`SessionStats::shots`].
    pub plans_discarded: u64,
    /// See [`SessionStats::shots`].
    pub ball_returns: u64,
}

fn median_and(values: &mut [f32], q: f32) -> (f32, f32) {
    if values.is_empty() {
        return (f32::NAN, f32::NAN);
    }
    values.sort_by(f32::total_cmp);
    let at = |p: f32| values[((values.len() - 1) as f32 * p).round() as usize];
    (at(0.5), at(q))
}

/// Plays `script` for `seconds` from the standing start with `seed`, each
/// plan made at once (as `Controller::step_blocking`), in world coordinates.
fn play(
    planner: &Planner,
    rules: ControllerOptions,
    script: &InputScript,
    seconds: f32,
    seed: u64,
) -> Result<(Vec<SessionFrame>, smg_runtime::Counters), PlannerError> {
    let mut c = Controller::new(
        &StartMotion::standing(),
        planner.skeleton().clone(),
        ControllerOptions {
            seed,
            record_seconds: 1.0,
            ..rules
        },
    );
    let n = (seconds * FPS).round() as usize;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        c.set_input(script.input_at(i as f32 / FPS));
        let f = c.step_blocking(planner)?;
        let origin = Vec3::new(f.origin.x as f32, 0.0, f.origin.y as f32);
        let mut joints = [Vec3::ZERO; JOINT_COUNT];
        for (j, p) in joints.iter_mut().zip(&f.joints) {
            *j = *p + origin;
        }
        out.push(SessionFrame {
            skill: f.skill,
            ball_controlled: f.ball_controlled,
            ball_m: f.state.ball_position + origin,
            joints,
        });
    }
    Ok((out, c.counters().clone()))
}

/// Plays `script` once per seed and measures the sessions together.
pub fn measure_sessions(
    planner: &Planner,
    rules: ControllerOptions,
    script: &InputScript,
    seconds: f32,
    seeds: &[u64],
) -> Result<SessionStats, PlannerError> {
    let (mut heights, mut dists, mut dribble_h, mut dribble_d) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut stats = SessionStats::default();
    let mut sliding = 0.0;
    for &seed in seeds {
        let (frames, counters) = play(planner, rules, script, seconds, seed)?;
        stats.frames += frames.len();
        stats.shots += counters.shots;
        stats.plans_discarded += counters.rejected;
        stats.ball_returns += counters.ball_returns;
        let joints: Vec<Joints> = frames.iter().map(|f| f.joints).collect();
        sliding += foot_sliding(&joints).0;
        for f in frames.iter().filter(|f| f.ball_controlled) {
            let (h, d) = (
                f.ball_m.y,
                (ground(f.ball_m) - ground(f.joints[joint::PELVIS])).length(),
            );
            heights.push(h);
            dists.push(d);
            if f.skill == Skill::Dribble {
                dribble_h.push(h);
                dribble_d.push(d);
            }
        }
    }
    stats.foot_sliding = sliding / seeds.len().max(1) as f32;
    (stats.ball_height_median_m, stats.ball_height_p90_m) = median_and(&mut heights, 0.9);
    stats.ball_root_median_m = median_and(&mut dists, 0.5).0;
    stats.dribble_ball_height_median_m = median_and(&mut dribble_h, 0.5).0;
    stats.dribble_ball_root_median_m = median_and(&mut dribble_d, 0.5).0;
    Ok(stats)
}

/// A Markdown table of named session measurements.
pub fn session_table(rows: &[(String, SessionStats)]) -> String {
    let mut t = String::from(
        "| method | model's ball height m, median (p90) | ball–root m, median | dribble: ball height m / ball–root m | foot sliding | shots | plans discarded | balls brought back | frames |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for (name, s) in rows {
        t.push_str(&format!(
            "| {name} | {:.2} ({:.2}) | {:.2} | {:.2} / {:.2} | {:.3} | {} | {} | {} | {} |\n",
            s.ball_height_median_m,
            s.ball_height_p90_m,
            s.ball_root_median_m,
            s.dribble_ball_height_median_m,
            s.dribble_ball_root_median_m,
            s.foot_sliding,
            s.shots,
            s.plans_discarded,
            s.ball_returns,
            s.frames,
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_page_script_parses_and_changes_skill() {
        let s = InputScript::from_json(SKILL_CHANGES_SCRIPT).expect("the fixture parses");
        let skills: std::collections::BTreeSet<_> =
            (0..40).map(|t| s.input_at(t as f32).skill.name()).collect();
        assert!(skills.len() >= 5, "{skills:?}");
    }

    #[test]
    fn medians_and_percentiles_of_known_values() {
        let mut v: Vec<f32> = (0..=10).rev().map(|i| i as f32).collect();
        assert_eq!(median_and(&mut v, 0.9), (5.0, 9.0));
        assert!(median_and(&mut [], 0.9).0.is_nan());
    }
}
