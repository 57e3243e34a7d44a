//! SMGDiff's two networks on the packed encoder: token embedding, the
//! encoder and the output projection, with the same token layout as the
//! burn models in `smg-model` (which build these from their weights).

use crate::encoder::{Encoder, EncoderWeights, LinearWeights};
use crate::gemm::{matmul, PackedMatrix};
use crate::kernels::Kernel;
use crate::ops::silu;
use crate::PackedError;

/// A dense layer packed for the engine.
struct Dense {
    w: PackedMatrix,
}

impl Dense {
    fn new(
        kernel: Kernel,
        name: &str,
        lin: &LinearWeights,
        d_out: usize,
    ) -> Result<Dense, PackedError> {
        lin.check(name, lin.d_in, d_out)?;
        Ok(Dense {
            w: lin.pack(kernel),
        })
    }

    fn d_in(&self) -> usize {
        self.w.k()
    }

    /// `rows × d_in` → `rows × d_out`, written at stride `ldc`.
    fn apply(&self, x: &[f32], rows: usize, out: &mut [f32], ldc: usize) {
        matmul(x, self.w.k(), rows, &self.w, out, ldc);
    }
}

fn check_len(name: &str, got: usize, want: usize) -> Result<(), PackedError> {
    if got == want {
        Ok(())
    } else {
        Err(PackedError::Input(format!(
            "{name}: {got} values, {want} expected"
        )))
    }
}

fn check_positions(positions: &[f32], tokens: usize, d: usize) -> Result<(), PackedError> {
    if positions.len() < tokens * d {
        return Err(PackedError::Shape(format!(
            "positional encoding: {} values, {} needed",
            positions.len(),
            tokens * d
        )));
    }
    Ok(())
}

/// Weights of the trajectory model (tokens: skill, past, goal, noise).
#[derive(Clone, Debug, PartialEq)]
pub struct TgmWeights {
    /// Skill one-hot → d.
    pub skill: LinearWeights,
    /// Past trajectory sample → d.
    pub past: LinearWeights,
    /// Target point → d.
    pub goal: LinearWeights,
    /// Noise sample → d.
    pub noise: LinearWeights,
    /// d → trajectory sample.
    pub out: LinearWeights,
    /// Positional encoding, at least `tokens × d` values.
    pub positions: Vec<f32>,
    /// The encoder.
    pub encoder: EncoderWeights,
    /// Past samples (10).
    pub past_frames: usize,
    /// Future samples (45).
    pub future_frames: usize,
}

/// The trajectory model on the engine.
pub struct PackedTgm {
    skill: Dense,
    past: Dense,
    goal: Dense,
    noise: Dense,
    out: Dense,
    positions: Vec<f32>,
    encoder: Encoder,
    past_frames: usize,
    future_frames: usize,
}

impl PackedTgm {
    /// Packs the weights for `kernel`.
    pub fn new(kernel: Kernel, w: &TgmWeights) -> Result<PackedTgm, PackedError> {
        let d = w.encoder.d_model;
        let tokens = 2 + w.past_frames + w.future_frames;
        check_positions(&w.positions, tokens, d)?;
        Ok(PackedTgm {
            skill: Dense::new(kernel, "skill", &w.skill, d)?,
            past: Dense::new(kernel, "past", &w.past, d)?,
            goal: Dense::new(kernel, "goal", &w.goal, d)?,
            noise: Dense::new(kernel, "noise", &w.noise, d)?,
            out: Dense::new(kernel, "out", &w.out, w.noise.d_in)?,
            positions: w.positions[..tokens * d].to_vec(),
            encoder: Encoder::new(kernel, &w.encoder)?,
            past_frames: w.past_frames,
            future_frames: w.future_frames,
        })
    }

    /// The kernel the weights are packed for.
    pub fn kernel(&self) -> Kernel {
        self.out.w.kernel()
    }

    /// Tokens per pass.
    pub fn tokens(&self) -> usize {
        2 + self.past_frames + self.future_frames
    }

    /// Multiply-adds of one pass.
    pub fn macs(&self) -> usize {
        self.encoder.macs(self.tokens())
    }

    /// The future trajectory (`future × dim`, normalised) from the one-hot
    /// skill, the past trajectory (`past × dim`), the goal (`dim`) and the
    /// noise (`future × dim`).
    pub fn forward(
        &self,
        skill: &[f32],
        past: &[f32],
        goal: &[f32],
        noise: &[f32],
    ) -> Result<Vec<f32>, PackedError> {
        let dim = self.noise.d_in();
        check_len("skill", skill.len(), self.skill.d_in())?;
        check_len("past trajectory", past.len(), self.past_frames * dim)?;
        check_len("goal", goal.len(), dim)?;
        check_len("noise", noise.len(), self.future_frames * dim)?;
        let d = self.encoder.d_model();
        let mut x = vec![0.0f32; self.tokens() * d];
        let (p, f) = (self.past_frames, self.future_frames);
        self.skill.apply(skill, 1, &mut x[..d], d);
        self.past.apply(past, p, &mut x[d..(1 + p) * d], d);
        self.goal
            .apply(goal, 1, &mut x[(1 + p) * d..(2 + p) * d], d);
        self.noise.apply(noise, f, &mut x[(2 + p) * d..], d);
        crate::ops::add_assign(&mut x, &self.positions);
        self.encoder.forward(&mut x);
        let mut out = vec![0.0f32; f * dim];
        self.out.apply(&x[(2 + p) * d..], f, &mut out, dim);
        Ok(out)
    }
}

/// Weights of the motion model (tokens: time, skill, trajectory, past, noisy motion).
#[derive(Clone, Debug, PartialEq)]
pub struct MdmWeights {
    /// Timestep MLP, first layer.
    pub time_in: LinearWeights,
    /// Timestep MLP, second layer (after SiLU).
    pub time_out: LinearWeights,
    /// Skill one-hot → d.
    pub skill: LinearWeights,
    /// Trajectory sample → d.
    pub trajectory: LinearWeights,
    /// Past motion frame → d.
    pub past: LinearWeights,
    /// Noisy motion frame → d.
    pub noisy: LinearWeights,
    /// d → motion frame.
    pub out: LinearWeights,
    /// Positional encoding, at least `tokens × d` values.
    pub positions: Vec<f32>,
    /// The encoder.
    pub encoder: EncoderWeights,
    /// Past frames (10).
    pub past_frames: usize,
    /// Future frames (45).
    pub future_frames: usize,
}

/// The motion model on the engine.
pub struct PackedMdm {
    time_in: Dense,
    time_out: Dense,
    skill: Dense,
    trajectory: Dense,
    past: Dense,
    noisy: Dense,
    out: Dense,
    positions: Vec<f32>,
    encoder: Encoder,
    past_frames: usize,
    future_frames: usize,
}

/// The condition tokens of one replan (skill, trajectory, past motion),
/// embedded once and reused by every denoising step.
#[derive(Clone, Debug)]
pub struct MdmPrepared {
    tokens: Vec<f32>,
}

impl PackedMdm {
    /// Packs the weights for `kernel`.
    pub fn new(kernel: Kernel, w: &MdmWeights) -> Result<PackedMdm, PackedError> {
        let d = w.encoder.d_model;
        let tokens = 2 + w.future_frames + w.past_frames + w.future_frames;
        check_positions(&w.positions, tokens, d)?;
        Ok(PackedMdm {
            time_in: Dense::new(kernel, "time_in", &w.time_in, d)?,
            time_out: Dense::new(kernel, "time_out", &w.time_out, d)?,
            skill: Dense::new(kernel, "skill", &w.skill, d)?,
            trajectory: Dense::new(kernel, "trajectory", &w.trajectory, d)?,
            past: Dense::new(kernel, "past", &w.past, d)?,
            noisy: Dense::new(kernel, "noisy", &w.noisy, d)?,
            out: Dense::new(kernel, "out", &w.out, w.noisy.d_in)?,
            positions: w.positions[..tokens * d].to_vec(),
            encoder: Encoder::new(kernel, &w.encoder)?,
            past_frames: w.past_frames,
            future_frames: w.future_frames,
        })
    }

    /// The kernel the weights are packed for.
    pub fn kernel(&self) -> Kernel {
        self.out.w.kernel()
    }

    /// Tokens per pass (102).
    pub fn tokens(&self) -> usize {
        2 + 2 * self.future_frames + self.past_frames
    }

    /// Multiply-adds of one pass.
    pub fn macs(&self) -> usize {
        self.encoder.macs(self.tokens())
    }

    /// Features per motion frame (168).
    pub fn frame_dim(&self) -> usize {
        self.noisy.d_in()
    }

    /// Embeds the fixed conditions: the one-hot skill, the trajectory
    /// (`future × dim`) and the past motion (`past × frame_dim`).
    pub fn prepare(
        &self,
        skill: &[f32],
        trajectory: &[f32],
        past: &[f32],
    ) -> Result<MdmPrepared, PackedError> {
        check_len("skill", skill.len(), self.skill.d_in())?;
        check_len(
            "trajectory",
            trajectory.len(),
            self.future_frames * self.trajectory.d_in(),
        )?;
        check_len(
            "past motion",
            past.len(),
            self.past_frames * self.past.d_in(),
        )?;
        let d = self.encoder.d_model();
        let (f, p) = (self.future_frames, self.past_frames);
        let mut tokens = vec![0.0f32; (1 + f + p) * d];
        self.skill.apply(skill, 1, &mut tokens[..d], d);
        self.trajectory
            .apply(trajectory, f, &mut tokens[d..(1 + f) * d], d);
        self.past.apply(past, p, &mut tokens[(1 + f) * d..], d);
        crate::ops::add_assign(&mut tokens, &self.positions[d..(2 + f + p) * d]);
        Ok(MdmPrepared { tokens })
    }

    /// Predicts x̂₀ (`future × frame_dim`) from x_t and the timestep's
    /// sinusoidal features (`d` values).
    pub fn forward(
        &self,
        x_t: &[f32],
        time_features: &[f32],
        prepared: &MdmPrepared,
    ) -> Result<Vec<f32>, PackedError> {
        let d = self.encoder.d_model();
        let (f, p) = (self.future_frames, self.past_frames);
        check_len("x_t", x_t.len(), f * self.frame_dim())?;
        check_len("time features", time_features.len(), self.time_in.d_in())?;
        check_len(
            "prepared conditions",
            prepared.tokens.len(),
            (1 + f + p) * d,
        )?;
        let mut x = vec![0.0f32; self.tokens() * d];
        let mut hidden = vec![0.0f32; d];
        self.time_in.apply(time_features, 1, &mut hidden, d);
        silu(&mut hidden);
        self.time_out.apply(&hidden, 1, &mut x[..d], d);
        crate::ops::add_assign(&mut x[..d], &self.positions[..d]);
        x[d..(2 + f + p) * d].copy_from_slice(&prepared.tokens);
        let noisy_at = (2 + f + p) * d;
        self.noisy.apply(x_t, f, &mut x[noisy_at..], d);
        crate::ops::add_assign(&mut x[noisy_at..], &self.positions[noisy_at..]);
        self.encoder.forward(&mut x);
        let mut out = vec![0.0f32; f * self.frame_dim()];
        self.out
            .apply(&x[noisy_at..], f, &mut out, self.frame_dim());
        Ok(out)
    }
}
