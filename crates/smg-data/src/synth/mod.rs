//! The procedural generator ("synthetic Soccer-X").
//!
//! Each clip is one player performing one skill, driven by a randomised
//! control program like a person's input. The pipeline for a clip:
//! control program → root path ([`path`]) → footsteps ([`gait`], or a
//! skill's own choreography) → ball events solved against the simulator
//! ([`ball`]) → pelvis, spine, IK legs, arms, gaze ([`body`]) → frames and
//! contact labels from the plan's own events ([`assemble`]).

pub mod assemble;
pub mod ball;
pub mod body;
pub mod feet;
pub mod gait;
pub mod ik;
pub mod path;
pub mod player;
pub mod skills;

use crate::clip::Clip;
use player::PlayerStyle;
use rayon::prelude::*;
use skills::common::SkillCtx;
use smg_core::{Rng, Skill, Trick, FPS};
use smg_physics::BallParams;

/// Settings of a synthetic dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct SynthConfig {
    /// Frames to generate at least (30 Hz). Default 320 000 (about 3 hours).
    pub frames: usize,
    /// Seed: the same seed gives the same dataset. Default 1.
    pub seed: u64,
    /// Number of distinct players (body proportions and styles). Default 32.
    pub players: u32,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            frames: 320_000,
            seed: 1,
            players: 32,
        }
    }
}

/// What one clip will be, decided before generation so that clips can be
/// generated in parallel and still be deterministic.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipSpec {
    /// Clip index.
    pub index: usize,
    /// Player id.
    pub player: u32,
    /// Skill.
    pub skill: Skill,
    /// Trick (for trick clips).
    pub trick: Option<Trick>,
    /// Duration, s.
    pub seconds: f32,
}

/// Share of clips per skill (dribble, trick, shoot, stand, celebrate, move).
pub const SKILL_SHARES: [f32; 6] = [0.30, 0.18, 0.12, 0.14, 0.10, 0.16];

/// Clip durations per skill, s (min, max).
fn duration_range(skill: Skill) -> (f32, f32) {
    match skill {
        Skill::Dribble => (8.0, 13.0),
        Skill::Trick => (6.0, 8.5),
        Skill::Shoot => (5.0, 6.5),
        Skill::Stand => (8.0, 12.0),
        Skill::Celebrate => (5.5, 8.0),
        Skill::Move => (8.0, 12.0),
    }
}

/// Decides the clips of a dataset: skills by [`SKILL_SHARES`] (in a
/// shuffled repeating deck so every skill and trick appears early), players
/// in turn, durations at random, until `frames` are reached.
pub fn plan_specs(cfg: &SynthConfig) -> Vec<ClipSpec> {
    let mut rng = Rng::derive(cfg.seed, 0xC11F5);
    let mut out = Vec::new();
    let mut total = 0usize;
    let mut deck: Vec<Skill> = Vec::new();
    let mut trick_counter = 0usize;
    while total < cfg.frames {
        if deck.is_empty() {
            for (k, share) in SKILL_SHARES.iter().enumerate() {
                for _ in 0..(share * 50.0).round() as usize {
                    deck.push(Skill::ALL[k]);
                }
            }
            for i in (1..deck.len()).rev() {
                let j = rng.below(i + 1);
                deck.swap(i, j);
            }
        }
        let skill = deck.pop().unwrap_or(Skill::Dribble);
        let trick = (skill == Skill::Trick).then(|| {
            trick_counter += 1;
            Trick::ALL[(trick_counter - 1) % Trick::COUNT]
        });
        let (lo, hi) = duration_range(skill);
        let seconds = (rng.range(lo, hi) * FPS).round() / FPS;
        let index = out.len();
        out.push(ClipSpec {
            index,
            player: (index as u32 * 7 + rng.below(3) as u32) % cfg.players.max(1),
            skill,
            trick,
            seconds,
        });
        total += (seconds * FPS).round() as usize;
    }
    out
}

/// Generates one clip.
pub fn generate_clip(spec: &ClipSpec, seed: u64) -> Clip {
    let style = PlayerStyle::generate(spec.player, seed);
    let skel = style.skeleton();
    let mut rng = Rng::derive(seed, spec.index as u64 + 1);
    let mut ctx = SkillCtx {
        rng: &mut rng,
        style: &style,
        skel: &skel,
        params: BallParams::grass(),
    };
    let plan = match spec.skill {
        Skill::Dribble => skills::dribble::build(&mut ctx, spec.seconds),
        Skill::Trick => skills::trick::build(
            &mut ctx,
            spec.seconds,
            spec.trick.unwrap_or(Trick::StepOver),
        ),
        Skill::Shoot => skills::shoot::build(&mut ctx, spec.seconds),
        Skill::Stand => skills::stand::build(&mut ctx, spec.seconds),
        Skill::Celebrate => skills::celebrate::build(&mut ctx, spec.seconds),
        Skill::Move => skills::movement::build(&mut ctx, spec.seconds),
    };
    let label = match spec.trick {
        Some(t) => format!("{}_{}", spec.skill, t),
        None => spec.skill.to_string(),
    };
    assemble::assemble(
        &plan,
        format!("synth/{:06}_{label}_p{:02}", spec.index, spec.player),
    )
}

/// Generates a whole dataset in parallel; `progress` is called with the
/// number of clips finished so far (from worker threads).
pub fn generate(cfg: &SynthConfig, progress: &(dyn Fn(usize) + Sync)) -> Vec<Clip> {
    let specs = plan_specs(cfg);
    let done = std::sync::atomic::AtomicUsize::new(0);
    specs
        .par_iter()
        .map(|s| {
            let c = generate_clip(s, cfg.seed);
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            c
        })
        .collect()
}

/// A six-second clip of `skill` by one of five players, for tests.
#[cfg(test)]
pub(crate) fn six_second_clip(skill: Skill, index: usize, seed: u64) -> Clip {
    let spec = ClipSpec {
        index,
        player: index as u32 % 5,
        skill,
        trick: None,
        seconds: 6.0,
    };
    generate_clip(&spec, seed)
}
