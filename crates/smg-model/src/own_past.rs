//! Scheduled sampling for the MDM: in training, the past of some windows is
//! the model's own motion instead of the data's.
//!
//! Rolled out, the MDM sees a past that it generated itself; trained only on
//! the data's pasts, its small errors compound from plan to plan (the
//! `smg eval` teacher-forcing row measures this: the same model that gives
//! the right skill from a real past loses it from its own). So, for a share
//! of the windows starting at frame `s`, the window one replan earlier
//! (`s − OWN_PAST_LAG`) is sampled with the model being trained (from noise,
//! `own_past_steps` deterministic steps on the respaced schedule, no
//! dropout, no gradient), and the frames it plans for `s .. s + 10` become
//! the window's past, re-expressed relative to their own last frame as the
//! runtime does with played frames. The target stays the data's future, so
//! the model learns to lead a drifting past back to the motion.

use crate::batch::{make_batch, HostBatch};
use crate::tokens::{one_hot, sinusoid};
use crate::Schedule;
use smg_core::ball_decode::settle_plan;
use smg_core::frame::{
    control_weight, decode, encode, BallEstimate, FrameState, FRAME_DIM, NET_FRAME_DIM,
};
use smg_core::CONTROL_RADIUS;
use smg_core::{GroundFrame, NormStats, Rng, Skill, FUTURE_FRAMES, PAST_FRAMES};
use smg_data::dataset::Dataset;
use smg_data::windows::ground_frame;
use smg_packed::train::{Precision, TokenNet};
use smg_packed::PackedError;

/// Frames between a window and the one whose plan gives its past: the
/// runtime's replan interval (each plan plays 15 frames).
pub const OWN_PAST_LAG: usize = 15;

/// How a batch's own pasts are made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OwnPast {
    /// Share of the windows (those that start at least [`OWN_PAST_LAG`]
    /// frames into their clip) whose past is the model's own.
    pub share: f32,
    /// Denoising steps of the sampling (respaced from the model's T).
    pub steps: usize,
}

/// The diffusion steps a respaced sampling visits, noisiest first: `steps`
/// of the model's T, evenly spaced from T − 1 down to 0.
fn respaced(schedule: &Schedule, steps: usize) -> Vec<usize> {
    let last = schedule.steps - 1;
    let n = steps.clamp(1, schedule.steps);
    if n == 1 {
        return vec![last];
    }
    (0..n)
        .map(|k| ((last * (n - 1 - k)) as f32 / (n - 1) as f32).round() as usize)
        .collect()
}

/// x̂0 of `b`'s windows sampled from noise with `net` (deterministic DDIM
/// steps over `ts`, the data's past as the condition), `[m, 45, 168]`.
fn sample_x0(
    net: &TokenNet,
    schedule: &Schedule,
    b: &HostBatch,
    ts: &[usize],
    precision: Precision,
    rng: &mut Rng,
) -> Result<Vec<f32>, PackedError> {
    let n = b.size;
    let d = net.d_model();
    let mut x: Vec<f32> = (0..n * FUTURE_FRAMES * NET_FRAME_DIM)
        .map(|_| rng.normal())
        .collect();
    let skill = one_hot(&b.skill, Skill::COUNT);
    let mut x0 = Vec::new();
    for (k, &t) in ts.iter().enumerate() {
        let time = sinusoid(t as f32, d).repeat(n);
        let inputs: [&[f32]; 5] = [&time, &skill, &b.future_traj, &b.past_motion, &x];
        x0 = net.forward(precision, &inputs, n, false, 0)?.0;
        if let Some(&next) = ts.get(k + 1) {
            let (a, s) = (
                schedule.sqrt_alphas_cumprod[t] as f32,
                schedule.sqrt_one_minus_alphas_cumprod[t] as f32,
            );
            let (a2, s2) = (
                schedule.sqrt_alphas_cumprod[next] as f32,
                schedule.sqrt_one_minus_alphas_cumprod[next] as f32,
            );
            for (xi, x0i) in x.iter_mut().zip(&x0) {
                let eps = (*xi - a * x0i) / s.max(1e-6);
                *xi = a2 * x0i + s2 * eps;
            }
        }
    }
    Ok(x0)
}

/// The frames `first .. first + PAST_FRAMES` of a sampled future (normalised,
/// relative to `reference`) as world frame states; where the model lets the
/// ball go, the clip's ball stands in (as the simulator's does at run time).
fn planned_frames(
    x0: &[f32],
    norm: &NormStats,
    reference: &GroundFrame,
    first: usize,
    start_ball_m: f32,
    data_ball: impl Fn(usize) -> FrameState,
) -> Vec<FrameState> {
    // The ball as the runtime decodes it: the whole plan's b' and w_b settled
    // from the last data frame's distance (`smg_core::ball_decode`).
    let mut rows: Vec<[f32; FRAME_DIM]> = (0..FUTURE_FRAMES)
        .map(|f| {
            let mut v = [0.0f32; FRAME_DIM];
            for (k, slot) in v.iter_mut().take(NET_FRAME_DIM).enumerate() {
                *slot = x0[f * NET_FRAME_DIM + k] * norm.std[k] + norm.mean[k];
            }
            v
        })
        .collect();
    settle_plan(&mut rows, start_ball_m);
    (first..first + PAST_FRAMES)
        .map(|f| {
            let decoded = decode(&rows[f], reference);
            let data = data_ball(f - first);
            FrameState {
                pose: decoded.pose,
                ball_position: match decoded.ball {
                    BallEstimate::Controlled { position } => position,
                    BallEstimate::Free => data.ball_position,
                },
                ball_velocity: decoded.ball_velocity,
                ball_rotation: decoded.ball_rotation,
                contacts: data.contacts,
            }
        })
        .collect()
}

/// `b` with the past of a share of its windows replaced by the model's own
/// (see the module's doc). Windows too early in their clip keep the data's.
pub fn with_own_past(
    net: &TokenNet,
    schedule: &Schedule,
    ds: &Dataset,
    b: &HostBatch,
    options: OwnPast,
    precision: Precision,
    rng: &mut Rng,
) -> Result<HostBatch, PackedError> {
    let chosen: Vec<usize> = (0..b.size)
        .filter(|&i| b.windows[i].1 >= OWN_PAST_LAG && rng.chance(options.share))
        .collect();
    if chosen.is_empty() {
        return Ok(b.clone());
    }
    let earlier: Vec<(usize, usize)> = chosen
        .iter()
        .map(|&i| (b.windows[i].0, b.windows[i].1 - OWN_PAST_LAG))
        .collect();
    let pb = make_batch(ds, &earlier);
    if pb.size != earlier.len() {
        return Ok(b.clone());
    }
    let x0 = sample_x0(
        net,
        schedule,
        &pb,
        &respaced(schedule, options.steps),
        precision,
        rng,
    )?;
    Ok(replace_pasts(ds, b, &chosen, &earlier, &x0))
}

/// `b` with window `chosen[k]`'s past taken from the motion `x0[k]` planned
/// for the window `earlier[k]` one lag before it.
fn replace_pasts(
    ds: &Dataset,
    b: &HostBatch,
    chosen: &[usize],
    earlier: &[(usize, usize)],
    x0: &[f32],
) -> HostBatch {
    let norm = &ds.norm.motion;
    let per_window = FUTURE_FRAMES * NET_FRAME_DIM;
    let per_past = PAST_FRAMES * NET_FRAME_DIM;
    let mut out = b.clone();
    for (k, (&i, &(clip_index, start))) in chosen.iter().zip(earlier).enumerate() {
        let clip = &ds.clips[clip_index];
        let reference = ground_frame(clip, start + PAST_FRAMES - 1);
        // The earlier window's future starts at `start + 10`; this window's
        // past (frames `start + 15 ..`) is its future from index 5.
        let first = OWN_PAST_LAG - PAST_FRAMES;
        let frames = planned_frames(
            &x0[k * per_window..(k + 1) * per_window],
            norm,
            &reference,
            first,
            {
                let last = &clip.frames[start + PAST_FRAMES - 1];
                CONTROL_RADIUS * (1.0 - control_weight(last.pose.root, last.ball_position))
            },
            |j| clip.frames[start + OWN_PAST_LAG + j].clone(),
        );
        let last = &frames[PAST_FRAMES - 1].pose;
        let own_reference = GroundFrame::from_root(last.root, last.rotations[0]);
        let has_ball = clip.skill.has_ball();
        let dst = &mut out.past_motion[i * per_past..(i + 1) * per_past];
        for (f, frame) in frames.iter().enumerate() {
            let v = encode(frame, &own_reference, has_ball);
            for k in 0..NET_FRAME_DIM {
                dst[f * NET_FRAME_DIM + k] = (v[k] - norm.mean[k]) / norm.std[k];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::WindowIndex;
    use smg_data::dataset::Split;
    use smg_data::synth::{generate, SynthConfig};

    fn dataset() -> Dataset {
        let clips = generate(
            &SynthConfig {
                frames: 3_000,
                seed: 5,
                players: 4,
            },
            &|_| {},
        );
        Dataset::build(clips, 5, "test".into()).expect("a dataset")
    }

    #[test]
    fn respacing_visits_the_noisiest_step_first_and_ends_at_zero() {
        let s = Schedule::cosine(8).expect("a schedule");
        assert_eq!(respaced(&s, 1), vec![7]);
        assert_eq!(respaced(&s, 2), vec![7, 0]);
        assert_eq!(respaced(&s, 4), vec![7, 5, 2, 0]);
        assert_eq!(respaced(&s, 99), (0..8).rev().collect::<Vec<_>>());
    }

    /// Given the data's own future as the "plan", the re-expressed past is
    /// the data's past: the frame indices, the reference change and the
    /// normalisation line up.
    #[test]
    fn a_perfect_plan_gives_back_the_data_past() {
        let ds = dataset();
        let idx = WindowIndex::new(&ds, Split::Train, 7);
        let windows: Vec<(usize, usize)> = idx
            .entries
            .iter()
            .copied()
            .filter(|w| w.1 >= OWN_PAST_LAG)
            .step_by(5)
            .take(6)
            .collect();
        assert!(windows.len() >= 3, "enough windows");
        let b = make_batch(&ds, &windows);
        let earlier: Vec<(usize, usize)> = windows
            .iter()
            .map(|&(c, s)| (c, s - OWN_PAST_LAG))
            .collect();
        let pb = make_batch(&ds, &earlier);
        let chosen: Vec<usize> = (0..b.size).collect();
        let out = replace_pasts(&ds, &b, &chosen, &earlier, &pb.future_motion);
        let worst = out
            .past_motion
            .iter()
            .zip(&b.past_motion)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(
            worst < 2e-3,
            "largest difference {worst} (normalised units)"
        );
    }

    #[test]
    fn the_model_makes_the_past_of_late_windows_only_and_the_same_with_a_seed() {
        let ds = dataset();
        let cfg = crate::MdmConfig {
            layers: 1,
            heads: 2,
            d_model: 32,
            d_ff: 64,
            ..crate::MdmConfig::default()
        };
        let device = burn::tensor::Device::flex();
        let net = cfg.init(&device).token_net(0.0).expect("a token net");
        let schedule = Schedule::cosine(cfg.steps).expect("a schedule");
        let clip = (0..ds.clips.len())
            .find(|&c| ds.clips[c].len() >= OWN_PAST_LAG + 60)
            .expect("a long clip");
        let b = make_batch(
            &ds,
            &[(clip, 0), (clip, 3), (clip, OWN_PAST_LAG), (clip, 20)],
        );
        let options = OwnPast {
            share: 1.0,
            steps: 2,
        };
        let run = |seed| {
            with_own_past(
                &net,
                &schedule,
                &ds,
                &b,
                options,
                Precision::F32,
                &mut Rng::new(seed),
            )
            .expect("sampled")
        };
        let out = run(3);
        let per_past = PAST_FRAMES * NET_FRAME_DIM;
        let window = |v: &[f32], i: usize| v[i * per_past..(i + 1) * per_past].to_vec();
        for i in [0, 1] {
            assert_eq!(
                window(&out.past_motion, i),
                window(&b.past_motion, i),
                "window {i}"
            );
        }
        for i in [2, 3] {
            assert_ne!(
                window(&out.past_motion, i),
                window(&b.past_motion, i),
                "window {i}"
            );
            assert!(out.past_motion.iter().all(|x| x.is_finite()));
        }
        assert_eq!(out.past_motion, run(3).past_motion);
        assert_eq!(
            out.future_motion, b.future_motion,
            "the target stays the data's"
        );
    }
}
