//! The motion diffusion model (x0-prediction transformer encoder with
//! CAMDM's separate condition tokens).
//!
//! Tokens: timestep (1, sinusoid → MLP), skill (1), future trajectory
//! (45 × Linear 8→d), past motion (10 × Linear 168→d), noisy future motion
//! (45 × Linear 168→d): 102 in all, plus a positional encoding; the output
//! is the last 45 tokens × Linear d→168.

use crate::config::MdmConfig;
use crate::tokens::{sinusoid, tensor2};
use burn::module::Module;
use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Linear, LinearConfig, PositionalEncoding, PositionalEncodingConfig};
use burn::tensor::activation::silu;
use burn::tensor::{Device, Tensor};
use smg_core::frame::NET_FRAME_DIM;
use smg_core::trajectory::TRAJ_DIM;
use smg_core::{Skill, FUTURE_FRAMES, PAST_FRAMES};

/// The motion diffusion model.
#[derive(Module, Debug)]
pub struct Mdm {
    pub(crate) time_in: Linear,
    pub(crate) time_out: Linear,
    pub(crate) skill: Linear,
    pub(crate) trajectory: Linear,
    pub(crate) past: Linear,
    pub(crate) noisy: Linear,
    pub(crate) position: PositionalEncoding,
    pub(crate) encoder: TransformerEncoder,
    pub(crate) out: Linear,
}

/// The condition tokens of [`Mdm::prepare`], `[b, 56, d]`, positions added.
#[derive(Clone, Debug)]
pub struct MdmPrepared {
    tokens: Tensor<3>,
}

impl MdmPrepared {
    /// Stacks prepared conditions along the batch (each `[1, …]` or larger), so
    /// one [`Mdm::step`] of x_t repeated as often predicts under each of them.
    pub fn stack(parts: &[&MdmPrepared]) -> MdmPrepared {
        MdmPrepared {
            tokens: Tensor::cat(parts.iter().map(|p| p.tokens.clone()).collect(), 0),
        }
    }
}

/// Conditions of the motion model (normalised), fixed over the denoising steps.
#[derive(Clone, Debug)]
pub struct MdmCondition {
    /// One-hot skills, `[b, 6]`.
    pub skill: Tensor<2>,
    /// Future trajectory, `[b, 45, 8]`.
    pub trajectory: Tensor<3>,
    /// Past motion, `[b, 10, 168]` (zeros when dropped).
    pub past: Tensor<3>,
}

impl MdmConfig {
    /// Builds the model with fresh weights.
    pub fn init(&self, device: &Device) -> Mdm {
        let d = self.d_model;
        Mdm {
            time_in: LinearConfig::new(d, d).init(device),
            time_out: LinearConfig::new(d, d).init(device),
            skill: LinearConfig::new(Skill::COUNT, d).init(device),
            trajectory: LinearConfig::new(TRAJ_DIM, d).init(device),
            past: LinearConfig::new(NET_FRAME_DIM, d).init(device),
            noisy: LinearConfig::new(NET_FRAME_DIM, d).init(device),
            position: PositionalEncodingConfig::new(d).init(device),
            encoder: TransformerEncoderConfig::new(d, self.d_ff, self.heads, self.layers)
                .with_dropout(self.dropout)
                .init(device),
            out: LinearConfig::new(d, NET_FRAME_DIM).init(device),
        }
    }
}

impl Mdm {
    /// Tokens in a sequence: 1 + 1 + 45 + 10 + 45 = 102 (timestep, skill,
    /// trajectory, past motion, noisy motion).
    pub const TOKENS: usize = 2 + FUTURE_FRAMES + PAST_FRAMES + FUTURE_FRAMES;
    /// The condition tokens (skill, trajectory, past motion), embedded once
    /// per sample by [`Mdm::prepare`].
    pub const CONDITION_TOKENS: std::ops::Range<usize> = 1..2 + FUTURE_FRAMES + PAST_FRAMES;
    /// The noisy-motion tokens, which the output head reads back.
    pub const NOISY_TOKENS: std::ops::Range<usize> = Self::TOKENS - FUTURE_FRAMES..Self::TOKENS;

    /// Timestep embeddings `[b, d]` for the given integer steps.
    pub fn time_features(&self, steps: &[usize], device: &Device) -> Tensor<2> {
        let d = self.time_in.weight.val().dims()[0];
        let data: Vec<f32> = steps.iter().flat_map(|t| sinusoid(*t as f32, d)).collect();
        tensor2(data, steps.len(), d, device)
    }

    /// Embeds the conditions once (skill, trajectory and past-motion tokens,
    /// with their positions): what every denoising step of one sample reuses.
    pub fn prepare(&self, c: &MdmCondition) -> MdmPrepared {
        let skill = self.skill.forward(c.skill.clone()).unsqueeze_dim::<3>(1);
        let tokens = Tensor::cat(
            vec![
                skill,
                self.trajectory.forward(c.trajectory.clone()),
                self.past.forward(c.past.clone()),
            ],
            1,
        );
        MdmPrepared {
            tokens: tokens + self.positions(Self::CONDITION_TOKENS),
        }
    }

    /// Predicts x̂_0, `[b, 45, 168]`, from x_t, the timestep features and the
    /// prepared conditions.
    pub fn step(&self, x_t: Tensor<3>, time: Tensor<2>, prepared: &MdmPrepared) -> Tensor<3> {
        let [b, _, _] = x_t.dims();
        let t = self
            .time_out
            .forward(silu(self.time_in.forward(time)))
            .unsqueeze_dim::<3>(1)
            + self.positions(0..1);
        let noisy = self.noisy.forward(x_t) + self.positions(Self::NOISY_TOKENS);
        let tokens = Tensor::cat(vec![t, prepared.tokens.clone(), noisy], 1);
        let h = self.encoder.forward(TransformerEncoderInput::new(tokens));
        let d = h.dims()[2];
        self.out.forward(h.slice([0..b, Self::NOISY_TOKENS, 0..d]))
    }

    /// Predicts x̂_0, `[b, 45, 168]`, from x_t and the timestep features
    /// ([`Mdm::prepare`] then [`Mdm::step`]).
    pub fn forward(&self, x_t: Tensor<3>, time: Tensor<2>, c: &MdmCondition) -> Tensor<3> {
        self.step(x_t, time, &self.prepare(c))
    }

    /// The positional encoding of a range of tokens, `[1, n, d]`.
    fn positions(&self, tokens: std::ops::Range<usize>) -> Tensor<3> {
        let d = self.position.sinusoids.dims()[2];
        self.position.sinusoids.clone().slice([0..1, tokens, 0..d])
    }
}
